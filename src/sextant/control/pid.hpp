#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace sextant {

/// Discrete PID of the paper's eq. 4, R = K_P e + K_I e_tot + K_D e_diff, updated once per
/// controller period tau (units as the scenario keys control.pid.*):
///   e      = target - measurement                          (rad)
///   e_tot  = sum over periods of e * tau                   (rad s)  -> K_I in T/m^2/(rad s)
///   e_diff = (e_n - e_{n-1}) / tau                         (rad/s)  -> K_D in T/m^2 s/rad
/// Positional form (default): output = R_n (plus `offset`, the initial guess).
/// Incremental (velocity) form: output_n = output_{n-1} + K_P (e_n - e_{n-1}) + K_I e_n tau
///   + K_D (e_n - 2 e_{n-1} + e_{n-2}) / tau, which is the difference of the positional law,
///   so the two agree exactly until a limit is hit.
/// e_diff per period (option, derivative_per_period): e_n - e_{n-1} without the 1/tau.
/// Accumulating form (one reading of the paper's "k_s was updated by eq. 4"):
///   output_n = output_{n-1} + R_n, a different law (the loop gains one integrator).
/// Derivative on the measurement (option): e_diff = -(m_n - m_{n-1}) / tau (no kick when
/// the target changes). The first update has no previous error: e_diff = 0.
/// Output limits clamp the output; anti-windup (conditional integration) stops the
/// integral from growing while the output is clamped in the direction of e.
/// The defaults are the scenario schema's (control.pid.*: the paper's loop), checked by
/// Scenario.SettingsStructDefaultsAreTheSchemas.
struct PidSettings {
  double kp = 300, ki = 0, kd = 300;
  double period = 1e-4;  // tau, s
  double target = 0.0;
  double offset = 0.0;  // positional form: output = offset + R (initial guess of k_s)
  bool incremental = false;
  bool accumulate = false;  // k_n = k_{n-1} + R_n ("k_s updated by R"): an extra integrator
  bool derivative_on_measurement = false;
  bool derivative_per_period = true;  // e_diff = e_n - e_{n-1} (no 1/tau): K_D then in T/m^2/rad
  double out_min = -1e300;  // the schema's "no limit"
  double out_max = 1e300;
  bool anti_windup = true;
};

struct PidTerms {
  double error = 0, p = 0, i = 0, d = 0, output = 0;
  bool clamped = false;
};

class Pid {
 public:
  explicit Pid(const PidSettings& s) : s_(s), output_(s.offset) {}
  const PidSettings& settings() const { return s_; }
  double output() const { return output_; }
  double integral() const { return e_tot_; }
  int64_t updates() const { return n_; }
  /// Checkpoint state (the settings come from the scenario), one routine for write and read.
  template <class A>
  void transfer(A& a) {
    for (double* v : {&output_, &e_tot_, &e1_, &m1_, &d1_}) a.pod(*v);
    a.pod(n_);
  }

  /// One controller update with the measurement of this period.
  PidTerms update(double measurement) { return update(measurement, s_.period); }
  /// One update `tau` after the last (a loop that waits for its measurement to reach an
  /// error: several periods): tau in e_tot and in the rate derivative.
  PidTerms update(double measurement, double tau) {
    PidTerms t;
    const double e = s_.target - measurement;
    t.error = e;
    double diff = 0.0;
    if (n_ > 0) diff = s_.derivative_on_measurement ? -(measurement - m1_) : e - e1_;
    if (!s_.derivative_per_period) diff /= tau;
    if (s_.accumulate) {
      t.p = s_.kp * e;
      t.i = s_.ki * (e_tot_ + e * tau);
      t.d = s_.kd * diff;
      double out = output_ + t.p + t.i + t.d;
      clamp(out);
      t.clamped = out != output_ + t.p + t.i + t.d;
      e_tot_ += e * tau;
      output_ = out;
    } else if (!s_.incremental) {
      t.p = s_.kp * e;
      t.d = s_.kd * diff;
      const double trial = e_tot_ + e * tau;
      double out = s_.offset + t.p + s_.ki * trial + t.d;
      const int side = clamp(out);
      t.clamped = side != 0;
      // Conditional integration: do not integrate further into a limit.
      if (!(s_.anti_windup && side * e * s_.ki > 0)) e_tot_ = trial;
      t.i = s_.ki * e_tot_;
      output_ = s_.anti_windup ? clamped_value(s_.offset + t.p + t.i + t.d) : out;
    } else {
      t.p = s_.kp * (n_ > 0 ? e - e1_ : e);
      t.i = s_.ki * e * tau;
      t.d = s_.kd * (diff - d1_);
      double out = output_ + t.p + t.i + t.d;
      const int side = clamp(out);
      t.clamped = side != 0;
      if (s_.anti_windup && side * e * s_.ki > 0) {
        t.i = 0.0;
        out = clamped_value(output_ + t.p + t.d);
      } else {
        e_tot_ += e * tau;
      }
      output_ = out;
    }
    t.output = output_;
    d1_ = diff;
    e1_ = e;
    m1_ = measurement;
    ++n_;
    return t;
  }

 private:
  /// Clamps to the output limits; returns +1 (at the upper), -1 (lower) or 0.
  int clamp(double& out) const {
    if (out > s_.out_max) {
      out = s_.out_max;
      return 1;
    }
    if (out < s_.out_min) {
      out = s_.out_min;
      return -1;
    }
    return 0;
  }
  double clamped_value(double v) const { return std::min(std::max(v, s_.out_min), s_.out_max); }
  PidSettings s_;
  double output_ = 0, e_tot_ = 0, e1_ = 0, m1_ = 0, d1_ = 0;
  int64_t n_ = 0;
};
}  // namespace sextant
