// Spin tunes against the analytic Thomas-BMT results (SPEC 1.3; Jackson, Classical
// Electrodynamics, 3rd ed., eq. 11.171): G gamma in a pure magnetic ring,
// G gamma - (G+1)/gamma in a pure cylindrical electric ring (zero at the magic momentum),
// and the EDM tilt ds_y/dt = -q eta E0 /(2 m c) for a frozen longitudinal spin.
#include <gtest/gtest.h>

#include "helpers.hpp"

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
