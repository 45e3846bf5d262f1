#pragma once
#include <algorithm>
#include <cmath>
#include <deque>

#include "sextant/core/error.hpp"

namespace sextant {

/// Hysteresis of a sextupole with an iron core: the field follows the set value through
/// a play (backlash) operator of half-width w, then a saturating static curve,
///   k_eff  = play_w(k_set)                (moves only when |k_set - k_eff| > w)
///   k_appl = k_sat tanh(k_eff / k_sat)    (k_sat = 0: no saturation)
/// so a rising set value reads the branch g(k - w), a falling one g(k + w): a loop of
/// width 2w whose envelope is strongly non-linear near +-k_sat (paper fig. 14: "a large
/// nonlinearity at the extreme k_s values"). width = 0 and k_sat = 0: the identity.
struct HysteresisSettings {
  double width = 0.0;       // w, T/m^2 (half-width of the loop)
  double saturation = 0.0;  // k_sat, T/m^2 (0 = linear)
};

class Hysteresis {
 public:
  explicit Hysteresis(const HysteresisSettings& s, double initial = 0.0) : s_(s), eff_(initial) {}
  double apply(double set) {
    if (set > eff_ + s_.width) eff_ = set - s_.width;
    if (set < eff_ - s_.width) eff_ = set + s_.width;
    return curve(eff_);
  }
  double curve(double k) const { return s_.saturation > 0 ? s_.saturation * std::tanh(k / s_.saturation) : k; }
  double state() const { return eff_; }
  void set_state(double e) { eff_ = e; }

 private:
  HysteresisSettings s_;
  double eff_;
};

/// The power supply and magnet between the controller's set value and the field the beam
/// sees (docs/theory.md, "Control"): an optional delay (whole controller periods), a slew-rate limit, the
/// hysteresis, and a ripple added continuously in time,
///   k_applied(t) = H(slew(delay(k_set))) + A sin(2 pi f t + phase).
struct ActuatorSettings {
  int delay_periods = 0;
  double slew_rate = 0.0;  // T/m^2 per s; 0 = unlimited
  HysteresisSettings hysteresis;
  double ripple_amplitude = 0.0;  // T/m^2
  double ripple_frequency = 5000.0;  // Hz (the schema's default)
  double ripple_phase = 0.0;      // rad
};

class Actuator {
 public:
  Actuator(const ActuatorSettings& s, double initial) : s_(s), hyst_(s.hysteresis, initial), target_(initial) {
    static_value_ = hyst_.apply(initial);
    moving_ = initial;
  }
  /// New set value at the end of a controller period of length dt (s).
  void set(double k_set, double dt) {
    queue_.push_back(k_set);
    if (static_cast<int>(queue_.size()) <= s_.delay_periods) return;
    target_ = queue_.front();
    queue_.pop_front();
    double next = target_;
    if (s_.slew_rate > 0) {
      const double step = s_.slew_rate * dt;
      next = std::clamp(target_, moving_ - step, moving_ + step);
    }
    moving_ = next;
    static_value_ = hyst_.apply(moving_);
  }
  /// Value the magnet has at time t (s), ripple included.
  double applied(double t) const {
    if (s_.ripple_amplitude == 0.0) return static_value_;
    constexpr double two_pi = 6.283185307179586477;
    return static_value_ + s_.ripple_amplitude * std::sin(two_pi * s_.ripple_frequency * t + s_.ripple_phase);
  }
  double static_value() const { return static_value_; }
  bool has_ripple() const { return s_.ripple_amplitude != 0.0; }
  /// Checkpoint state, one routine for write and read (core/serialize.hpp Archive).
  template <class A>
  void transfer(A& a) {
    double e = hyst_.state();
    a.pod(e);
    if (a.reading()) hyst_.set_state(e);
    a.deq(queue_);
    if (a.reading() && queue_.size() > static_cast<std::size_t>(std::max(0, s_.delay_periods)))
      throw InputError("checkpoint: the actuator holds more set values than its delay");
    for (double* v : {&target_, &moving_, &static_value_}) a.pod(*v);
  }

 private:
  ActuatorSettings s_;
  Hysteresis hyst_;
  std::deque<double> queue_;
  double target_, moving_ = 0.0, static_value_ = 0.0;
};
}  // namespace sextant
