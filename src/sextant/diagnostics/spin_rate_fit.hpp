#pragma once
// Per-particle spin-rate fits at the polarimeter (docs/theory.md "Diagnostics"):
// an observer of the turn loop.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "sextant/diagnostics/linear_fit.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

/// How each particle's spin rate is fitted.
enum class RateFit {
  Linear,      // theta(t) = a + w t
  Synchrotron  // theta(t) = a + w t + c (tau(t) - tau(0) - n d_tau): the first-order
               // synchrotron oscillation of theta follows tau about the bucket centre (which
               // moves by d_tau per turn with an RF frequency offset), so w is the
               // synchrotron-averaged rate
};

/// Fits, for every particle, the unwrapped in-plane angle theta = atan2(s_x, s_s) against
/// the particle's own arrival time t = n T0 - (tau - tau(0))/c (and, for the synchrotron
/// fit, its tau excursion), and d(s_x)/dt, over the samples with t >= fit_start.
///
/// The reported error: the residuals of a fit with RF on are not white noise but what
/// the model leaves of the synchrotron oscillation (its harmonics, amplitude dependence),
/// which biases a fit over few synchrotron periods by far more than the scatter-based
/// standard error says. With synchrotron_omega > 0 (rad/s) the error is
///   sqrt(standard_error^2 + bias_bound^2),
///   bias_bound = 12 A/(omega T^2) (1 + 2/(omega T)),  A = sqrt(2) residual_rms,
/// the largest slope a sinusoid of the residuals' RMS at frequency omega can give a
/// least-squares line over the window T, whatever its phase; omega = 2 omega_s for the
/// synchrotron fit (it removes the first-order oscillation, what is left is second order:
/// 2 omega_s), omega_s for the straight line (docs/theory.md, "Diagnostics").
/// How each particle's vertical spin rate is fitted (docs/theory.md, "The vertical spin
/// rate").
enum class VerticalFit {
  Slope,   // ds_y/dt: the least-squares slope of s_y against time (what a polarimeter sees)
  Coupled  // b of s_y = a + b I_s + c I_x: the vertical rate of a longitudinal spin
};

/// The vertical spin rate of one particle, two ways over the same samples.
/// slope(): the straight line s_y(t) = a + w t.
/// coupled(): s_y(t) = a + b I_s(t) + c I_x(t), with I_s = integral of s_s dt and
/// I_x = integral of s_x dt since the first sample (the trapezoidal rule over the turns).
/// A rotation about the radial axis (the EDM term, a radial magnetic field) turns s_s
/// into s_y, one about the longitudinal axis turns s_x into s_y: dS_y/dt = b S_s + c S_x,
/// so b is the vertical rate of a longitudinal spin, free of the in-plane precession that
/// the straight line mixes into it (w = b <s_s> + c <s_x>). But over a short window with
/// s_x oscillating (betatron motion, a synchrotron oscillation) I_s and I_x are nearly
/// collinear and c takes a spurious value that biases b (by tens of percent over 500
/// turns; collinearity() measures how close), and the bias fades only over thousands of
/// turns. So the coupled fit is an option, checked: the run warns for every particle
/// whose coupled b departs from its slope w by more than kDeparture of w, i.e. where the
/// c S_x term is not small against the rate and b rests on telling it apart.
/// When I_x carries no independent information (s_x constant), b comes from I_s alone.
struct VerticalRateFit {
  double n = 0, si = 0, sj = 0, sy = 0, sii = 0, sjj = 0, sij = 0, syi = 0, syj = 0;
  OnlineLinearFit line;  // s_y against t
  void add(double t, double i, double j, double y) {
    line.add(t, y);
    n += 1;
    si += i;
    sj += j;
    sy += y;
    sii += i * i;
    sjj += j * j;
    sij += i * j;
    syi += y * i;
    syj += y * j;
  }
  /// w (rad/s): NaN with fewer than 2 samples or all at one time.
  double slope() const { return line.n >= 2 && line.ctt > 0 ? line.slope() : std::numeric_limits<double>::quiet_NaN(); }
  /// The slope's error: its standard error and, with omega > 0, the bound on the bias an
  /// oscillation of s_y at omega of the residuals' size gives a line over the window
  /// (SpinRateFit::oscillation_bias_bound); NaN without a slope.
  double slope_error(double omega) const;
  /// b (rad/s); NaN with fewer than 3 samples or no spread in I_s.
  double coupled() const {
    if (n < 3) return std::numeric_limits<double>::quiet_NaN();
    const double cii = sii - si * si / n, cjj = sjj - sj * sj / n, cij = sij - si * sj / n;
    const double cyi = syi - sy * si / n, cyj = syj - sy * sj / n;
    if (!(cii > 0)) return std::numeric_limits<double>::quiet_NaN();
    const double det = cii * cjj - cij * cij;
    if (!(cjj > 0) || !(det > 1e-10 * cii * cjj)) return cyi / cii;
    return (cyi * cjj - cyj * cij) / det;
  }
  /// The squared correlation of I_s and I_x over the samples (0: independent, 1:
  /// collinear, where b and c cannot be told apart); 0 when I_x does not vary.
  double collinearity() const {
    if (n < 3) return 0.0;
    const double cii = sii - si * si / n, cjj = sjj - sj * sj / n, cij = sij - si * sj / n;
    if (!(cii > 0) || !(cjj > 0)) return 0.0;
    return cij * cij / (cii * cjj);
  }
  double rate(VerticalFit f) const { return f == VerticalFit::Slope ? slope() : coupled(); }
};

