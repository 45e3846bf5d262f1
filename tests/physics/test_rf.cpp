// RF bunching on the paper's ring (h = 80, V = 1.89 kV): synchrotron tune against the
// small-amplitude formula, stability of a bunched particle over 1e5 turns, and the mean
// momentum shift -(df/f)/eta of an RF frequency offset. Spin off (orbit only).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sextant/core/constants.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/tracking/tracker.hpp"

using namespace sextant;

namespace {
std::vector<double> delta_per_turn(const Ring& ring, double delta0, int turns) {
  const Kinematics k = ring.kinematics();
  ParticleState p;
  p.ptau = ptau_from_delta(k, delta0);
  std::vector<double> d;
  d.reserve(static_cast<std::size_t>(turns));
  for (int n = 0; n < turns; ++n) {
    EXPECT_EQ(track_turn(ring, p, n, TrackOptions{false, true}), -1);
    d.push_back(delta_from_ptau(k, p.ptau));
  }
  return d;
}
}  // namespace

TEST(RF, SynchrotronTuneMatchesSmallAmplitudeFormula) {
  const Ring ring = build_ring(load_scenario("", {}));
  const double eta = slip_factor(ring);
  const Reference& r = ring.reference;
  // Q_s = sqrt(h q V |eta cos phi_s| / (2 pi beta^2 E)), phi_s = pi: |cos| = 1.
  const double E = r.gamma0 * r.species.mass_MeV * 1e6;  // eV
  const double qs_formula = std::sqrt(80.0 * 1890.0 * eta / (constants::two_pi * r.beta0 * r.beta0 * E));
  EXPECT_NEAR(qs_formula, 2.24e-3, 0.005e-3);  // docs/reference-optics.md, "RF"
  // Tracked: delta(n) = A cos(2 pi Q_s n) for a small amplitude; count the turns
  // between the first and the last of many downward zero crossings.
  const auto d = delta_per_turn(ring, 1e-5, 9000);  // ~20 synchrotron periods
  std::vector<double> crossings;
  for (std::size_t n = 1; n < d.size(); ++n)
    if (d[n - 1] > 0 && d[n] <= 0) crossings.push_back(static_cast<double>(n - 1) + d[n - 1] / (d[n - 1] - d[n]));
  ASSERT_GE(crossings.size(), 10u);
  const double qs_tracked = static_cast<double>(crossings.size() - 1) / (crossings.back() - crossings.front());
  // Against the zero-amplitude tune of the 6D one-turn map: the amplitude-dependent shift
  // -phi_max^2/16 at phi_max = 2 asin(1e-5 / 6.4e-4) = 0.031 rad is -6e-5 relative
  // (measured -6.1e-5); the crossing count over 20 periods resolves ~1e-6.
  EXPECT_NEAR(qs_tracked / compute_optics(ring, false).synchrotron_tune, 1.0 - 6e-5, 3e-5);
  // The small-amplitude formula is the smooth approximation of one thin cavity per turn
  // with a constant eta: it agrees to a few 1e-4 (measured 1.9e-4 above the tracking).
  EXPECT_NEAR(qs_tracked / qs_formula, 1.0, 5e-4) << qs_tracked;
}

TEST(RF, ParticleInsideTheBucketStaysBunchedFor1e5Turns) {
  const Ring ring = build_ring(load_scenario("", {}));
  const Kinematics k = ring.kinematics();
  ParticleState p;
  p.ptau = ptau_from_delta(k, 2e-4);  // 2 sigma: the beam's largest offset
  double dmax = 0, tmax = 0, dmax_late = 0;
  for (int n = 0; n < 100000; ++n) {
    ASSERT_EQ(track_turn(ring, p, n, TrackOptions{false, true}), -1);
    const double d = std::abs(delta_from_ptau(k, p.ptau));
    dmax = std::max(dmax, d);
    if (n > 90000) dmax_late = std::max(dmax_late, d);
    tmax = std::max(tmax, std::abs(p.tau));
  }
  // The oscillation keeps its amplitude (a symplectic map, no damping or growth), and
  // the RF phase excursion stays near the small-amplitude value 2 asin(2e-4 / 6.4e-4)
  // = 0.63 rad, well inside the separatrix (pi): |tau| < a quarter wavelength C/(h beta0).
  EXPECT_NEAR(dmax, 2e-4, 2e-6);
  EXPECT_NEAR(dmax_late, 2e-4, 2e-6);
  EXPECT_LT(tmax, 0.25 * ring.circumference() / (80.0 * ring.reference.beta0));
}

TEST(RF, FrequencyOffsetShiftsTheMeanMomentumByMinusOffsetOverEta) {
  const double offset = 1e-7;  // 100 ppb: a shift of -1.14e-6, well above round-off
  const Ring ring = build_ring(load_scenario("", {"ring.rf.frequency_offset=1e-7"}));
  const double eta = slip_factor(ring);
  // Starting at delta = 0 the particle oscillates about the new centre with an
  // amplitude equal to the shift; the mean over ~50 periods has a residual below
  // amplitude / (pi * 50) < 1 %.
  const auto d = delta_per_turn(ring, 0.0, 22300);
  double mean = 0;
  for (double x : d) mean += x;
  mean /= static_cast<double>(d.size());
  EXPECT_NEAR(mean / (-offset / eta), 1.0, 0.01) << mean;
}
