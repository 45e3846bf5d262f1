// Spin tunes against the analytic Thomas-BMT results (Jackson, Classical
// Electrodynamics, 3rd ed., eq. 11.171): G gamma in a pure magnetic ring,
// G gamma - (G+1)/gamma in a pure cylindrical electric ring (zero at the magic momentum),
// and the EDM tilt ds_y/dt = -q eta E0 /(2 m c) for a frozen longitudinal spin.
#include <gtest/gtest.h>

#include "../physics/helpers.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/optics/spin_optics.hpp"

using namespace sextant;
using namespace sextant::test_helpers;

namespace {
double frac(double v) { return v - std::floor(v); }
// Spin tune from the turn angle. The spin turns by -2 pi nu about y (see docs/theory.md):
// compare fractional parts, which is all one turn can show.
double spin_tune_frac(const Ring& r, const ParticleState& p) {
  return frac(-turn_spin_angle(r, p) / constants::two_pi);
}
}  // namespace

TEST(SpinTune, MagneticRingGivesGGamma) {
  const Reference ref = Reference::with_momentum(Species::proton(), 700.74);
  SectorDipole d;
  const Ring ring = bend_ring(ref, 8, 10.0, d);
  const Kinematics k = ring.kinematics();
  // The design particle and an off-momentum one on its circle r = R (1 + delta):
  // both see a constant field, so the result is exact up to round-off.
  for (double delta : {0.0, 1e-3}) {
    ParticleState p;
    p.x = 10.0 * delta;
    p.ptau = ptau_from_delta(k, delta);
    const double gamma = std::hypot(1.0, (1 + delta) * ref.beta_gamma());
    EXPECT_NEAR(spin_tune_frac(ring, p), frac(ref.species.anomaly * gamma), 1e-11) << delta;
    // The orbit closes on itself.
    ParticleState q = p;
    track_turn(ring, q, 0, {false, false});
    EXPECT_NEAR(q.x, p.x, 1e-11);
  }
}

TEST(SpinTune, ElectricRingOffMagicGivesGGammaMinusGPlusOneOverGamma) {
  for (double p0 : {400.0, 1000.0}) {
    const Reference ref = Reference::with_momentum(Species::proton(), p0);
    const Ring ring = bend_ring(ref, 12, 20.0, Deflector{});
    const double G = ref.species.anomaly, g = ref.gamma0;
    EXPECT_NEAR(spin_tune_frac(ring, ParticleState{}), frac(G * g - (G + 1) / g), 1e-11) << p0;
  }
}

TEST(SpinTune, CylindricalElectricRingIsFrozenAtMagicForAnyMomentum) {
  // In a cylindrical field E_r = -E0 R/r, p v = q E0 R on every circular orbit, so an
  // off-momentum particle circles at the radius where its kinetic energy is the magic
  // one: u(r) = e0 R ln(r/R) = ptau, r = R exp(ptau/beta0). Its spin is then frozen.
  const Reference ref = Reference::magic(Species::proton());
  const double R = 52.33;
  const Ring ring = bend_ring(ref, 48, R, Deflector{});
  const Kinematics k = ring.kinematics();
  for (double delta : {0.0, 1e-4, -2e-4}) {
    ParticleState p;
    p.ptau = ptau_from_delta(k, delta);
    p.x = R * std::expm1(p.ptau / ref.beta0);
    ParticleState q = p;
    EXPECT_NEAR(turn_spin_angle(ring, q), 0.0, 1e-13) << delta;
    track_turn(ring, q, 0, {false, false});
    EXPECT_NEAR(q.x, p.x, 1e-12) << delta;
    EXPECT_NEAR(q.px, 0.0, 1e-14) << delta;
  }
}

TEST(SpinTune, EdmTiltsFrozenSpinWithJacksonSign) {
  // Omega_EDM = -(q/m)(eta/2) E/c with E = -E0 x_hat gives ds_y/dt = -q eta E0/(2 m c)
  // for s = s_hat, i.e. per turn -eta pi gamma0 beta0 (E0 R = p0 v0/q).
  Species sp = Species::proton();
  sp.edm_eta = 1e-8;
  const Reference ref = Reference::magic(sp);
  const Ring ring = bend_ring(ref, 48, 52.33, Deflector{});
  ParticleState p;
  const int turns = 100;
  for (int t = 0; t < turns; ++t) track_turn(ring, p, t, {true, false});
  const double expected = -1e-8 * constants::pi * ref.gamma0 * ref.beta0 * turns;
  EXPECT_NEAR(p.sy / expected, 1.0, 1e-6);  // small angle: sin(2.3e-6) = angle to 1e-12
}