/// The angle (rad, in (-pi, pi]) that turns the in-plane spin direction (sx0, ss0) into
/// (sx1, ss1), positive from s towards x: atan2(sx1, ss1) - atan2(sx0, ss0) wrapped, in
/// one call (and by a series, without a library call, below 0.01 rad).
double in_plane_turn(double sx0, double ss0, double sx1, double ss1);

class SpinRateFit : public Observer {
 public:
  /// Fits particles [first, last) of `beam` (the injected beam; last = 0: to its end):
  /// the particle hook takes their indices in the beam, the results are indexed from 0.
  SpinRateFit(const Particles& beam, std::size_t first, std::size_t last, double revolution_period, double fit_start,
              RateFit fit, double tau_drift_per_turn, double synchrotron_omega = 0.0,
              VerticalFit vertical = VerticalFit::Slope);
  void start(TurnContext& ctx) override;
  void particle(std::size_t i, int64_t turn, const Particles& beam) override { observe(i, turn, beam); }
  void finish(TurnContext& ctx) override;
  void transfer(Archive& a) override;

  // After finish: per particle, every rank.
  std::vector<double> rate, rate_error, sx_rate;
  /// The vertical spin rate (VerticalRateFit, as `vertical` asks), rad/s, over the same
  /// window, and the slope's error (VerticalRateFit::slope_error at the synchrotron
  /// frequency; NaN for the coupled fit, which is checked instead).
  std::vector<double> vertical_rate, vertical_rate_error;
  /// The coupled fit asked for: the particles whose coupled rate departs from the slope
  /// of s_y by more than kDeparture of it (VerticalRateFit): not to be taken on trust.
  std::size_t vertical_fit_suspect = 0;
  static constexpr double kDeparture = 0.02;
  /// The fit window in synchrotron periods (omega T/(2 pi), of the first fitted
  /// particle): NaN without synchrotron_omega or without a fit.
  double window_periods = std::numeric_limits<double>::quiet_NaN();

  /// The bias bound above for a window of span T with residual RMS sigma.
  static double oscillation_bias_bound(double sigma, double omega, double T) {
    if (!(omega > 0.0) || !(T > 0.0)) return 0.0;
    const double wt = omega * T;
    return 12.0 * std::sqrt(2.0) * sigma / (omega * T * T) * (1.0 + 2.0 / wt);
  }

 private:
  void observe(std::size_t i, int64_t turn, const Particles& beam);
  std::size_t first_, n_;  // the first particle fitted; how many (a checkpoint must hold as many)
  double T0_, fit_start_, tau_drift_, omega_s_;
  bool sync_;
  VerticalFit vertical_;
  std::vector<double> angle_, tau0_;
  std::vector<OnlineRegression2> angle_fit_;
  std::vector<OnlineLinearFit> sx_fit_;
  // The vertical fit: the integrals, the previous sample (t, s_s, s_x), the sums.
  std::vector<double> int_s_, int_x_, prev_t_, prev_ss_, prev_sx_;
  std::vector<VerticalRateFit> vertical_fit_;
};
inline double VerticalRateFit::slope_error(double omega) const {
  if (std::isnan(slope())) return std::numeric_limits<double>::quiet_NaN();
  const double T = line.n > 1 ? std::sqrt(12.0 * line.ctt * (line.n - 1.0) / (line.n * (line.n + 1.0))) : 0.0;
  const double rms =
      line.n > 2 ? std::sqrt(std::max(0.0, line.cyy - line.cty * line.cty / line.ctt) / (line.n - 2.0)) : 0.0;
  return std::hypot(line.slope_error(), SpinRateFit::oscillation_bias_bound(rms, omega, T));
}
}  // namespace sextant
