// The vertical spin rate: the straight-line slope of s_y (the default) against the
// coupled fit s_y = a + b I_s + c I_x (diagnostics/spin_rate_fit.hpp), on synthetic data
// with a known answer and on a tracked case where the coupled fit is biased over a short
// window: an offset-deflector pair with longitudinal fields between them
// (examples/geometric-phase), one particle launched on the design orbit so that s_x
// oscillates with the betatron motion.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "sextant/app/runner.hpp"
#include "sextant/diagnostics/spin_rate_fit.hpp"
#include "sextant/io/scenario.hpp"

using namespace sextant;

// dS_y/dt = b S_s + c S_x with S_s, S_x given: the coupled fit returns b, the slope
// b <S_s> + c <S_x>, and collinear integrals are recognised as such.
TEST(VerticalRate, TheTwoFitsOnSyntheticSpins) {
  const double b = 3e-7, c = 2e-5, dt = 1e-5;
  VerticalRateFit independent, collinear, constant;
  double sy3 = 0;
  double is = 0, ix = 0, sy = 0;
  double is2 = 0, ix2 = 0, sy2 = 0;
  double mean_ss = 0, mean_sx = 0;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    const double ss = 1.0 - 1e-4 * std::sin(300 * t), sx = 0.01 * std::sin(2000 * t);
    const double sx_const = 0.01;  // for the slope: b <S_s> + c S_x exactly, S_x constant
    if (k > 0) {
      is += ss * dt;
      ix += sx * dt;
      sy += (b * ss + c * sx) * dt;
      is2 += ss * dt;
      ix2 += 0.5 * ss * dt;  // s_x = s_s / 2: I_x = I_s / 2
      sy2 += b * ss * dt;
      sy3 += (b * ss + c * sx_const) * dt;
    }
    mean_ss += ss / n;
    mean_sx += sx / n;
    independent.add(t, is, ix, sy);
    collinear.add(t, is2, ix2, sy2);
    constant.add(t, is, 0.01 * t, sy3);
  }
  EXPECT_NEAR(independent.coupled() / b, 1.0, 1e-9);
  // The slope mixes in c S_x (here 2e-7 of 3e-7), and an oscillating S_x biases it by
  // about c A/(omega T) (here 1e-10/0.04 s = 2.5e-9): the slope is ds_y/dt, not b.
  EXPECT_NEAR(constant.slope(), b * mean_ss + c * 0.01, 1e-3 * b);
  EXPECT_NEAR(independent.slope(), b * mean_ss + c * mean_sx, 3e-9);
  EXPECT_LT(independent.collinearity(), 0.5);
  EXPECT_NEAR(collinear.collinearity(), 1.0, 1e-9);
  EXPECT_NEAR(collinear.coupled() / b, 1.0, 1e-6);  // b from I_s alone when I_x adds nothing
  EXPECT_TRUE(std::isnan(VerticalRateFit{}.slope()));
}

namespace {
RunOutcome geometric_phase(double duration, const std::string& fit) {
  Scenario sc = load_scenario(std::string(SEXTANT_SOURCE_DIR) + "/examples/geometric-phase/scenario.yaml",
                              {"ring.errors.elements=DEF0.dx=1e-4, DEF1.dx=-1e-4, O0b.longitudinal_field=1e-6, "
                               "O1b.longitudinal_field=-1e-6",
                               "beam.launch=design", "beam.direction=cw", "tracking.duration=" + std::to_string(duration),
                               "tracking.vertical_rate_fit=" + fit});
  RunOptions o;
  o.record = false;
  return run_scenario(sc, o);
}
bool warned_about_the_coupled_fit(const RunOutcome& r) {
  for (const auto& w : r.warnings)
    if (w.find("vertical_rate_fit = coupled") != std::string::npos) return true;
  return false;
}
}  // namespace

// The reference: the slope of s_y over 0.05 s (12 900 turns), where the in-plane
// oscillation has averaged out. Over 500 turns the slope (the default) is within 1e-4
// of it; the coupled fit is 2 % off and says so (it was the default, silently).
TEST(VerticalRate, TheDefaultSlopeIsUnbiasedOverAShortWindowAndTheCoupledFitWarns) {
  const RunOutcome ref = geometric_phase(0.05, "slope");
  const double w_ref = ref.result.particles.front().vertical_spin_rate;
  ASSERT_GT(std::abs(w_ref), 1e-7);
  const RunOutcome slope = geometric_phase(500 / 257743.0, "slope");
  const RunOutcome coupled = geometric_phase(500 / 257743.0, "coupled");
  const double w = slope.result.particles.front().vertical_spin_rate;
  const double b = coupled.result.particles.front().vertical_spin_rate;
  EXPECT_NEAR(w / w_ref, 1.0, 1e-4) << w << " vs " << w_ref;
  EXPECT_GT(std::abs(b / w_ref - 1.0), 0.01) << b << " vs " << w_ref;
  EXPECT_FALSE(warned_about_the_coupled_fit(slope));
  EXPECT_TRUE(warned_about_the_coupled_fit(coupled));
  EXPECT_EQ(coupled.result.vertical_fit_suspect, 1u);
  // Over the long window the coupled fit comes within the 2 % the check allows (1.4 %
  // here; 0.24 % over 0.1 s) and is not warned about.
  const RunOutcome long_coupled = geometric_phase(0.05, "coupled");
  EXPECT_NEAR(long_coupled.result.particles.front().vertical_spin_rate / w_ref, 1.0, SpinRateFit::kDeparture);
  EXPECT_FALSE(warned_about_the_coupled_fit(long_coupled));
}
