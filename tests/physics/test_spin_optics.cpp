// Spin on the closed orbit (optics/spin_optics.hpp, docs/theory.md "Spin on the closed
// orbit") on the paper's ring: against long tracking with RF (the synchrotron-averaged
// in-plane rate of particles of momentum amplitude delta_hat), against the analytic ring
// average of the EDM rate, and the maps against element tracking order by order.
#include <gtest/gtest.h>

#include "helpers.hpp"
#include "sextant/optics/spin_optics.hpp"
#include "sextant/setup/build.hpp"

using namespace sextant;

namespace {
// The mean in-plane rate of a particle tracked `turns` turns from p (RF on or off): the
// weighted Birkhoff average of its angle increments over its time increments (weights
// exp(-1/(u (1 - u))), u the fraction of the turns: Das, Sander, Saiki and Yorke,
// Nonlinearity 30 (2017) 2473), which converges faster than any power of the turns for a
// quasi-periodic motion (betatron and synchrotron oscillations) where a straight-line fit
// of the angle keeps an error of the oscillations' amplitude over the window.
// Both means of one tracked run: the in-plane rate (angle increments) and ds_y/dt (s_y
// increments), over the same time increments.
struct TrackedRates {
  double in_plane = 0, vertical = 0;
};
TrackedRates tracked_rates(const Ring& ring, ParticleState p, int turns, bool rf) {
  const double t0 = ring.revolution_period();
  double angle = std::atan2(p.sx, p.ss), sy = p.sy, t = -p.tau / constants::c, sum_a = 0.0, sum_v = 0.0, sum_t = 0.0;
  for (int n = 1; n <= turns; ++n) {
    EXPECT_LT(track_turn(ring, p, n - 1, {true, rf}), 0);
    const double a = std::atan2(p.sx, p.ss), tn = n * t0 - p.tau / constants::c;
    const double u = (n - 0.5) / turns, w = std::exp(-1.0 / (u * (1.0 - u)));
    sum_a += w * std::remainder(a - angle, constants::two_pi);
    sum_v += w * (p.sy - sy);
    sum_t += w * (tn - t);
    angle = a;
    sy = p.sy;
    t = tn;
  }
  return {sum_a / sum_t, sum_v / sum_t};
}
double tracked_rate(const Ring& ring, ParticleState p, int turns, bool rf) {
  return tracked_rates(ring, p, turns, rf).in_plane;
}

// A particle on the closed orbit at delta_hat (tau = 0: the turning point of its
// synchrotron oscillation), spin longitudinal.
ParticleState on_closed_orbit(const Ring& ring, double delta_hat) {
  ParticleState p = to_state(closed_orbit(ring, delta_hat));
  p.tau = 0.0;
  p.sx = 0.0;
  p.sy = 0.0;
  p.ss = 1.0;
  return p;
}
}  // namespace

// The prediction Omega(0) + K delta_hat^2 is second order in delta_hat: against tracking
// the relative error of its averaged part is O(delta_hat) (third-order terms; measured
// 1.1e-2 to 1.2e-2 at 2e-4, 2e-3 at 1e-4, 7e-4 to 1.3e-3 at 5e-5). Two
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
      const double w = tracked_rate(ring, on_closed_orbit(ring, dh), turns, true);
      const double pred = so.synchrotron_averaged_rate(dh)[1];
      const double rel = (w - pred) / (pred - so.tracked.rate[1]);
      std::printf("SPIN_OPTICS %s delta_hat %.0e: tracked %.6e predicted %.6e rad/s, relative %.2e\n", ks, dh, w, pred,
                  rel);
      EXPECT_LT(std::abs(rel), 2e-2) << ks << " " << dh;
      if (dh == 2e-4) largest = std::abs(rel);
      if (dh == 5e-5) {
        EXPECT_LT(std::abs(rel), largest / 3) << ks;
      }
    }
  }
}

