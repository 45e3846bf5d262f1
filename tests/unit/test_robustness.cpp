// Regression tests for inputs that crashed or were silently wrong: each failed before its fix.
#include <gtest/gtest.h>

#include "sextant/app/runner.hpp"

using namespace sextant;

TEST(Robustness, AnActuatorDelayLongerThanTheRunHoldsTheInitialValue) {
  // 3e5 s is 3e9 periods of 0.1 ms: it overflowed an int and acted as no delay. The set
  // value never arrives within a 2 ms run, so the magnet keeps k_s = 0 throughout.
  const RunOutcome r =
      run_scenario(load_scenario("", {"tracking.duration=0.002", "output.hdf5=false", "control.actuator.delay=3e5"}));
  for (const auto& s : r.control->samples()) EXPECT_EQ(s.family.front().applied, 0.0);
  EXPECT_EQ(r.result.final_sextupole_strength, 0.0);
  const RunOutcome none = run_scenario(load_scenario("", {"tracking.duration=0.002", "output.hdf5=false"}));
  EXPECT_NE(none.result.final_sextupole_strength, 0.0);  // without the delay the loop acts
}

TEST(Robustness, ThreadCountsBeyondTheLimitAreBadInput) {
  // The OpenMP runtime crashed (SIGSEGV) at 1e5 threads from Python.
  EXPECT_THROW(resolve_threads(100000), InputError);
  EXPECT_EQ(resolve_threads(1), 1);
}

TEST(Robustness, AScanWithoutValuesIsBadInput) {
  // run_scan took front() of an empty list (SIGSEGV from Python).
  EXPECT_THROW(run_scan(load_scenario("", {}), "ring.sextupole.strength", {}, "", 1), InputError);
}
