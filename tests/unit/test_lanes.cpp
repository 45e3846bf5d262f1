// SIMD lanes (core/simd.hpp): the vectorisable kernels against the library functions,
// and a particle tracked in a lane against the same particle tracked alone: the same
// bits, whatever shares its register, including lanes that are lost or empty.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "sextant/core/rotation.hpp"
#include "sextant/core/simd.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/tracking/tracker.hpp"

using namespace sextant;

namespace {
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_state(const ParticleState& a, const ParticleState& b, const std::string& what) {
  const double va[9] = {a.x, a.px, a.y, a.py, a.tau, a.ptau, a.sx, a.sy, a.ss};
  const double vb[9] = {b.x, b.px, b.y, b.py, b.tau, b.ptau, b.sx, b.sy, b.ss};
  for (int i = 0; i < 9; ++i)
    EXPECT_TRUE(same_bits(va[i], vb[i])) << what << " coordinate " << i << ": " << va[i] << " vs " << vb[i];
}

// A mixed bunch: betatron and synchrotron amplitudes of different sizes and signs.
ParticleState test_particle(const Ring& ring, int i) {
  ParticleState p;
  p.x = 1e-3 * std::sin(1.3 * i);
  p.px = 2e-4 * std::cos(0.7 * i);
  p.y = 5e-4 * std::cos(2.1 * i);
  p.py = -1e-4 * std::sin(0.4 * i);
  p.tau = 0.05 * std::sin(0.9 * i);
  p.ptau = ptau_from_delta(ring.kinematics(), 2e-4 * std::sin(1.7 * i + 0.3));
  p.sx = 0.1 * std::sin(0.5 * i);
  p.ss = std::sqrt(1.0 - p.sx * p.sx);
  return p;
}
}  // namespace

TEST(Lanes, Log1pFromAtanhSeriesWithinFourUlpOfLibrary) {
  // Both sides of the series switch at |z| = 1/64 and the deflector's range |z| ~ 1e-3.
  double worst = 0.0;
  for (int i = -20000; i <= 20000; ++i) {
    const double z = 0.05 * i / 20000.0 + 1e-7;
    const double ref = std::log1p(z);
    const double got = log1p_from_atanh_argument(z / (2.0 + z), z);
    worst = std::max(worst, std::abs(got - ref) / std::abs(ref));
    const Lanes zl(z);
    EXPECT_TRUE(same_bits(log1p_from_atanh_argument(zl / (2.0 + zl), zl)[0], got));
  }
  EXPECT_LT(worst, 4.0 * std::numeric_limits<double>::epsilon());
  EXPECT_EQ(log1p_from_atanh_argument(0.0, 0.0), 0.0);
}

TEST(Lanes, RotationSeriesMatchesSinCosOnBothSidesOfTheSwitch) {
  // The series covers angles up to 0.1 rad; above, std::sin. Both agree with the
  // closed form to round-off, and a lane rotates exactly as a scalar.
  for (double th : {1e-12, 1e-6, 1e-3, 0.0999, 0.1001, 0.5, 3.0}) {
    Vec3 s{0, 0, 1};
    rotate(s, {0, th, 0});
    const double tol = th < 0.2 ? 2e-16 : 4.5e-16;  // 1 or 2 ulp of 1
    EXPECT_NEAR(s[0], std::sin(th), tol) << th;
    EXPECT_NEAR(s[2], std::cos(th), tol) << th;
    Vec3T<Lanes> sl{Lanes(0.0), Lanes(0.0), Lanes(1.0)};
    Vec3T<Lanes> wl{Lanes(0.0), Lanes([&](int l) { return l == 0 ? th : 0.02 * l; }), Lanes(0.0)};
    rotate(sl, wl);
    EXPECT_TRUE(same_bits(sl[0][0], s[0]) && same_bits(sl[2][0], s[2])) << th;
  }
}