// The synchrotron average measured (track_synchrotron_average) beside the formula. On
// the ideal ring the formula's in-plane K stands (within 0.5 %, the formula's
// second-order truncation at delta_hat = 1e-4 being 2e-3 above) and nothing is flagged.
// With a radial field of 1 nT (a vertical rate to average: the false EDM of
// examples/radial-field) the tracked vertical K agrees with a separate long measurement
// (20 synchrotron periods of a +-1e-4 pair, one particle at a time) to 1 %, and the
// formula's is 20 % (cw) below it: flagged. Before the measurement the formula's value
// was reported alone.
TEST(SpinOptics, SynchrotronAverageMeasuredBesideTheFormula) {
  {
    const Ring ring = build_ring(load_scenario("", {}));
    SpinOptics so = spin_optics(ring, 3);
    track_synchrotron_average(ring, so, compute_optics(ring, false).synchrotron_tune);
    ASSERT_TRUE(so.averaged_not_tracked.empty()) << so.averaged_not_tracked;
    EXPECT_NEAR(so.averaged_tracked.value[1] / so.averaged.value[1], 1.0, 5e-3);
    EXPECT_LT(so.averaged_tracked.error[1], 5e-3 * std::abs(so.averaged.value[1]));
    EXPECT_EQ(so.averaged_disagreement(Frame::cw()), "");
  }
  const Ring ring = build_ring(load_scenario("", {"ring.imperfections.radial_field=1e-9"}));
  SpinOptics so = spin_optics(ring, 3);
  const OpticsResult o = compute_optics(ring, false);
  track_synchrotron_average(ring, so, o.synchrotron_tune);
  ASSERT_TRUE(so.averaged_not_tracked.empty());
  const double k_tracked = -so.averaged_tracked.value[0], k_formula = -so.averaged.value[0];  // ds_y/dt's
  const int turns = static_cast<int>(std::lround(20.0 / o.synchrotron_tune));
  const double dh = 1e-4;
  const double pair = 0.5 * (tracked_rates(ring, on_closed_orbit(ring, dh), turns, true).vertical +
                             tracked_rates(ring, on_closed_orbit(ring, -dh), turns, true).vertical);
  const double k_long = (pair - so.tracked.vertical_rate()) / (dh * dh);
  std::printf("SPIN_OPTICS radial field 1 nT, vertical K: formula %.5e, tracked %.5e +- %.1e, long run %.5e rad/s\n",
              k_formula, k_tracked, so.averaged_tracked.error[0], k_long);
  EXPECT_NEAR(k_tracked / k_long, 1.0, 1e-2);
  EXPECT_LT(so.averaged_tracked.error[0], 1e-2 * std::abs(k_tracked));
  EXPECT_NEAR(k_formula / k_tracked, 0.80, 0.02);
  EXPECT_NE(so.averaged_disagreement(Frame::cw()).find("vertical"), std::string::npos);
  EXPECT_EQ(so.averaged_disagreement(Frame::cw()).find("in-plane"), std::string::npos);
}

// With the EDM (1e-29 e cm) the closed-orbit vertical rate is the signal and barely
// depends on delta, but a particle's spin swings in the plane with its momentum,
// theta = (Omega_y'/omega_s) delta_hat sin(omega_s t), and the EDM turns only its
// longitudinal part: <cos theta> = 1 - (Omega_y' delta_hat/omega_s)^2/4, so the averaged
// vertical rate has K = -vertical_rate (Omega_y'/omega_s)^2/4, 5.7e-6 rad/s on hybrid696
// (5e-5 of the signal at delta_hat = 1e-4). The tracked K gives it to 1 %; the formula,
// which keeps the spin longitudinal, has 4e-10.
TEST(SpinOptics, SynchrotronAverageOfTheEdmSignalAgainstTheSpinsInPlaneSwing) {
  const Ring ring = build_ring(load_scenario("", {"species.edm=1e-29"}));
  SpinOptics so = spin_optics(ring, 3);
  const OpticsResult o = compute_optics(ring, false);
  track_synchrotron_average(ring, so, o.synchrotron_tune);
  const double omega_s = constants::two_pi * o.synchrotron_tune / ring.revolution_period();
  const double swing = so.d_rate.value[1] / omega_s;
  const double expected = -so.tracked.vertical_rate() * swing * swing / 4.0;
  const double k_tracked = -so.averaged_tracked.value[0];
  std::printf("SPIN_OPTICS EDM 1e-29: vertical K tracked %.5e, from the in-plane swing %.5e, formula %.3e rad/s\n",
              k_tracked, expected, -so.averaged.value[0]);
  EXPECT_NEAR(k_tracked / expected, 1.0, 1e-2);
  EXPECT_LT(std::abs(so.averaged.value[0]), 1e-3 * std::abs(expected));
}

