// Short versions of the examples in examples/: the physics trend each study shows, on
// fewer particles and shorter runs than the examples themselves.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sextant/app/runner.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/optics/optics.hpp"

using namespace sextant;

namespace {
const std::string kExamples = std::string(SEXTANT_SOURCE_DIR) + "/examples/";
// 12 particles (quantiles of the same truncated Gaussian) and 5 ms (2.9 synchrotron
// periods; the synchrotron-averaged fit needs no whole number of them).
Scenario short_scenario(const std::string& example, std::vector<std::string> sets = {}) {
  sets.push_back("beam.particles=12");
  sets.push_back("tracking.duration=0.005");
  return load_scenario(kExamples + example + "/scenario.yaml", sets);
}
std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
RunOutcome run(const Scenario& sc) {
  RunOptions o;
  o.record = false;
  return run_scenario(sc, o);
}
}  // namespace

TEST(Examples, FixedSextupoleScanIsLinearWithANegativeZeroCrossing) {
  const ScanResult s = run_scan(short_scenario("fixed-sextupole-scan"), "ring.sextupole.strength",
                                {"-0.004", "-0.002", "0", "0.002"}, "", 0);
  // k_s enters the second-order rate linearly (a sextupole field is linear in k_s, and
  // its k_s^2 effects are of the fourth order in the offsets): R^2 close to 1.
  EXPECT_GT(s.fit.r2, 0.99);
  EXPECT_GT(s.fit.c[1], 0.0);  // d(rate)/dk_s > 0 in sextant's signs (docs/theory.md)
  // The documented sign: negative, like the paper's -0.00134 T/m^2.
  EXPECT_LT(s.zero_crossing, -0.0005);
  EXPECT_GT(s.zero_crossing, -0.003);
}

TEST(Examples, RateVsDeltaIsEvenWithRFAndTheOptimumCutsTheSpreadTenfold) {
  const RunOutcome none = run(short_scenario("rate-vs-delta", {"ring.sextupole.strength=0"}));
  // With RF the first-order part averages out of the synchrotron-averaged rate: the odd
  // term at delta = 2e-4 is a small fraction of the even one.
  const auto& c = none.summary.rate_vs_delta.c;
  EXPECT_LT(std::abs(c[1]) * 2e-4, 0.05 * std::abs(c[2]) * 4e-8) << c[1] << " " << c[2];
  const ScanResult s = run_scan(short_scenario("rate-vs-delta"), "ring.sextupole.strength", {"-0.004", "0"}, "", 0);
  const RunOutcome best = run(short_scenario("rate-vs-delta", {"ring.sextupole.strength=" + num(s.zero_crossing)}));
  EXPECT_LT(10.0 * best.result.spin_rate_rms, none.result.spin_rate_rms)
      << best.result.spin_rate_rms << " vs " << none.result.spin_rate_rms;
}

TEST(Examples, SensitivityToKsIsSecondOrderAndToTheRFFrequencyFirstOrder) {
  const double ks = -0.00164862;  // the optimum of examples/fixed-sextupole-scan
  auto fit = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> sets = {"ring.sextupole.strength=" + num(ks)};  // extra may override it
    sets.insert(sets.end(), extra.begin(), extra.end());
    return run(short_scenario("fixed-sextupole-sensitivity", sets)).summary.rate_vs_delta;
  };
  auto at = [](const Poly2& p, double d) { return p.c[0] + p.c[1] * d + p.c[2] * d * d; };
  const Poly2 base = fit({}), ks1 = fit({"ring.sextupole.strength=" + num(1.01 * ks)}),
              rf = fit({"ring.rf.frequency_offset=1e-9"});
  // +1 % k_s: nothing at delta = 0, a change growing as delta^2 (paper: -0.2, -0.7 mrad/s).
  const double k1 = at(ks1, 1e-4) - at(base, 1e-4), k2 = at(ks1, 2e-4) - at(base, 2e-4);
  EXPECT_LT(std::abs(at(ks1, 0) - at(base, 0)), 0.05 * std::abs(k2));
  EXPECT_LT(k2, 0.0);
  EXPECT_NEAR(k2 / k1, 4.0, 0.6);
  // 1 ppb of RF frequency shifts the mean momentum by -(df/f)/eta = -1.14e-8, which moves
  // every rate by the first-order coefficient d(rate)/d(delta) of the closed orbits
  // (-51 rad/s per 1e-4): +5.84 mrad/s. The second-order term adds 2 c2 delta ddelta
  // = 2 * 3.6e6 * 2e-4 * 1.1e-8 = 1.6e-5 rad/s (0.3 %) at 2e-4: 1 % tolerance.
  const Ring ring = build_ring(short_scenario("fixed-sextupole-sensitivity", {"ring.sextupole.strength=" + num(ks)}));
  const double first_order = (closed_orbit_rate(ring, 1e-4) - closed_orbit_rate(ring, -1e-4)) / 2e-4;
  const double expected = first_order * (-1e-9 / slip_factor(ring));
  EXPECT_NEAR(at(rf, 0) - at(base, 0), expected, 0.01 * std::abs(expected));
  EXPECT_NEAR(at(rf, 2e-4) - at(base, 2e-4), expected, 0.01 * std::abs(expected));
}