TEST(SpinTune, ClosedOrbitRateInHybrid696MatchesFirstOrderEstimate) {
  // Independent first-order estimate of the spin rate of a delta = 1e-4 particle on its
  // closed orbit (RF off). Relative to the momentum the spin advances by G gamma per
  // radian of magnetic bending and by G gamma - (G+1)/gamma per radian of electric
  // bending (zero at magic, slope G + (G+1)/gamma^2). On the dispersive orbit the quads
  // bend by -k_q x dl, and inside the deflectors the kinetic energy is shifted by
  // ptau - u(x), so per turn
  //   angle = sum_quads G gamma0 (-k_q x dl) + sum_deflectors (G + (G+1)/gamma0^2) dgamma (-dl/R),
  // with x sampled along the orbit (elements split in pieces). Second-order terms are
  // ~delta = 1e-4 relative; the sampling error ~ (phase per piece)^2/12 ~ 1e-4.
  const Reference ref = Reference::magic(Species::proton());
  Hybrid696Options o;
  o.rf_enabled = false;
  const Ring preset = make_hybrid696(ref, o);
  Ring ring;
  ring.reference = ref;
  for (const auto& el : preset.elements) {
    if (const auto* d = std::get_if<Deflector>(&el)) {
      Deflector piece = *d;
      piece.length = d->length / 8;
      for (int i = 0; i < 8; ++i) ring.elements.push_back(piece);
    } else if (const auto* q = std::get_if<Quadrupole>(&el)) {
      Quadrupole piece = *q;
      piece.length = q->length / 4;
      for (int i = 0; i < 4; ++i) ring.elements.push_back(piece);
    } else {
      ring.elements.push_back(el);
    }
  }
  ring.prepare();
  const Kinematics k = ring.kinematics();
  const Vector6 co = closed_orbit(ring, 1e-4);
  ParticleState p = to_state(co);
  const ParticleState start = p;
  const double G = ref.species.anomaly, g0 = ref.gamma0;
  double estimate = 0.0;
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    const double x_in = p.x;
    track_elements(ring, p, i, i + 1, 0, {false, false});
    const double xm = 0.5 * (x_in + p.x);
    const PreparedElement& pe = ring.prepared()[i];
    if (const auto* q = std::get_if<Prepared<Quadrupole>>(&pe)) {
      estimate += G * g0 * (-q->c.kq * xm * q->e.length);
    } else if (const auto* d = std::get_if<Prepared<Deflector>>(&pe)) {
      double u, ex, ey;
      d->c.field.potential(xm, 0.0, u, ex, ey);
      const double dgamma = (p.ptau - u) / k.b;
      estimate += (G + (G + 1) / (g0 * g0)) * dgamma * (-d->e.length / d->e.radius);
    }
  }
  const double tracked = turn_spin_angle(ring, start);
  EXPECT_NEAR(tracked / estimate, 1.0, 2e-3) << "tracked " << tracked << " estimate " << estimate;
  // And the rate the CLI reports for this case (tests/cli): angle over the period.
  EXPECT_NEAR(tracked * ring.revolution_frequency(), -51.05, 0.05);
}

// ---- Spin on the closed orbit (optics/spin_optics.hpp) against the same analytic cases ----

TEST(SpinTune, RotationAxisOfKnownRotations) {
  // Rotations about a known axis by angles from 1e-12 to pi - 1e-9 (the half turn is
  // where the axis is read from the symmetric part): angle and axis back to round-off.
  const Vector3 n = {0.48, -0.6, 0.64};  // a unit vector
  for (double angle : {1e-12, 1e-6, 0.3, 1.5, 2.5, 3.0, constants::pi - 1e-9}) {
    const double c = std::cos(angle), s = std::sin(angle);
    Matrix3 r;
    const double k[3][3] = {{0, -n[2], n[1]}, {n[2], 0, -n[0]}, {-n[1], n[0], 0}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r[i][j] = (i == j ? c : 0.0) + s * k[i][j] + (1 - c) * n[i] * n[j];
    const RotationAxis a = rotation_axis(r);
    EXPECT_NEAR(a.angle, angle, 4e-16 + 1e-15 * angle) << angle;
    const double tol = angle < 1e-6 ? 1e-3 : 1e-9;  // a tiny rotation's axis: round-off over its size
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.axis[i], n[i], tol) << angle << " " << i;
  }
  // The identity: no axis.
  Matrix3 one{};
  for (int i = 0; i < 3; ++i) one[i][i] = 1.0;
  EXPECT_TRUE(std::isnan(rotation_axis(one).axis[0]));
  EXPECT_EQ(rotation_axis(one).angle, 0.0);
}