// Where there is nothing to average, or the particles at delta_hat do not oscillate (20 V:
// a bucket lower than 1e-4), nothing is measured and the reason is given (NaN, nothing
// flagged). Only the step of the closed-orbit spin optics is needed here.
TEST(SpinOptics, SynchrotronAverageNotMeasuredWithoutAClosedOscillation) {
  {
    const Ring ring = build_ring(load_scenario("", {"ring.rf.enabled=false"}));
    SpinOptics so;
    so.step = 1e-4;
    track_synchrotron_average(ring, so, compute_optics(ring, false).synchrotron_tune);
    EXPECT_NE(so.averaged_not_tracked.find("no RF"), std::string::npos) << so.averaged_not_tracked;
    EXPECT_TRUE(std::isnan(so.averaged_tracked.value[0]));
    EXPECT_EQ(so.averaged_disagreement(Frame::cw()), "");
  }
  const Ring ring = build_ring(load_scenario("", {"ring.rf.voltage=20"}));
  SpinOptics so;
  so.step = 1e-4;
  track_synchrotron_average(ring, so, compute_optics(ring, false).synchrotron_tune, 2);
  EXPECT_NE(so.averaged_not_tracked.find("outside the RF bucket"), std::string::npos) << so.averaged_not_tracked;
  EXPECT_TRUE(std::isnan(so.averaged_tracked.value[1]));
  EXPECT_EQ(so.averaged_disagreement(Frame::cw()), "");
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
    if (previous > 1e-8) {
      EXPECT_LT(e, 0.1 * previous) << order;
    }
    if (order >= 4) {
      EXPECT_LT(e, 1e-9) << order;
    }
    previous = e;
  }
}

// docs/theory.md: K changes sign at k_s = -0.00184 T/m^2 (between -0.0018 and -0.0019),
// and the EDM-free ideal ring has no vertical rate at any delta or betatron amplitude.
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
    // The betatron terms of the vertical rate vanish by midplane symmetry: zero within
    // their error (the start phases' spread), which is 1e-11 of the in-plane term.
    EXPECT_EQ(s->action_x.value[0], 0.0);
    EXPECT_LE(std::abs(s->action_y.value[0]), s->action_y.error[0]);
    EXPECT_LT(s->action_y.error[0], 1e-10 * std::abs(s->action_y.value[1]));
  }
}

