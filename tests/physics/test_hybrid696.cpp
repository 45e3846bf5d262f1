// The design particle is an exact fixed point of the paper's ring (its design orbit is a solution of the exact equations), |S| = 1 and
// energy are conserved, and the fields are consistent potentials.
#include <gtest/gtest.h>

#include "helpers.hpp"
#include "sextant/setup/build.hpp"

using namespace sextant;

TEST(Hybrid696, DesignParticleStaysOnAxisAndFrozenFor1e4Turns) {
  Ring ring = build_ring(load_scenario("", {}));  // default settings, RF on
  ParticleState p;
  const int turns = 10000;
  for (int t = 0; t < turns; ++t) ASSERT_LT(track_turn(ring, p, t, {true, true}), 0);
  EXPECT_LT(std::abs(p.x), 1e-9);
  EXPECT_LT(std::abs(p.y), 1e-9);
  const double rate = std::atan2(p.sx, p.ss) / (turns * ring.revolution_period());
  EXPECT_LT(std::abs(rate), 1e-8);  // rad/s
  EXPECT_NEAR(std::sqrt(p.sx * p.sx + p.sy * p.sy + p.ss * p.ss), 1.0, 1e-14);
}

TEST(Hybrid696, SpinNormAndTotalEnergyConservedOffAxisThroughEdges) {
  Ring ring = build_ring(load_scenario("", {"ring.rf.enabled=false", "ring.sextupole.strength=0.01"}));
  const Kinematics k = ring.kinematics();
  ParticleState p;
  p.x = 3e-3;
  p.px = 2e-5;
  p.y = 2e-3;
  p.py = -1e-5;
  p.ptau = ptau_from_delta(k, 1e-4);
  const double ptau0 = p.ptau;
  for (int t = 0; t < 2000; ++t) ASSERT_LT(track_turn(ring, p, t, {true, false}), 0);
  // ptau (total energy incl. q phi) is an exact invariant of the static-field steppers.
  EXPECT_EQ(p.ptau, ptau0);
  EXPECT_NEAR(std::sqrt(p.sx * p.sx + p.sy * p.sy + p.ss * p.ss), 1.0, 1e-13);
}

TEST(Fields, ElectricFieldIsMinusGradientOfPotentialAndSatisfiesLaplace) {
  // Check E = -grad(phi) by central differences and Laplace's equation in the
  // toroidal frame, (1/r) d/dr(r du/dr) + d2u/dy2 = 0, for n = 1, 2 (exact forms) and
  // n = 1.5 (series to y^4: the residual is O(y^4) there).
  for (double n : {1.0, 2.0, 1.5}) {
    BendField f;
    f.radius = 52.33;
    f.h = 1 / f.radius;
    f.e0 = 0.6 / f.radius;
    f.n = n;
    f.kind = n == 1.0 ? BendField::Cylindrical : n == 2.0 ? BendField::Spherical : BendField::General;
    f.length = 6.85;
    const double x = 4e-3, y = 3e-3, d = 1e-4;
    auto u = [&](double xx, double yy) {
      double v, ex, ey;
      f.potential(xx, yy, v, ex, ey);
      return v;
    };
    double v, ex, ey;
    f.potential(x, y, v, ex, ey);
    EXPECT_NEAR(ex, -(u(x + d, y) - u(x - d, y)) / (2 * d), 1e-10 * std::abs(ex) + 1e-15) << n;
    EXPECT_NEAR(ey, -(u(x, y + d) - u(x, y - d)) / (2 * d), 1e-9 * std::abs(ex) + 1e-15) << n;
    const double r = f.radius + x;
    const double lap = (u(x + d, y) - 2 * u(x, y) + u(x - d, y)) / (d * d) + (u(x + d, y) - u(x - d, y)) / (2 * d) / r +
                       (u(x, y + d) - 2 * u(x, y) + u(x, y - d)) / (d * d);
    // Scale: each second derivative ~ e0/R ~ 2e-4; round-off of the differences
    // ~ 1e-16 * u / d^2 ~ 1e-12; truncation ~ d^2 u''''/12 ~ 1e-13. The y^4-truncated
    // series (n = 1.5) leaves a residual ~ u6 y^4 ~ e0 y^4/R^5 ~ 1e-21.
    EXPECT_LT(std::abs(lap), 1e-10) << n;
  }
}

TEST(Fields, WorkOfTheSoftEdgeFieldEqualsThePotentialStep) {
  // Through a soft-edge ramp the kinetic energy changes by -q delta(phi): check the
  // work integral of the field along the tracked path (E_s with its (1+hx) metric
  // factor, E_x, E_y) against the potential step. Trapezoid error O(1/M^2).
  const Reference ref = Reference::magic(Species::proton());
  Deflector d;
  d.length = 6.85;
  d.radius = 52.33;
  d.edge = EdgeModel::Soft;
  d.fringe_length = 0.5;
  Ring ring;
  ring.reference = ref;
  ring.elements.push_back(d);
  ring.prepare();
  const BendField& f = std::get<Prepared<Deflector>>(ring.prepared()[0]).c.field;
  const Kinematics k = ring.kinematics();
  ParticleState p;
  p.x = 5e-3;
  p.px = 1e-4;
  p.y = 2e-3;
  p.ptau = ptau_from_delta(k, 1e-4);
  const int M = 2000;
  const double hs = f.fringe / M;
  double work = 0.0;
  FieldValue a, b;
  f.eval(p.x, p.y, 0.0, a);
  const double u0 = a.u;
  for (int i = 0; i < M; ++i) {
    const ParticleState q = p;
    integrate(f, k, i * hs, (i + 1) * hs, 3, 1, p, false);
    f.eval(p.x, p.y, (i + 1) * hs, b);
    const double gq = 1 + f.h * q.x, gp = 1 + f.h * p.x;
    work += 0.5 * ((a.ex + b.ex) * (p.x - q.x) + (a.ey + b.ey) * (p.y - q.y) + (a.es * gq + b.es * gp) * hs);
    a = b;
  }
  EXPECT_NEAR(work, -(b.u - u0), 1e-6 * std::abs(b.u - u0));
}
