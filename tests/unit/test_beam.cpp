#include <gtest/gtest.h>

#include <cmath>

#include "sextant/setup/build.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/run/beam_run.hpp"

using namespace sextant;

TEST(Beam, QuantilesAreSymmetricTruncatedAndGaussian) {
  const auto d = truncated_gaussian_quantiles(74, 1e-4, 2.0);
  ASSERT_EQ(d.size(), 74u);
  for (std::size_t i = 0; i < d.size(); ++i) {
    EXPECT_NEAR(d[i], -d[d.size() - 1 - i], 1e-18);
    EXPECT_LT(std::abs(d[i]), 2e-4);
    if (i) {
      EXPECT_GT(d[i], d[i - 1]);
    }
  }
  // rms of a Gaussian truncated at 2 sigma: sigma * sqrt(1 - 2*2*phi(2)/(2 Phi(2) - 1)) = 0.8796 sigma.
  double v = 0;
  for (double x : d) v += x * x;
  EXPECT_NEAR(std::sqrt(v / 74) / 1e-4, 0.8796, 0.01);  // quantile sampling of 74 points: ~1 % of the rms
}

TEST(Beam, SingleParticleUsesDeltaAndClosedOrbitLaunch) {
  Scenario sc = load_scenario("", {"beam.particles=1", "beam.momentum.delta=1e-4", "beam.launch=closed_orbit"});
  Ring ring = build_ring(sc);
  std::vector<double> d;
  const Particles b = build_beam(sc, ring, d);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_DOUBLE_EQ(d[0], 1e-4);
  // At the polarimeter (entrance of the first deflector) the closed orbit sits near D * delta ~ 5 mm.
  EXPECT_GT(b.x[0], 4e-3);
  EXPECT_LT(b.x[0], 6e-3);
}

TEST(Beam, SeededRandomBeamIsReproducibleAndChangesWithSeed) {
  auto draw = [](int seed) {
    Scenario sc = load_scenario("", {"beam.momentum.distribution=random", "beam.transverse.radius=2e-3",
                                     "beam.seed=" + std::to_string(seed), "ring.rf.enabled=false"});
    Ring ring = build_ring(sc);
    std::vector<double> d;
    Particles b = build_beam(sc, ring, d);
    return std::make_pair(d, b.x);
  };
  const auto a = draw(7), b = draw(7), c = draw(8);
  EXPECT_EQ(a.first, b.first);
  EXPECT_EQ(a.second, b.second);
  EXPECT_NE(a.first, c.first);
  for (double x : a.second) EXPECT_LE(std::abs(x), 2e-3);
}

TEST(SpinCoherence, SyntheticRatesGiveOneRadianOverRms) {
  // Rates +-r (half each): rms spread r, so the angle spread reaches 1 rad at t = 1/r.
  std::vector<double> rates;
  for (int i = 0; i < 50; ++i) rates.push_back(i % 2 ? 2e-3 : -2e-3);
  EXPECT_NEAR(spin_coherence_time(rates), 500.0, 1e-9);
  for (double& r : rates) r += 1.0;  // a common rate does not decohere
  EXPECT_NEAR(spin_coherence_time(rates), 500.0, 1e-6);
  EXPECT_TRUE(std::isinf(spin_coherence_time({3.0})));
}

TEST(Beam, GaussianPhaseSpaceFromEmittancesHasTheTwissSizes) {
  // x = sqrt(eps beta) u, px = -sqrt(eps/beta)(alpha u + v): <x^2> = eps beta,
  // <x px> = -eps alpha, <px^2> = eps gamma. 4000 draws: ~2 % statistical error on an rms.
  Scenario sc = load_scenario("", {"beam.particles=4000", "beam.transverse.emittance_x=1e-6",
                                   "beam.transverse.emittance_y=2e-6", "control.pid.enabled=false"});
  Ring ring = build_ring(sc);
  std::vector<double> d;
  const Particles b = build_beam(sc, ring, d);
  const TwissPoint t = compute_optics(ring, true).twiss.front();
  double xx = 0, xp = 0, pp = 0, yy = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    xx += b.x[i] * b.x[i];
    xp += b.x[i] * b.px[i];
    pp += b.px[i] * b.px[i];
    yy += b.y[i] * b.y[i];
  }
  const double n = static_cast<double>(b.size());
  EXPECT_NEAR(std::sqrt(xx / n) / std::sqrt(1e-6 * t.beta_x), 1.0, 0.05);
  EXPECT_NEAR(std::sqrt(yy / n) / std::sqrt(2e-6 * t.beta_y), 1.0, 0.05);
  const double gx = (1.0 + t.alpha_x * t.alpha_x) / t.beta_x;
  EXPECT_NEAR(std::sqrt(pp / n) / std::sqrt(1e-6 * gx), 1.0, 0.05);
  // Emittance from the second moments: sqrt(<x^2><px^2> - <x px>^2) = eps.
  EXPECT_NEAR(std::sqrt(xx * pp - xp * xp) / n / 1e-6, 1.0, 0.07);
}
