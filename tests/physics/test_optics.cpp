// Linear optics from the tracker's own one-turn map against docs/reference-optics.md
// (independent transfer-matrix model cross-checked by DOP853 tracking).
#include <gtest/gtest.h>

#include "sextant/setup/build.hpp"
#include "sextant/optics/optics.hpp"

using namespace sextant;

namespace {
struct Ref {
  const char* layout;
  double kq, qx, qy, eta;
};
// docs/reference-optics.md, "Linear optics".
const Ref table[] = {{"tune_matched", 0.04, 1.9035, 0.3758, 0.1034}, {"tune_matched", 0.05, 1.9246, 0.4698, 0.0874},
                     {"tune_matched", 0.06, 1.9500, 0.5639, 0.0687}, {"literal", 0.04, 1.8522, 0.3758, 0.1452},
                     {"literal", 0.05, 1.8738, 0.4698, 0.1273},      {"literal", 0.06, 1.8999, 0.5639, 0.1065}};
Ring ring_for(const std::string& layout, double kq) {
  return build_ring(load_scenario("", {"ring.layout=" + layout, "ring.quadrupole.gradient=" + std::to_string(kq)}));
}
}  // namespace

TEST(Optics, TunesAndSlipFactorMatchReference) {
  for (const auto& r : table) {
    const OpticsResult o = compute_optics(ring_for(r.layout, r.kq), false);
    // REFERENCE gives 4 decimals (rounding +-5e-5); the issue asks for tunes within 5e-4.
    EXPECT_NEAR(o.qx, r.qx, 5e-4) << r.layout << " " << r.kq;
    EXPECT_NEAR(o.qy, r.qy, 5e-4) << r.layout << " " << r.kq;
    EXPECT_NEAR(o.slip_factor, r.eta, 1e-4) << r.layout << " " << r.kq;
  }
}

TEST(Optics, NaturalChromaticitiesMatchReference) {
  // docs/reference-optics.md "Natural chromaticities". It quotes 3 decimals, and its xi_x values
  // are not smooth in k_q: the second difference over 0.04/0.05/0.06 is 0.002, while a
  // smooth dependence (ours: 1e-4) would give ~0. We take its own scatter, 1.5e-3, as
  // its uncertainty in x; in y (smooth there) the rounding, 5e-4 plus our 1e-4.
  const struct {
    const char* layout;
    double kq, xx, xy;
  } chrom[] = {{"tune_matched", 0.04, -0.960, -0.031},
               {"tune_matched", 0.05, -0.946, -0.049},
               {"tune_matched", 0.06, -0.934, -0.071},
               {"literal", 0.05, -0.859, -0.026}};
  for (const auto& c : chrom) {
    const OpticsResult o = compute_optics(ring_for(c.layout, c.kq), false);
    EXPECT_NEAR(o.chromaticity_x, c.xx, 1.5e-3) << c.layout << " " << c.kq;
    EXPECT_NEAR(o.chromaticity_y, c.xy, 6e-4) << c.layout << " " << c.kq;
  }
}

TEST(Optics, TwissAtFocusingQuadCentreAndSynchrotronTune) {
  // The RF cavity sits at the centre of the first QF: Twiss there vs docs/reference-optics.md
  // (61.06 / 221.90 / 50.74 m), and Q_s = 2.24e-3 for h = 80, 1.89 kV.
  const OpticsResult o = compute_optics(ring_for("tune_matched", 0.05), true);
  bool found = false;
  for (const auto& t : o.twiss)
    if (t.name == "RF") {
      found = true;
      EXPECT_NEAR(t.beta_x, 61.06, 0.01);
      EXPECT_NEAR(t.beta_y, 221.90, 0.01);
      EXPECT_NEAR(t.dx, 50.74, 0.01);
    }
  EXPECT_TRUE(found);
  EXPECT_NEAR(o.synchrotron_tune, 2.24e-3, 0.005e-3);
  EXPECT_NEAR(o.rf_stable_phase, std::acos(-1.0), 0.0);  // above transition
  EXPECT_NEAR(o.revolution_frequency, 257743.6, 0.1);    // REFERENCE: 257.7436 kHz
}

TEST(Optics, OneTurnMapIsSymplectic) {
  // M^T J M = J with J for the canonical pairs (x,px), (y,py), (tau,ptau), on the
  // closed orbit at delta = 1.5e-4 with sextupoles and RF on. The map comes from central
  // differences (steps 1e-6): the tracker's round-off (~1e-17 per deflector, where the
  // centrifugal and electric forces cancel) divided by the step, times |M| ~ beta ~ 300,
  // gives a floor ~ 1e-12 |M|^2. A non-symplectic 4th-order stepper at the default
  // steps errs by ~1e-7 in det(M), far above it.
  Ring ring = ring_for("tune_matched", 0.05);
  ring.set_knob("sextupole.strength", -0.002);
  const Vector6 z = closed_orbit(ring, 1.5e-4);
  const Matrix6 m = one_turn_matrix(ring, z, true);
  double worst = 0, biggest = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      biggest = std::max(biggest, std::abs(m[i][j]));
      double s = 0;
      for (int k = 0; k < 3; ++k) s += m[2 * k][i] * m[2 * k + 1][j] - m[2 * k + 1][i] * m[2 * k][j];
      const double J = (j == i + 1 && i % 2 == 0) ? 1.0 : (i == j + 1 && j % 2 == 0) ? -1.0 : 0.0;
      worst = std::max(worst, std::abs(s - J));
    }
  EXPECT_LT(worst, 1e-11 * biggest * biggest) << "worst " << worst << ", |M| " << biggest;
}