TEST(SpinTune, ClosedOrbitSpinTuneOffMagicAndInAMagneticRing) {
  // nu0 = |nu - round(nu)| about n0 = -sign(nu - round(nu)) y_hat, nu = G gamma - (G+1)/gamma
  // (electric, E3) or G gamma (magnetic, M2): the spin turns by -2 pi nu about y. And
  // Omega_y = -2 pi (nu - round(nu))/T.
  struct Case {
    const char* name;
    Ring ring;
    double nu;
  };
  const Reference e = Reference::with_momentum(Species::proton(), 400.0);
  const Reference m = Reference::with_momentum(Species::proton(), 700.74);
  const double G = e.species.anomaly;
  const Case cases[] = {
      {"E3 electric p = 400 MeV/c", bend_ring(e, 12, 20.0, Deflector{}), G * e.gamma0 - (G + 1) / e.gamma0},
      {"M2 magnetic p = 700.74 MeV/c", bend_ring(m, 8, 10.0, SectorDipole{}), G * m.gamma0}};
  for (const Case& c : cases) {
    const ClosedOrbitSpin s = closed_orbit_spin(c.ring, 0.0);
    const double frac = c.nu - std::round(c.nu);
    EXPECT_NEAR(s.spin_tune(), std::abs(frac), 1e-11) << c.name;
    EXPECT_NEAR(s.n0.axis[1], frac > 0 ? -1.0 : 1.0, 1e-12) << c.name;
    EXPECT_NEAR(s.rate[1] * s.turn_time, -constants::two_pi * frac, 1e-10) << c.name;
    EXPECT_NEAR(s.turn_time, c.ring.revolution_period(), 1e-15 * s.turn_time) << c.name;
    // spin_optics on a ring whose maps cannot be built: the tracked result, the reason.
    const SpinOptics so = spin_optics(c.ring, 3);
    EXPECT_EQ(so.tracked.spin_tune(), s.spin_tune()) << c.name;
    if (!so.no_maps.empty()) {
      EXPECT_TRUE(std::isnan(so.map_rate_error)) << c.name;
    }
    // (no vertical focusing: no linear optics, so no betatron terms, and the reason)
    EXPECT_NE(so.no_betatron.find("unstable"), std::string::npos) << c.name;
    EXPECT_TRUE(std::isnan(so.action_x.value[1])) << c.name;
    std::printf("BENCHMARK %-44s sextant % .15e analytic % .15e (maps: %s)\n", c.name, s.spin_tune(), std::abs(frac),
                so.no_maps.empty() ? "built" : so.no_maps.c_str());
  }
}

TEST(SpinTune, ClosedOrbitAxisTiltsByTheEdm) {
  // E4: off magic the EDM tilts n0 from the vertical by n_x/n_y = -(eta/2)/(beta (G - 1/(gamma^2-1)));
  // at magic (SpinTune.EdmTiltsFrozenSpinWithJacksonSign) n0 is radial and the vertical
  // rate of a longitudinal spin is -q eta E0/(2 m c): per turn -eta pi gamma0 beta0.
  Species sp = Species::proton();
  sp.edm_eta = 1e-5;
  const Reference ref = Reference::with_momentum(sp, 400.0);
  const ClosedOrbitSpin off = closed_orbit_spin(bend_ring(ref, 48, 40.0, Deflector{}), 0.0);
  const double g = ref.gamma0;
  const double tilt = -0.5 * sp.edm_eta / (ref.beta0 * (sp.anomaly - 1.0 / (g * g - 1.0)));
  EXPECT_NEAR(off.n0.axis[0] / off.n0.axis[1] / tilt, 1.0, 1e-8);
  EXPECT_NEAR(off.n0.axis[2], 0.0, 1e-12);
  sp.edm_eta = 1e-8;
  const Reference magic = Reference::magic(sp);
  const ClosedOrbitSpin at = closed_orbit_spin(bend_ring(magic, 48, 52.33, Deflector{}), 0.0);
  EXPECT_NEAR(std::abs(at.n0.axis[0]), 1.0, 1e-9);
  const double per_turn = -1e-8 * constants::pi * magic.gamma0 * magic.beta0;
  EXPECT_NEAR(at.vertical_rate() * at.turn_time / per_turn, 1.0, 1e-9);
}
