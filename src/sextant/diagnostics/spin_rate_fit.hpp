#pragma once
// Per-particle spin-rate fits at the polarimeter (docs/theory.md "Diagnostics"):
// an observer of the turn loop.
#include <cstddef>
#include <cstdint>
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
class SpinRateFit : public Observer {
 public:
  SpinRateFit(const Particles& beam, double revolution_period, double fit_start, RateFit fit,
              double tau_drift_per_turn);
  void start(TurnContext& ctx) override;
  void particle(std::size_t i, int64_t turn, const Particles& beam) override { observe(i, turn, beam); }
  void finish(TurnContext& ctx) override;
  void transfer(Archive& a) override;

  // After finish: per particle, every rank.
  std::vector<double> rate, rate_error, sx_rate;

 private:
  void observe(std::size_t i, int64_t turn, const Particles& beam);
  std::size_t n_;  // particles (a checkpoint must hold as many)
  double T0_, fit_start_, tau_drift_;
  bool sync_;
  std::vector<double> angle_, tau0_;
  std::vector<OnlineRegression2> angle_fit_;
  std::vector<OnlineLinearFit> sx_fit_;
};
}  // namespace sextant