namespace {
// kLanes - 1 particles in lanes (the last lane empty, as past the end of the beam) against
// the same particles tracked alone, over `turns` turns with RF: the same bits.
void expect_lanes_track_as_alone(const Ring& ring, int turns) {
  ParticleStateT<Lanes> b;
  std::vector<ParticleState> alone(kLanes);
  for (int l = 0; l < kLanes; ++l) {
    alone[l] = test_particle(ring, l);
    set_lane(b, l, alone[l]);
  }
  LaneMask alive(true);
  if (kLanes > 1) alive[kLanes - 1] = false;
  const ParticleState empty = lane(b, kLanes - 1);
  int32_t where[kLanes];
  for (int64_t turn = 0; turn < turns; ++turn) {
    for (int l = 0; l < kLanes - 1; ++l) ASSERT_LT(track_turn(ring, alone[l], turn, {true, true}), 0);
    track_turn_lanes(ring, b, alive, turn, {true, true}, where);
  }
  for (int l = 0; l < kLanes - 1; ++l) {
    EXPECT_TRUE(alive[l]);
    expect_same_state(lane(b, l), alone[l], "lane " + std::to_string(l));
  }
  if (kLanes > 1) {
    EXPECT_FALSE(alive[kLanes - 1]);
    expect_same_state(lane(b, kLanes - 1), empty, "empty lane");
  }
}
}  // namespace

TEST(Lanes, ParticleInALaneTracksExactlyAsAlone) {
  expect_lanes_track_as_alone(build_ring(load_scenario("", {})), 20);  // default ring, RF on
}

TEST(Lanes, SameBitsWithSoftEdgesOtherFieldIndicesAndStrayFields) {
  // Soft edges (plain fixed-point iteration, s-dependent field), the spherical and a
  // general field index (pow/expm1 one lane at a time), and stray fields (drifts through
  // the field stepper; a radial field couples the planes: the full Newton matrix).
  const std::vector<std::vector<std::string>> variants = {
      {"ring.deflector.edge=soft", "ring.deflector.field_index=2"},
      {"ring.deflector.field_index=1.3", "ring.imperfections.radial_field=1e-9",
       "ring.imperfections.vertical_field=1e-9"}};
  for (std::size_t v = 0; v < variants.size(); ++v) {
    SCOPED_TRACE(variants[v][0]);
    const Ring ring = build_ring(load_scenario("", variants[v]));
    for (const auto& e : ring.prepared())
      if (const auto* d = std::get_if<Prepared<Deflector>>(&e)) {
        EXPECT_EQ(d->c.newton.decoupled, v == 0);  // the radial field takes the full-matrix path
        break;
      }
    expect_lanes_track_as_alone(ring, 3);
  }
}

TEST(Lanes, LostLaneRecordsItsElementAndLeavesTheOthersAlone) {
  const Ring ring = build_ring(load_scenario("", {"ring.rf.enabled=false"}));
  ParticleStateT<Lanes> b;
  ParticleState good = test_particle(ring, 3);
  ParticleState bad = good;
  bad.x = 0.5 * ring.aperture;
  bad.px = 0.05;  // leaves the aperture within the first cells
  for (int l = 0; l < kLanes; ++l) set_lane(b, l, l == 0 ? bad : good);
  LaneMask alive(true);
  int32_t where[kLanes];
  for (int l = 0; l < kLanes; ++l) where[l] = -1;
  track_turn_lanes(ring, b, alive, 0, {true, false}, where);
  ParticleState bad_alone = bad, good_alone = good;
  const int bad_where = track_turn(ring, bad_alone, 0, {true, false});
  ASSERT_GE(bad_where, 0);
  ASSERT_LT(track_turn(ring, good_alone, 0, {true, false}), 0);
  EXPECT_FALSE(alive[0]);
  EXPECT_EQ(where[0], bad_where);
  expect_same_state(lane(b, 0), bad_alone, "lost lane");
  for (int l = 1; l < kLanes; ++l) {
    EXPECT_TRUE(alive[l]);
    EXPECT_EQ(where[l], -1);
    expect_same_state(lane(b, l), good_alone, "lane " + std::to_string(l));
  }
}