// The betatron terms against tracking with RF: particles with only an x or a y betatron
// amplitude (launched on the closed orbit at delta = 0 plus 1 mm), and the default beam's
// launch on the design orbit at delta (its betatron amplitude D delta about its closed
// orbit: J_x ~ delta^2, so K_x J_x adds to K delta_hat^2 at the same order).
TEST(SpinOptics, BetatronAndMomentumAveragedRateAgainstTrackingWithRF) {
  for (const char* ks : {"ring.sextupole.strength=0", "ring.sextupole.strength=-0.003"}) {
    const Ring ring = build_ring(load_scenario("", {ks}));
    const SpinOptics so = spin_optics(ring, 3);
    const OpticsResult o = compute_optics(ring, false);
    const int turns = static_cast<int>(std::lround(20.0 / o.synchrotron_tune));
    for (int plane = 0; plane < 2; ++plane) {
      const Derivative& k = plane == 0 ? so.action_x : so.action_y;
      EXPECT_LT(k.error[1], 1e-3 * std::abs(k.value[1])) << ks << plane;
    }
    struct Launch {
      double x, y, delta, tolerance;
    };
    for (const Launch l : {Launch{1e-3, 0, 0, 2e-3}, Launch{0, 1e-3, 0, 2e-3}, Launch{0, 0, 1e-4, 5e-3},
                           Launch{0, 0, -1e-4, 5e-3}, Launch{0, 0, 5e-5, 5e-3}}) {
      ParticleState p;
      p.x = l.x;
      p.y = l.y;
      p.ptau = ptau_from_delta(ring.kinematics(), l.delta);
      p.ss = 1.0;
      const auto j = so.actions(p.x, p.px, p.y, p.py, l.delta);
      const double w = tracked_rate(ring, p, turns, true);
      const double pred = so.averaged_rate(std::abs(l.delta), j[0], j[1])[1];
      const double rel = (w - pred) / (pred - so.tracked.rate[1]);
      std::printf(
          "SPIN_OPTICS %s x %.0e y %.0e delta %.0e: J_x %.3e J_y %.3e m, tracked %.6e predicted %.6e rad/s, "
          "relative %.2e\n",
          ks, l.x, l.y, l.delta, j[0], j[1], w, pred, rel);
      EXPECT_LT(std::abs(rel), l.tolerance) << ks << " " << l.x << " " << l.y << " " << l.delta;
    }
  }
}

// A beam's predicted rates take each particle's synchrotron amplitude from its delta and
// its tau: delta_hat^2 = delta^2 + (omega_s tau / (eta c))^2. A particle at delta_hat,
// tau = 0 and one at delta = 0, tau = eta c delta_hat / omega_s lie on one linear
// synchrotron ellipse: the same predicted rate, and tracking with RF gives both within
// the second-order prediction's error (5e-3 of the averaged part). The ellipse is the
// small-phase limit of the bucket: at delta_hat = 5e-5 the tau launch is 0.26 rad of RF
// phase (measured: 1.3e-3 and 1.0e-3 here); at 1e-4 (0.52 rad) the tau launch's rate is
// 0.7 % off the delta launch's. Without RF nothing is predicted.
TEST(SpinOptics, PredictedRatesFollowTheSynchrotronEllipse) {
  const Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=-0.003"}));
  const SpinOptics so = spin_optics(ring, 3);
  const OpticsResult o = compute_optics(ring, false);
  const double omega_s = constants::two_pi * o.synchrotron_tune / ring.revolution_period();
  const double delta_hat = 5e-5;
  Particles beam;
  beam.resize(2);
  beam.set(0, on_closed_orbit(ring, delta_hat));
  ParticleState b = on_closed_orbit(ring, 0.0);
  b.tau = so.slip * constants::c * delta_hat / omega_s;
  beam.set(1, b);
  const PredictedRates pr = predict_in_plane_rates(so, beam, 0, 2, ring.kinematics(), omega_s);
  ASSERT_EQ(pr.not_predicted, "");
  ASSERT_EQ(pr.rate.size(), 2u);
  // Equal but for the closed orbit's second-order dispersion in the delta launch's actions.
  EXPECT_NEAR(pr.rate[1], pr.rate[0], 1e-6 * std::abs(pr.rate[0] - so.tracked.rate[1]));
  const int turns = static_cast<int>(std::lround(20.0 / o.synchrotron_tune));
  for (int i = 0; i < 2; ++i) {
    const double w = tracked_rate(ring, beam.get(static_cast<std::size_t>(i)), turns, true);
    const double rel =
        (w - pr.rate[static_cast<std::size_t>(i)]) / (pr.rate[static_cast<std::size_t>(i)] - so.tracked.rate[1]);
    std::printf("SPIN_OPTICS predicted, particle %d (tau %.3e m): tracked %.6e predicted %.6e rad/s, relative %.2e\n",
                i, beam.tau[static_cast<std::size_t>(i)], w, pr.rate[static_cast<std::size_t>(i)], rel);
    EXPECT_LT(std::abs(rel), 5e-3) << i;
  }
  EXPECT_NE(predict_in_plane_rates(so, beam, 0, 2, ring.kinematics(), 0.0).not_predicted, "");
}

