#pragma once
// The counting polarimeter (docs/theory.md, "A polarimeter that counts"): events of
// elastic scattering off a target at the beam's edge, into four counters around the beam,
// and the polarization estimated from their asymmetries.
#include <random>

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

/// Fraction of the injected intensity extracted onto the target between t0 and t1 (s) for
/// a beam that decays as exp(-t / lifetime): exp(-t0/lifetime) - exp(-t1/lifetime).
double extracted_fraction(double t0, double t1, double lifetime);
}  // namespace sextant
