// Convergence order of every stepper (log-log slope of the error vs step), and the
// spin-rate convergence on the paper's ring (docs/performance.md: halving every step moves
// the odd part by < 1e-7 relative and the even part by < 1e-6 rad/s).
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "helpers.hpp"
#include "sextant/app/runner.hpp"
#include "sextant/core/species.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/optics/optics.hpp"

using namespace sextant;

namespace {
// Least-squares slope of log(err) against log(step).
double loglog_slope(const std::vector<double>& h, const std::vector<double>& e) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(h.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double x = std::log(h[i]), y = std::log(e[i]);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

template <class Elem>
void check_order(Elem proto, const Reference& ref, int stages, double expected_order, std::vector<int> steps) {
  Ring ring;
  ring.reference = ref;
  const Kinematics k = Kinematics::from(ref);
  ParticleState p0;
  p0.x = 1e-2;
  p0.px = 2e-3;
  p0.y = -8e-3;
  p0.py = 1e-3;
  p0.ptau = ptau_from_delta(k, 2e-3);
  auto run = [&](int st, int n) {
    Elem e = proto;
    e.stepper = {st, n};
    ring.elements = {e};
    ring.prepare();
    ParticleState p = p0;
    track_elements(ring, p, 0, 1, 0, {true, false});
    return p;
  };
  const ParticleState ref_state = run(3, 512);
  std::vector<double> hs, eo, es;
  for (int n : steps) {
    const ParticleState p = run(stages, n);
    hs.push_back(1.0 / n);
    eo.push_back(std::hypot(p.x - ref_state.x, p.px - ref_state.px, p.y - ref_state.y));
    es.push_back(std::hypot(p.sx - ref_state.sx, p.sy - ref_state.sy, p.ss - ref_state.ss));
  }
  EXPECT_NEAR(loglog_slope(hs, eo), expected_order, 0.25) << "orbit, stages " << stages;
  EXPECT_NEAR(loglog_slope(hs, es), expected_order, 0.25) << "spin, stages " << stages;
}
}  // namespace

// A strongly bending, strongly focusing deflector (1 rad, R = 2 m) and an off-magic
// momentum so that the spin turns fast: errors stay far above round-off.
TEST(Convergence, DeflectorStepperOrders) {
  const Reference ref = Reference::with_momentum(Species::proton(), 500.0);
  Deflector d;
  d.length = 2.0;
  d.radius = 2.0;
  d.field_index = 1.3;  // general-index field: vertical focusing and nonlinear terms
  check_order(d, ref, 1, 2.0, {4, 8, 16, 32});
  check_order(d, ref, 2, 4.0, {2, 4, 8, 16});
  check_order(d, ref, 3, 6.0, {1, 2, 4, 8});
}

TEST(Convergence, QuadrupoleSextupoleStepperOrders) {
  const Reference ref = Reference::magic(Species::proton());
  Quadrupole q;
  q.length = 1.0;
  q.gradient = 4.0;     // sqrt(k) L = 1.3 rad
  q.sextupole = 400.0;  // strongly non-linear at 1 cm
  check_order(q, ref, 1, 2.0, {4, 8, 16, 32});
  check_order(q, ref, 2, 4.0, {2, 4, 8, 16});
  // One 1.3 rad step is not yet asymptotic for the 6th-order method (error ratios 33,
  // 57, 62 towards 64 from 1 to 8 steps): fit from 2 steps on.
  check_order(q, ref, 3, 6.0, {2, 4, 8, 16});
}

TEST(Convergence, SpinRateOfClosedOrbitParticlesConvergesWhenStepIsHalved) {
  // The accuracy requirement (docs/performance.md): delta = +-1e-4 on their closed orbits, RF off; halving every step changes
  // the odd part by < 1e-7 relative and the even part by < 1e-6 rad/s.
  auto rates = [](int defl_steps, int mag_steps) {
    Scenario sc =
        load_scenario("", {"ring.rf.enabled=false", "integrator.deflector_steps=" + std::to_string(defl_steps),
                           "integrator.magnet_steps=" + std::to_string(mag_steps)});
    Ring ring = build_ring(sc);
    // On the closed orbit the angle advances by the same amount every turn: the rate is
    // the one-turn advance over the particle's own revolution time.
    const double rp = closed_orbit_rate(ring, 1e-4), rm = closed_orbit_rate(ring, -1e-4);
    return std::make_pair(0.5 * (rp - rm), 0.5 * (rp + rm));
  };
  // Default steps (1 per deflector, 1 per quad) against all steps halved.
  const auto coarse = rates(1, 1), fine = rates(2, 2);
  EXPECT_LT(std::abs(fine.first - coarse.first), 1e-7 * std::abs(fine.first));
  EXPECT_LT(std::abs(fine.second - coarse.second), 1e-6);
  // The odd part is the first-order rate on the dispersive orbit (tens of rad/s here);
  // the even part is the second-order one the sextupoles act on (mrad/s).
  EXPECT_GT(std::abs(fine.first), 1.0);
  EXPECT_LT(std::abs(fine.second), 0.1);
}

TEST(Convergence, SimplifiedNewtonAndFixedPointSolveTheSameStageEquations) {
  // The Newton matrix only speeds up the stage iteration; both must land on the same
  // collocation solution to round-off, for orbit and spin, off axis in a deflector.
  const Reference ref = Reference::magic(Species::proton());
  const Kinematics k = Kinematics::from(ref);
  Ring ring = make_hybrid696(ref, Hybrid696Options{});
  const Prepared<Deflector>* d = nullptr;
  for (const auto& e : ring.prepared())
    if (const auto* p = std::get_if<Prepared<Deflector>>(&e)) {
      d = p;
      break;
    }
  ASSERT_NE(d, nullptr);
  ASSERT_EQ(d->c.newton.stages, 3);
  ParticleState a;
  a.x = 3e-3;
  a.px = -2e-4;
  a.y = 1e-3;
  a.py = 1e-4;
  a.ptau = ptau_from_delta(k, 2e-4);
  a.sx = 0.1;
  a.ss = std::sqrt(1.0 - 0.01);
  ParticleState b = a;
  ASSERT_TRUE(integrate(d->c.field, k, 0.0, d->e.length, 3, 1, a, true, &d->c.newton));
  ASSERT_TRUE(integrate(d->c.field, k, 0.0, d->e.length, 3, 1, b, true, nullptr));
  EXPECT_NEAR(a.x, b.x, 1e-17);
  EXPECT_NEAR(a.px, b.px, 1e-18);
  EXPECT_NEAR(a.y, b.y, 1e-17);
  EXPECT_NEAR(a.py, b.py, 1e-18);
  EXPECT_NEAR(a.tau, b.tau, 1e-15);
  EXPECT_NEAR(a.sx, b.sx, 1e-15);
  EXPECT_NEAR(a.ss, b.ss, 1e-15);
}

TEST(Convergence, FieldFreeStepperIsTheExactDrift) {
  // With no field the collocation stepper must reproduce the exact drift map, path
  // length (tau) included, for a steep, off-momentum particle: tau' = 1/beta0 - eps/P_s
  // is evaluated at the stage points separately from the iterated slopes.
  const Reference ref = Reference::magic(Species::proton());
  const Kinematics k = Kinematics::from(ref);
  ParticleState p0;
  p0.x = 1e-2;
  p0.px = 3e-2;
  p0.y = -5e-3;
  p0.py = -2e-2;
  p0.tau = 0.1;
  p0.ptau = ptau_from_delta(k, -3e-2);
  const double L = 2.5;
  ParticleState exact = p0;
  ASSERT_TRUE(exact_drift(k, L, exact));
  for (int stages : {1, 2, 3}) {
    ParticleState p = p0;
    ASSERT_TRUE(integrate(QuadSextField{0.0, 0.0, {}}, k, 0.0, L, stages, 1, p, false));
    EXPECT_NEAR(p.x, exact.x, 1e-16) << stages;
    EXPECT_NEAR(p.y, exact.y, 1e-16) << stages;
    EXPECT_NEAR(p.px, exact.px, 1e-18) << stages;
    EXPECT_NEAR(p.tau - p0.tau, exact.tau - p0.tau, 1e-15 * std::abs(exact.tau - p0.tau)) << stages;
  }
}
