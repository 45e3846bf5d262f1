#include <gtest/gtest.h>

#include <cmath>

#include "sextant/core/rotation.hpp"
#include "sextant/diagnostics/linear_fit.hpp"

using namespace sextant;

TEST(Rotation, QuarterTurnAboutYTakesSToX) {
  // Right-handed rotation by +pi/2 about y maps s_hat (z) to x_hat: y x z = x.
  Vec3 s{0, 0, 1};
  rotate(s, {0, std::acos(-1.0) / 2, 0});
  EXPECT_NEAR(s[0], 1.0, 1e-15);
  EXPECT_NEAR(s[2], 0.0, 1e-15);
}

TEST(Rotation, NormKeptToRoundOffOverMillionRotations) {
  Vec3 s{0.6, 0.0, 0.8};
  for (int i = 0; i < 1000000; ++i) rotate(s, {1e-3 * std::sin(i * 0.1), 2e-3, -1e-3 * std::cos(i * 0.07)});
  // Each rotation adds at most a few ulp of norm error (random walk): 1e6 steps ~ 1e-13.
  EXPECT_NEAR(std::sqrt(dot(s, s)), 1.0, 1e-12);
}

TEST(Rotation, SmallAngleSeriesMatchesExactFormula) {
  // Just below and above the series switch (0.1 rad) and far below it, the results agree
  // with sin and cos to round-off.
  for (double th : {0.0999, 0.1001, 1e-4, 1e-9}) {
    Vec3 s{0, 0, 1};
    rotate(s, {0, th, 0});
    EXPECT_NEAR(s[0], std::sin(th), 2e-17 + 2e-16 * th);
    EXPECT_NEAR(s[2], std::cos(th), 2e-16);
  }
}

TEST(LinearFit, RecoversSlopeAndIntercept) {
  OnlineLinearFit f;
  for (int i = 0; i < 1000; ++i) f.add(1e3 + i * 1e-3, 2.5 - 0.75 * (1e3 + i * 1e-3));
  EXPECT_NEAR(f.slope(), -0.75, 1e-9);
  EXPECT_NEAR(f.intercept(), 2.5, 1e-6);
  EXPECT_NEAR(f.slope_error(), 0.0, 1e-9);
}
