#include "sextant/diagnostics/spin_rate_fit.hpp"

#include <cmath>
#include <limits>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/parallel/comm.hpp"

namespace sextant {

SpinRateFit::SpinRateFit(const Particles& beam, std::size_t first, std::size_t last, double revolution_period,
                         double fit_start, RateFit fit, double tau_drift_per_turn, double synchrotron_omega,
                         VerticalFit vertical)
    : first_(first),
      n_((last == 0 ? beam.size() : last) - first),
      T0_(revolution_period),
      fit_start_(fit_start),
      tau_drift_(tau_drift_per_turn),
      omega_s_(synchrotron_omega),
      sync_(fit == RateFit::Synchrotron),
      vertical_(vertical) {
  const std::size_t n = n_;
  angle_.resize(n);
  tau0_.resize(n);
  angle_fit_.resize(n);
  sx_fit_.resize(n);
  for (auto* v : {&int_s_, &int_x_, &prev_t_, &prev_ss_, &prev_sx_}) v->assign(n, 0.0);
  vertical_fit_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = first_ + k;
    angle_[k] = std::atan2(beam.sx[i], beam.ss[i]);
    tau0_[k] = beam.tau[i];
    prev_ss_[k] = beam.ss[i];
    prev_sx_[k] = beam.sx[i];
  }
}

double in_plane_turn(double sx0, double ss0, double sx1, double ss1) {
  const double cross = ss0 * sx1 - sx0 * ss1, dot = ss0 * ss1 + sx0 * sx1;
  // atan(r), r = cross/dot, by its series where |r| <= 1e-2 (an angle below 0.01 rad, a
  // frozen spin's turn: the terms past r^9/9 are below 1e-20 of the sum, under its
  // round-off), atan2 beyond: no library call on the turns that matter for speed.
  if (dot > 0.0 && std::abs(cross) <= 1e-2 * dot) {
    const double r = cross / dot, r2 = r * r;
    return r * (1.0 + r2 * (-1.0 / 3.0 + r2 * (1.0 / 5.0 + r2 * (-1.0 / 7.0 + r2 * (1.0 / 9.0)))));
  }
  return std::atan2(cross, dot);
}

void SpinRateFit::observe(std::size_t i, int64_t turn, const Particles& beam) {
  const std::size_t k = i - first_;  // this fit's index of beam particle i
  const double t = static_cast<double>(turn) * T0_ - (beam.tau[i] - tau0_[k]) / constants::c;
  // The unwrapped angle grows by the angle from the last sample's in-plane spin to this
  // one's (in (-pi, pi]: the in-plane angle changes by far less than pi per turn).
  angle_[k] += in_plane_turn(prev_sx_[k], prev_ss_[k], beam.sx[i], beam.ss[i]);
  if (turn > 0) {
    const double dt = t - prev_t_[k];
    int_s_[k] += 0.5 * (prev_ss_[k] + beam.ss[i]) * dt;
    int_x_[k] += 0.5 * (prev_sx_[k] + beam.sx[i]) * dt;
  }
  prev_t_[k] = t;
  prev_ss_[k] = beam.ss[i];
  prev_sx_[k] = beam.sx[i];
  if (t >= fit_start_) {
    const double z = beam.tau[i] - tau0_[k] - static_cast<double>(turn) * tau_drift_;
    angle_fit_[k].add(t, sync_ ? z : 0.0, angle_[k]);
    sx_fit_[k].add(t, beam.sx[i]);
    vertical_fit_[k].add(t, int_s_[k], int_x_[k], beam.sy[i]);
  }
}

void SpinRateFit::start(TurnContext& ctx) {
  for (std::size_t i = first_; i < first_ + n_; ++i) observe(i, 0, ctx.beam());
}

void SpinRateFit::finish(TurnContext& ctx) {
  const std::size_t n = angle_.size();
  rate.resize(n);
  rate_error.resize(n);
  sx_rate.resize(n);
  vertical_rate.resize(n);
  vertical_rate_error.resize(n);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < n; ++i) {
    // Fewer than 2 samples in the fit window (or all at one time): no rate, NaN rather
    // than a 0 that reads as a frozen spin.
    const bool fitted = angle_fit_[i].n >= 2 && angle_fit_[i].ctt > 0;
    rate[i] = fitted ? angle_fit_[i].slope_t() : nan;
    rate_error[i] = nan;
    if (fitted) {
      const OnlineRegression2& f = angle_fit_[i];
      const double T = f.t_span();
      // What the synchrotron fit leaves is second order in the oscillation (frequency
      // 2 omega_s); the straight line leaves the oscillation itself (omega_s).
      const double omega = sync_ ? 2.0 * omega_s_ : omega_s_;
      rate_error[i] = std::hypot(f.slope_t_error(), oscillation_bias_bound(f.residual_rms(), omega, T));
      if (omega_s_ > 0.0 && std::isnan(window_periods)) window_periods = omega_s_ * T / constants::two_pi;
    }
    sx_rate[i] = fitted ? sx_fit_[i].slope() : nan;
    const VerticalRateFit& v = vertical_fit_[i];
    vertical_rate[i] = v.rate(vertical_);
    vertical_rate_error[i] = vertical_ == VerticalFit::Slope ? v.slope_error(omega_s_) : nan;
    if (vertical_ == VerticalFit::Coupled) {
      const double w = v.slope(), b = v.coupled();
      if (!(std::abs(b - w) <= kDeparture * std::abs(w)) && !(std::isnan(b) && std::isnan(w))) ++vertical_fit_suspect;
    }
  }
  if (ctx.comm() && ctx.comm()->size() > 1) {
    for (auto* v : {&rate, &rate_error, &sx_rate, &vertical_rate, &vertical_rate_error})
      ctx.comm()->allgather_blocks(*v);
    std::vector<double> suspect = {static_cast<double>(vertical_fit_suspect)};
    ctx.comm()->allreduce_sum(suspect);
    vertical_fit_suspect = static_cast<std::size_t>(suspect[0]);
  }
}

void SpinRateFit::transfer(Archive& a) {
  a.vec(angle_);
  a.vec(tau0_);
  a.vec(angle_fit_);
  a.vec(sx_fit_);
  for (auto* v : {&int_s_, &int_x_, &prev_t_, &prev_ss_, &prev_sx_}) a.vec(*v);
  a.vec(vertical_fit_);
  const std::size_t n = n_;
  if (angle_.size() != n || tau0_.size() != n || angle_fit_.size() != n || sx_fit_.size() != n || int_s_.size() != n ||
      int_x_.size() != n || prev_t_.size() != n || prev_ss_.size() != n || prev_sx_.size() != n ||
      vertical_fit_.size() != n)
    throw InputError("checkpoint: the spin-rate fits do not match the beam");
}
}  // namespace sextant
