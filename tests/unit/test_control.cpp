// The discrete PID, actuator and polarimeter against hand-computed sequences and their
// definitions (control/pid.hpp, control/actuator.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sextant/control/actuator.hpp"
#include "sextant/control/pid.hpp"

using namespace sextant;

namespace {
PidSettings base() {
  PidSettings s;
  s.kp = 2.0;
  s.ki = 10.0;
  s.kd = 0.5;
  s.derivative_per_period = false;  // e_diff = (e_n - e_n-1)/tau, as the hand computation
  s.period = 0.1;
  return s;
}
std::vector<double> outputs(PidSettings s, const std::vector<double>& m) {
  Pid pid(s);
  std::vector<double> out;
  for (double x : m) out.push_back(pid.update(x).output);
  return out;
}
}  // namespace

TEST(Pid, PositionalMatchesHandComputedSequence) {
  // e = -m = -1, -0.5, 0.25; e_tot = -0.1, -0.15, -0.125; e_diff = 0, 5, 7.5 (per s)
  // R = 2 e + 10 e_tot + 0.5 e_diff = -3, 0, 3
  Pid pid(base());
  const PidTerms t0 = pid.update(1.0), t1 = pid.update(0.5), t2 = pid.update(-0.25);
  EXPECT_DOUBLE_EQ(t0.p, -2.0);
  EXPECT_DOUBLE_EQ(t0.i, -1.0);
  EXPECT_DOUBLE_EQ(t0.d, 0.0);
  EXPECT_DOUBLE_EQ(t0.output, -3.0);
  EXPECT_DOUBLE_EQ(t1.p, -1.0);
  EXPECT_DOUBLE_EQ(t1.i, -1.5);
  EXPECT_DOUBLE_EQ(t1.d, 2.5);
  EXPECT_NEAR(t1.output, 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(t2.d, 3.75);
  EXPECT_NEAR(t2.output, 3.0, 1e-14);
}

TEST(Pid, IncrementalFormIsTheSameLaw) {
  PidSettings s = base();
  const std::vector<double> m = {1.0, 0.5, -0.25, 0.3, 0.0, -1.0};
  const auto a = outputs(s, m);
  s.incremental = true;
  const auto b = outputs(s, m);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-13) << i;
}

TEST(Pid, DifferenceDerivativeAndAccumulatingForm) {
  PidSettings s = base();
  s.derivative_per_period = true;  // e_diff = 0, 0.5, 0.75 -> D = 0, 0.25, 0.375
  auto a = outputs(s, {1.0, 0.5, -0.25});
  EXPECT_DOUBLE_EQ(a[0], -3.0);
  EXPECT_NEAR(a[1], -2.5 + 0.25, 1e-15);
  EXPECT_NEAR(a[2], 0.5 - 1.25 + 0.375, 1e-15);
  s = base();
  s.accumulate = true;  // output_n = output_{n-1} + R_n, R = -3, 0, 3
  a = outputs(s, {1.0, 0.5, -0.25});
  EXPECT_DOUBLE_EQ(a[0], -3.0);
  EXPECT_NEAR(a[1], -3.0, 1e-15);
  EXPECT_NEAR(a[2], 0.0, 1e-14);
}

TEST(Pid, OutputLimitsAndAntiWindup) {
  PidSettings s;
  s.kp = s.kd = 0.0;
  s.ki = 1.0;
  s.period = 0.1;
  s.out_max = 0.5;
  // Ten periods of e = +1 push the integral to 1.0 without anti-windup, but the output
  // is held at 0.5; with anti-windup the integral stops at the limit.
  auto run = [&](bool aw) {
    s.anti_windup = aw;
    Pid pid(s);
    for (int i = 0; i < 10; ++i) EXPECT_LE(pid.update(-1.0).output, 0.5);
    const double integral = pid.integral();
    return std::make_pair(integral, pid.update(1.0).output);  // then e = -1
  };
  const auto [i_aw, out_aw] = run(true);
  const auto [i_no, out_no] = run(false);
  EXPECT_NEAR(i_aw, 0.5, 1e-12);
  EXPECT_NEAR(out_aw, 0.4, 1e-12);  // leaves the limit at once
  EXPECT_NEAR(i_no, 1.0, 1e-12);
  EXPECT_NEAR(out_no, 0.5, 1e-12);  // still held: the wound-up integral is 0.9
}

TEST(Pid, DerivativeOnMeasurementIgnoresTargetSteps) {
  PidSettings s;
  s.kp = 0.0;
  s.kd = 1.0;
  s.period = 1.0;
  s.derivative_on_measurement = true;
  Pid pid(s);
  pid.update(0.0);
  Pid copy = pid;
  EXPECT_DOUBLE_EQ(pid.update(0.0).d, 0.0);
  s.derivative_on_measurement = false;
  Pid on_error(s);
  on_error.update(0.0);
  EXPECT_DOUBLE_EQ(copy.update(0.5).d, -0.5);      // -(m_n - m_n-1)
  EXPECT_DOUBLE_EQ(on_error.update(0.5).d, -0.5);  // same when the target is fixed
}

TEST(Actuator, HysteresisFollowsItsBranches) {
  HysteresisSettings h{0.1, 0.0};
  Hysteresis hy(h);
  EXPECT_DOUBLE_EQ(hy.apply(0.05), 0.0);  // inside the play band: no change
  EXPECT_DOUBLE_EQ(hy.apply(0.5), 0.4);   // rising branch k - w
  EXPECT_DOUBLE_EQ(hy.apply(0.45), 0.4);  // reversal: held until 2w below
  EXPECT_DOUBLE_EQ(hy.apply(0.2), 0.3);   // falling branch k + w
  EXPECT_DOUBLE_EQ(hy.apply(-1.0), -0.9);
  // Saturating curve: k_sat tanh(k/k_sat), strongly non-linear near k_sat.
  Hysteresis sat(HysteresisSettings{0.0, 0.05});
  EXPECT_NEAR(sat.apply(0.001), 0.05 * std::tanh(0.02), 1e-16);
  EXPECT_NEAR(sat.apply(0.1), 0.05 * std::tanh(2.0), 1e-16);
  EXPECT_LT(sat.apply(0.1) / 0.1, 0.5 * sat.apply(0.001) / 0.001);
}

TEST(Actuator, RippleDelayAndSlew) {
  ActuatorSettings s;
  s.ripple_amplitude = 5e-4;
  s.ripple_frequency = 5000.0;
  Actuator a(s, -1e-3);
  for (double t : {0.0, 3.7e-5, 1e-4, 2.3e-3})
    EXPECT_NEAR(a.applied(t), -1e-3 + 5e-4 * std::sin(2 * M_PI * 5000.0 * t), 1e-18);
  ActuatorSettings d;
  d.delay_periods = 2;
  Actuator b(d, 0.0);
  const std::vector<double> in = {1, 2, 3, 4};
  std::vector<double> got;
  for (double v : in) {
    b.set(v, 1e-4);
    got.push_back(b.static_value());
  }
  EXPECT_EQ(got, (std::vector<double>{0, 0, 1, 2}));
  ActuatorSettings w;
  w.slew_rate = 10.0;  // T/m^2/s: 1e-3 per 1e-4 s period
  Actuator c(w, 0.0);
  c.set(0.01, 1e-4);
  EXPECT_NEAR(c.static_value(), 1e-3, 1e-18);
  c.set(0.01, 1e-4);
  EXPECT_NEAR(c.static_value(), 2e-3, 1e-18);
  c.set(-0.01, 1e-4);
  EXPECT_NEAR(c.static_value(), 1e-3, 1e-18);
}