// The orders the expansion omits, measured (check_omitted_orders) for a beam shaped like
// examples/spin-analysis' (delta_hat up to 1.9e-4, J_x up to 1.6e-6 m, J_y up to 3.3e-7 m;
// k_s = 0): along delta_hat alone the residual falls by 4 (3.5 to 5) from full to half
// delta_hat^2 — the expansion is right to second order in delta_hat and the next term is
// delta_hat^4 (measured 4.3); along J_x alone it halves (an error of K_x with RF, 9e-5 of
// it); and at two points inside the beam's box that are not on the check's axes, pairs tracked separately here (one particle at a time, 24 synchrotron
// periods, +-delta with betatron phases 0 and pi) differ from the prediction by less than
// the estimate there, which itself is a small fraction (< 2 %) of the rate's predicted
// change from the closed orbit's.
TEST(SpinOptics, OmittedOrdersEstimateCoversTrackedRatesInsideTheBeam) {
  const Ring ring = build_ring(load_scenario("", {"ring.sextupole.strength=0"}));
  const SpinOptics so = spin_optics(ring, 3);
  const OpticsResult o = compute_optics(ring, false);
  const double omega_s = constants::two_pi * o.synchrotron_tune / ring.revolution_period();
  const double box[3] = {3.6e-8, 1.6e-6, 3.3e-7};
  // A particle at (delta_hat^2, J_x, J_y) = f * box, on the closed orbit at +-delta_hat
  // (tau = 0) with betatron phase 0 (+) or pi (-) in both planes.
  auto particle = [&](const std::array<double, 3>& f, bool plus) {
    Vector6 z = closed_orbit(ring, (plus ? 1.0 : -1.0) * std::sqrt(f[0] * box[0]));
    const double c = plus ? 1.0 : -1.0;
    const double ax = std::sqrt(2.0 * f[1] * box[1] * so.beta_x), ay = std::sqrt(2.0 * f[2] * box[2] * so.beta_y);
    z[0] += c * ax, z[1] -= c * ax / so.beta_x * so.alpha_x;
    z[2] += c * ay, z[3] -= c * ay / so.beta_y * so.alpha_y;
    ParticleState p = to_state(z);
    p.tau = 0.0;
    p.sx = p.sy = 0.0;
    p.ss = 1.0;
    return p;
  };
  const std::array<double, 3> inside[2] = {{0.5, 0.3, 0.7}, {0.8, 0.8, 0.2}};
  Particles beam;
  beam.resize(7);
  beam.set(0, particle({1, 0, 0}, true));  // the box's corners along each axis
  beam.set(1, particle({0, 1, 0}, true));
  beam.set(2, particle({0, 0, 1}, true));
  for (int i = 0; i < 2; ++i)
    for (int side = 0; side < 2; ++side) beam.set(3 + 2 * i + side, particle(inside[i], side == 0));
  PredictedRates pr = predict_in_plane_rates(so, beam, 0, beam.size(), ring.kinematics(), omega_s);
  ASSERT_EQ(pr.not_predicted, "");
  check_omitted_orders(ring, so, ring.kinematics(), o.synchrotron_tune, pr);
  ASSERT_EQ(pr.not_checked, "");
  ASSERT_EQ(pr.omitted.size(), beam.size());
  const double ratio = pr.residual[0] / pr.residual_half[0];
  std::printf("SPIN_OPTICS omitted orders: residuals %.3e %.3e %.3e %.3e rad/s, delta_hat^2 full/half %.3f\n",
              pr.residual[0], pr.residual[1], pr.residual[2], pr.residual[3], ratio);
  EXPECT_GT(ratio, 3.5);
  EXPECT_LT(ratio, 5.0);
  // Along J_x alone it halves with J (measured 2.000): linear in J, an error of K_x with
  // RF (the ellipse runs that give K_x have none), 9e-5 of K_x here.
  const double ratio_x = pr.residual[1] / pr.residual_half[1];
  EXPECT_GT(ratio_x, 1.8);
  EXPECT_LT(ratio_x, 2.2);
  EXPECT_LT(std::abs(pr.residual[1] / (so.action_x.value[1] * box[1])), 2e-4);
  const int turns = static_cast<int>(std::lround(24.0 / o.synchrotron_tune));
  for (int i = 0; i < 2; ++i) {
    const std::size_t a = 3 + 2 * static_cast<std::size_t>(i), b = a + 1;
    const double tracked = 0.5 * (tracked_rate(ring, beam.get(a), turns, true) + tracked_rate(ring, beam.get(b), turns, true));
    const double predicted = 0.5 * (pr.rate[a] + pr.rate[b]), estimate = 0.5 * (pr.omitted[a] + pr.omitted[b]);
    std::printf("SPIN_OPTICS omitted orders at %.1f %.1f %.1f of the box: tracked - predicted %.3e, estimate %.3e rad/s, "
                "predicted change %.3e rad/s\n",
                inside[i][0], inside[i][1], inside[i][2], tracked - predicted, estimate, predicted - so.tracked.rate[1]);
    EXPECT_LT(std::abs(tracked - predicted), estimate) << i;
    EXPECT_LT(estimate, 0.02 * std::abs(predicted - so.tracked.rate[1])) << i;
  }
  // Without RF: not checked, and why.
  PredictedRates none = pr;
  check_omitted_orders(ring, so, ring.kinematics(), 0.0, none);
  EXPECT_NE(none.not_checked, "");
  EXPECT_TRUE(none.omitted.empty());
}

