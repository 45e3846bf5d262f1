#pragma once
// The counting polarimeter (docs/theory.md, "A polarimeter that counts"): events of
// elastic scattering off a target at the beam's edge, into four counters around the beam,
// and the polarization estimated from their asymmetries.
#include <array>
#include <random>
#include <string>
#include <vector>

namespace sextant {

/// Counts in the four counters of one window. Frame: x out of the ring, y up, s along the
/// beam (right-handed, x^ x y^ = s^). A spin-1/2 analyser scatters into the direction k
/// with the yield 1 + A P.n, n = s^ x k the normal of the scattering plane: towards +x
/// ("left") n = +y^, towards -x ("right") -y^, up (+y) -x^, down (-y) +x^. So
///   left, right = N/4 (1 +- A P_y),   up, down = N/4 (1 -+ A P_x):
/// the left-right asymmetry measures the vertical polarization (the EDM signal), the
/// down-up asymmetry the radial, in-plane one (<s_x>, what the loop drives).
struct PolarimeterCounts {
  double left = 0, right = 0, up = 0, down = 0;
  double total() const { return left + right + up + down; }
  PolarimeterCounts& operator+=(const PolarimeterCounts& o) {
    left += o.left, right += o.right, up += o.up, down += o.down;
    return *this;
  }
};

/// The four counters' Poisson draws for `events` expected events (all four together) of a
/// beam of polarization (px, py), analysing power A.
PolarimeterCounts draw_counts(double events, double px, double py, double analysing_power, std::mt19937_64& g);

/// The asymmetries eps_x = (down - up)/(down + up), eps_y = (left - right)/(left + right),
/// their errors sqrt((1 - eps^2)/n) (binomial, n the pair's counts; for small A P this is
/// 1/sqrt(n)), and the polarization estimates eps/A with errors sqrt((1 - eps^2)/n)/A.
/// A pair without counts gives NaN for its four numbers.
struct PolarizationEstimate {
  double asym_x = 0, asym_x_error = 0, asym_y = 0, asym_y_error = 0;
  double px = 0, px_error = 0, py = 0, py_error = 0;
};
PolarizationEstimate estimate_polarization(const PolarimeterCounts& c, double analysing_power);

/// One bin of the counters' polar acceptance (scattering angle theta in the lab): its
/// share of the counted events and the analysing power averaged over it, weighted by the
/// cross section (what the bin's asymmetry divided by P is).
struct AnalyserBin {
  double share = 1.0;
  double analysing_power = 0.6;
};

/// The counters' bins from a table of (theta in degrees, A(theta), dsigma/dOmega(theta)
/// in any unit: only its ratios are used), each linear between its nodes, over the
/// acceptance [theta_min, theta_max] inside the table: one bin per table interval there,
/// its events dN ~ dsigma/dOmega sin(theta) dtheta (the counters cover every azimuth of
/// their quadrant alike) and its A the mean of A(theta) over dN (8-point Gauss-Legendre
/// per interval: the integrands are polynomials times sin theta). `where` prefixes the
/// InputError for a table that is not one: fewer than two rows, not three numbers a row,
/// theta not rising within [0, 180), |A| > 1, a negative cross section, an acceptance
/// outside the table or empty, no events in it.
std::vector<AnalyserBin> analyser_bins(const std::vector<std::vector<double>>& table, double theta_min,
                                       double theta_max, const std::string& where);

/// For bins: each bin's counts drawn with its share of `events` and its own A.
std::vector<PolarimeterCounts> draw_counts(double events, double px, double py, const std::vector<AnalyserBin>& bins,
                                           std::mt19937_64& g);
/// The estimate from binned counts: the asymmetries and their errors of the counts summed
/// over the bins (as above), and each polarization component the least-squares estimate
/// of P from the bins' pairs, P = sum A_b (a_b - b_b) / sum A_b^2 n_b (n_b = a_b + b_b),
/// whose variance is sum A_b^2 n_b (1 - A_b^2 P^2) / (sum A_b^2 n_b)^2: for small A P,
/// 1/sqrt(sum A_b^2 n_b), the figure of merit's error, below the summed asymmetry's
/// 1/(<A> sqrt(n)) wherever A varies over the acceptance. One bin: the estimate above.
/// No counts with A != 0 in a pair: NaN for its polarization.
PolarizationEstimate estimate_polarization(const std::vector<PolarimeterCounts>& bins,
                                           const std::vector<AnalyserBin>& analyser);
/// The counts summed over the bins.
PolarimeterCounts total_counts(const std::vector<PolarimeterCounts>& bins);

/// Fraction of the injected intensity extracted onto the target between t0 and t1 (s) for
/// a beam that decays as exp(-t / lifetime): exp(-t0/lifetime) - exp(-t1/lifetime).
double extracted_fraction(double t0, double t1, double lifetime);
}  // namespace sextant
