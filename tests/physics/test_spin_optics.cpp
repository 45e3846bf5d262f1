// Spin on the closed orbit (optics/spin_optics.hpp, docs/theory.md "Spin on the closed
// orbit") on the paper's ring: against long tracking with RF (the synchrotron-averaged
// in-plane rate of particles of momentum amplitude delta_hat), against the analytic ring
// average of the EDM rate, and the maps against element tracking order by order.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "helpers.hpp"
#include "sextant/optics/spin_optics.hpp"
#include "sextant/setup/build.hpp"

using namespace sextant;

namespace {
// The synchrotron-averaged in-plane rate of a particle launched on the closed orbit at
// delta_hat (tau = 0: the turning point of its synchrotron oscillation), by a
// least-squares fit theta = a + w t + c tau over `periods` synchrotron periods of element
// tracking with RF (the fit's tau term takes out the first-order oscillation of theta,
// which follows tau; what it leaves oscillates at 2 omega_s).
double tracked_rate(const Ring& ring, double delta_hat, int turns) {
  ParticleState p = to_state(closed_orbit(ring, delta_hat));
  p.tau = 0.0;
  p.sx = 0.0;
  p.sy = 0.0;
  p.ss = 1.0;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double theta = 0.0, prev = 0.0;
  const double t0 = ring.revolution_period();
  for (int n = 0; n <= turns; ++n) {
    if (n > 0) EXPECT_LT(track_turn(ring, p, n - 1, {true, true}), 0);
    const double ang = std::atan2(p.sx, p.ss);
    theta += std::remainder(ang - prev, constants::two_pi);
    prev = ang;
    const Eigen::Vector3d f(1.0, n * t0 - p.tau / constants::c, p.tau);
    a += f * f.transpose();
    b += f * theta;
  }
  return a.ldlt().solve(b)(1);
}
}  // namespace

// The prediction Omega(0) + K delta_hat^2 is second order in delta_hat: against tracking
// the relative error of its averaged part is O(delta_hat) (third-order terms; measured
// 1.2e-2 at 2e-4) and falls as delta_hat does (by 5.7 to 6.6 from 2e-4 to 5e-5, to a
// 2e-3 part that scales as delta_hat^2 at k_s = -0.003: effects the closed-orbit picture
// leaves out, e.g. the betatron motion the changing dispersion orbit excites). Two
// sextupole settings: none (K > 0, the second-order slip's shift of <delta> is 26 times
// the direct term) and k_s = -0.003 T/m^2, past the setting where K changes
// sign (K < 0).
TEST(SpinOptics, SynchrotronAveragedRateAgainstTrackingWithRF) {
  for (const char* ks : {"ring.sextupole.strength=0", "ring.sextupole.strength=-0.003"}) {
    const Ring ring = build_ring(load_scenario("", {ks}));
    const SpinOptics so = spin_optics(ring, 3);
    const OpticsResult o = compute_optics(ring, false);
    // The turn-time slope is the optics' slip factor (closed orbits at +-1e-4 there).
    EXPECT_NEAR(so.slip / o.slip_factor, 1.0, 1e-6) << ks;
    EXPECT_LT(so.averaged.error[1], 1e-6 * std::abs(so.averaged.value[1])) << ks;
    const int turns = static_cast<int>(std::lround(20.0 / o.synchrotron_tune));
    double largest = 0.0;
    for (double dh : {2e-4, 1e-4, 5e-5}) {
      const double w = tracked_rate(ring, dh, turns);
      const double pred = so.synchrotron_averaged_rate(dh)[1];
      const double rel = (w - pred) / (pred - so.tracked.rate[1]);
      std::printf("SPIN_OPTICS %s delta_hat %.0e: tracked %.6e predicted %.6e rad/s, relative %.2e\n", ks, dh, w,
                  pred, rel);
      EXPECT_LT(std::abs(rel), 2e-2) << ks << " " << dh;
      if (dh == 2e-4) largest = std::abs(rel);
      if (dh == 5e-5) EXPECT_LT(std::abs(rel), largest / 3) << ks;
    }
  }
}

// The maps' closed-orbit rates against element tracking: the difference falls by more
// than ten per order until the round-off of one turn's rotation (a few 1e-16 rad per turn,
// 1e-10 rad/s) is reached.
TEST(SpinOptics, MapRatesConvergeToTrackingWithTheOrder) {
  const Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=-0.0017"}));
  double previous = 0.0;
  for (int order = 1; order <= 5; ++order) {
    const double e = spin_optics(ring, order).map_rate_error;
    std::printf("SPIN_OPTICS map order %d: largest rate difference %.2e rad/s\n", order, e);
    if (previous > 1e-8) EXPECT_LT(e, 0.1 * previous) << order;
    if (order >= 4) EXPECT_LT(e, 1e-9) << order;
    previous = e;
  }
}

// docs/theory.md: K changes sign at k_s = -0.00184 T/m^2 (between -0.0018 and -0.0019),
// and the EDM-free ideal ring has no vertical rate at any delta.
TEST(SpinOptics, AveragedRateCoefficientChangesSignNearMinus0p00184) {
  const SpinOptics a = spin_optics(build_ring(load_scenario("", {"ring.sextupole.strength=-0.0018"})), 3);
  const SpinOptics b = spin_optics(build_ring(load_scenario("", {"ring.sextupole.strength=-0.0019"})), 3);
  EXPECT_GT(a.averaged.value[1], 0.0);
  EXPECT_LT(b.averaged.value[1], 0.0);
  const double zero = -0.0018 - 0.0001 * a.averaged.value[1] / (a.averaged.value[1] - b.averaged.value[1]);
  EXPECT_NEAR(zero, -0.00184, 5e-6);
  for (const SpinOptics* s : {&a, &b}) {
    EXPECT_EQ(s->tracked.rate[0], 0.0);
    EXPECT_EQ(s->d_rate.value[0], 0.0);
  }
}
