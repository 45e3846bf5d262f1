#pragma once
// Per-particle spin-rate fits at the polarimeter (docs/theory.md "Diagnostics"):
// an observer of the turn loop.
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
/// The vertical spin rate of one particle: s_y(t) = a + b I_s(t) + c I_x(t), with
/// I_s = integral of s_s dt and I_x = integral of s_x dt since the first sample (the
/// trapezoidal rule over the turns). A rotation about the radial axis (the EDM term, a
/// radial magnetic field) turns s_s into s_y, one about the longitudinal axis turns s_x
/// into s_y: dS_y/dt = b S_s + c S_x, so b is the vertical rate of a longitudinal spin,
/// free of the in-plane precession that a straight-line fit of s_y would mix into it.
/// When I_x carries no independent information (s_x constant), b comes from I_s alone.
struct VerticalRateFit {
  double n = 0, si = 0, sj = 0, sy = 0, sii = 0, sjj = 0, sij = 0, syi = 0, syj = 0;
  void add(double i, double j, double y) {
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
  /// b (rad/s); NaN with fewer than 3 samples or no spread in I_s.
  double rate() const {
    if (n < 3) return std::numeric_limits<double>::quiet_NaN();
    const double cii = sii - si * si / n, cjj = sjj - sj * sj / n, cij = sij - si * sj / n;
    const double cyi = syi - sy * si / n, cyj = syj - sy * sj / n;
    if (!(cii > 0)) return std::numeric_limits<double>::quiet_NaN();
    const double det = cii * cjj - cij * cij;
    if (!(cjj > 0) || !(det > 1e-10 * cii * cjj)) return cyi / cii;
    return (cyi * cjj - cyj * cij) / det;
  }
};

class SpinRateFit : public Observer {
 public:
  /// Fits particles [first, last) of `beam` (the injected beam; last = 0: to its end):
  /// the particle hook takes their indices in the beam, the results are indexed from 0.
  SpinRateFit(const Particles& beam, std::size_t first, std::size_t last, double revolution_period, double fit_start,
              RateFit fit, double tau_drift_per_turn, double synchrotron_omega = 0.0);
  void start(TurnContext& ctx) override;
  void particle(std::size_t i, int64_t turn, const Particles& beam) override { observe(i, turn, beam); }
  void finish(TurnContext& ctx) override;
  void transfer(Archive& a) override;

  // After finish: per particle, every rank.
  std::vector<double> rate, rate_error, sx_rate;
  /// ds_y/dt of a longitudinal spin (VerticalRateFit), rad/s, over the same window.
  std::vector<double> vertical_rate;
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
  std::vector<double> angle_, tau0_;
  std::vector<OnlineRegression2> angle_fit_;
  std::vector<OnlineLinearFit> sx_fit_;
  // The vertical fit: the integrals, the previous sample (t, s_s, s_x), the sums.
  std::vector<double> int_s_, int_x_, prev_t_, prev_ss_, prev_sx_;
  std::vector<VerticalRateFit> vertical_fit_;
};
}  // namespace sextant