namespace {
double distance(const Vector3& a, const Vector3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
}  // namespace

// The invariant spin field off the magic momentum (p0 = 800 MeV/c: nu0 = 0.2308, about
// G gamma - (G + 1)/gamma = 0.2309 of an all-electric ring, Jackson eq. 11.171; n0
// vertical), where both methods apply: stroboscopic averaging on the maps and the
// first-order solution from element tracking differ by the square of the amplitude
// (the cube where midplane symmetry removes the even terms), and by no more than the
// first order's own error estimate; the average is invariant over one turn, and the same
// on the maps as on the elements.
TEST(InvariantSpinField, StroboscopicAgainstFirstOrderOffMagic) {
  const Ring ring = build_ring(load_scenario("", {"reference.momentum=800"}));
  const OneTurnMaps maps = build_one_turn_maps(ring, 3);
  const double a = 1e-3;
  // (x, y), a vertical angle, x alone; then the same at half the amplitude.
  const std::vector<std::array<double, 4>> points = {{a, 0, a, 0},         {0, 0, 0, a / 20},         {a, 0, 0, 0},
                                                     {a / 2, 0, a / 2, 0}, {0, 0, 0, a / 40}, {a / 2, 0, 0, 0}};
  const InvariantSpinField f = invariant_spin_field(ring, maps, 0.0, points, 4096);
  ASSERT_EQ(f.why, "");
  ASSERT_EQ(f.linear_why, "");
  EXPECT_NEAR(f.closed.spin_tune(), 0.2308, 1e-4);
  EXPECT_NEAR(std::abs(f.closed.n0.axis[1]), 1.0, 1e-15);
  for (int i = 0; i < 2; ++i) {
    const double d = distance(f.stroboscopic[i], f.linear[i]), dh = distance(f.stroboscopic[i + 3], f.linear[i + 3]);
    std::printf("ISF point %d: |n_strobo - n_linear| %.3e at a, %.3e at a/2 (ratio %.2f); estimate %.3e; strobo "
                "error %.1e; tilt %.3e\n",
                i, d, dh, d / dh, f.linear_error[i], f.error[i], distance(f.stroboscopic[i], f.closed.n0.axis));
    EXPECT_GT(d / dh, 3.5) << i;  // second order or higher
    EXPECT_LT(d / dh, 8.5) << i;
    EXPECT_LE(d, f.linear_error[i]) << i;
    EXPECT_LT(f.error[i], 1e-13) << i;
    EXPECT_GT(distance(f.stroboscopic[i], f.closed.n0.axis), 1e3 * d) << i;  // the tilt is resolved
  }
  // Midplane symmetry: radial motion in the ring's midplane-symmetric fields turns the
  // spin about the vertical only, so n stays n0 (to the round-off of 4096 turns).
  EXPECT_LT(distance(f.stroboscopic[2], f.closed.n0.axis), 1e-15);
  EXPECT_LT(distance(f.linear[2], f.closed.n0.axis), 1e-15);
  // Invariance: n at the point one turn later (on the maps) is the spin tracked there by
  // the elements. For a forward average this is nearly automatic (the average at the
  // image is the same sum shifted by one turn): what it checks is that one turn on the
  // maps and on the elements agree and that the average has converged. The independent
  // checks are the first-order comparison above and maps against elements below.
  ParticleState p = to_state(f.closed.orbit);
  p.py = points[1][3];
  p.sx = f.stroboscopic[1][0], p.sy = f.stroboscopic[1][1], p.ss = f.stroboscopic[1][2];
  ASSERT_LT(track_turn(ring, p, 0, {true, false}), 0);
  const InvariantSpinField g = invariant_spin_field(ring, maps, 0.0, {{p.x, p.px, p.y, p.py}}, 4096);
  const double invariance = distance(g.stroboscopic[0], {p.sx, p.sy, p.ss});
  // On the elements (1024 turns) against the maps.
  const InvariantSpinField m = invariant_spin_field(ring, maps, 0.0, {points[1]}, 1024);
  const InvariantSpinField e = invariant_spin_field(ring, OneTurnMaps{}, 0.0, {points[1]}, 1024);
  const double maps_error = distance(m.stroboscopic[0], e.stroboscopic[0]);
  std::printf("ISF invariance over one turn %.2e; maps against elements %.2e (map spin error %.1e)\n", invariance,
              maps_error, f.map_spin_error);
  EXPECT_LT(invariance, 1e-14);  // measured 3.3e-16
  EXPECT_LT(maps_error, 1e-14);  // measured 5.9e-18
  EXPECT_FALSE(e.maps);
  EXPECT_TRUE(std::isnan(e.map_spin_error));
}

// On the frozen-spin ring (nu0 = 3e-16) the average has nothing to average over: refused,
// with NaN; the first order's error estimate (its residual over 2 sin(pi nu0)) puts a
// 1 mm point outside its domain, so it is NaN there too, and both say why.
TEST(InvariantSpinField, FrozenSpinRefusesTheAverageAndFlagsTheFirstOrder) {
  const Ring ring = build_ring(load_scenario("", {}));
  const InvariantSpinField f =
      invariant_spin_field(ring, build_one_turn_maps(ring, 3), 0.0, {{1e-3, 0, 1e-3, 0}, {0, 0, 0, 0}}, 4096);
  EXPECT_NE(f.why.find("frozen spin"), std::string::npos) << f.why;
  EXPECT_TRUE(std::isnan(f.stroboscopic[0][0]));
  EXPECT_NE(f.linear_why.find("1 of 2 points"), std::string::npos) << f.linear_why;
  EXPECT_TRUE(std::isnan(f.linear[0][0]));
  EXPECT_GT(f.linear_error[0], 1.0);
  EXPECT_EQ(f.linear_error[1], 0.0);  // the closed orbit itself
  EXPECT_TRUE(std::isfinite(f.coefficients[2][3]));
  EXPECT_THROW(invariant_spin_field(ring, OneTurnMaps{}, 0.0, {}, 10), InputError);
}
