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
#include "sextant/dispatch/isa_level.hpp"
#include "sextant/io/output.hpp"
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

// The instruction-set levels (src/sextant/dispatch/isa_level.hpp): which build a CPU starts.
TEST(IsaLevel, TheHighestLevelTheCpuRunsIsChosenAndAForcedOneOnlyWhereItRuns) {
  EXPECT_EQ(sextant_level_rank("x86-64"), 0);
  EXPECT_EQ(sextant_level_rank("x86-64-v3"), 2);
  EXPECT_EQ(sextant_level_rank("x86-64-v4"), 3);
  EXPECT_EQ(sextant_level_rank("native"), 4);
  EXPECT_EQ(sextant_level_rank("znver3"), -1);
  EXPECT_EQ(sextant_level_rank(nullptr), -1);
  const char* const portable[] = {"x86-64", "x86-64-v3", "x86-64-v4"};
  char why[256];
  // A baseline CPU (rank 0), an AVX2 one (2), an AVX-512 one (3); v2 alone (1) runs only the baseline here.
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "", 0, why, sizeof why), 0);
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "", 1, why, sizeof why), 0);
  EXPECT_EQ(sextant_choose_level_for(portable, 3, nullptr, 2, why, sizeof why), 1);
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "", 3, why, sizeof why), 2);
  // The order of the list does not matter.
  const char* const reversed[] = {"x86-64-v4", "x86-64-v3", "x86-64"};
  EXPECT_EQ(sextant_choose_level_for(reversed, 3, "", 2, why, sizeof why), 1);
  // Forced: a level the CPU runs, even below its best.
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "x86-64", 3, why, sizeof why), 0);
  // Forced beyond the CPU, or not built, or not a level: refused with the reason.
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "x86-64-v4", 2, why, sizeof why), -1);
  EXPECT_NE(std::string(why).find("this CPU runs levels up to x86-64-v3"), std::string::npos) << why;
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "x86-64-v2", 3, why, sizeof why), -1);
  EXPECT_NE(std::string(why).find("not a level of this build (built: x86-64, x86-64-v3, x86-64-v4)"),
            std::string::npos)
      << why;
  EXPECT_EQ(sextant_choose_level_for(portable, 3, "avx512", 3, why, sizeof why), -1);
  // A build for a higher level than the CPU's: nothing starts (no illegal instruction).
  const char* const v4_only[] = {"x86-64-v4"};
  EXPECT_EQ(sextant_choose_level_for(v4_only, 1, "", 2, why, sizeof why), -1);
  EXPECT_NE(std::string(why).find("no level of this build runs on this CPU (it runs up to x86-64-v3; built: x86-64-v4)"),
            std::string::npos)
      << why;
  // native is built for the machine it runs on: always taken.
  const char* const native[] = {"native"};
  EXPECT_EQ(sextant_choose_level_for(native, 1, "", 0, why, sizeof why), 0);
  // A reason longer than the buffer is cut, NUL-terminated.
  char small[8];
  EXPECT_EQ(sextant_choose_level_for(v4_only, 1, "", 0, small, sizeof small), -1);
  EXPECT_EQ(std::string(small).size(), 7u);
}

TEST(IsaLevel, ThisBuildsLanesAreItsLevelsAndTheCpuRunsIt) {
  const std::string level = sextant_build_level();
  const int rank = sextant_level_rank(level.c_str());
  ASSERT_GE(rank, 0) << level;
  // The level's widest double vector: SSE2 (v1, v2) 2, AVX2 (v3) 4, AVX-512 (v4) 8.
  // The test program runs, so the CPU runs its level: the detection must agree.
  if (level != "native") {
    EXPECT_EQ(kLanes, rank <= 1 ? 2 : rank == 2 ? 4 : 8) << level;
    EXPECT_GE(sextant_cpu_rank(), rank);
  }
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 12
  // An independent reading of the CPU: libgcc's cpu model (GCC 12 knows the levels by name).
  __builtin_cpu_init();
  const int gcc_rank = __builtin_cpu_supports("x86-64-v4")   ? 3
                       : __builtin_cpu_supports("x86-64-v3") ? 2
                       : __builtin_cpu_supports("x86-64-v2") ? 1
                                                             : 0;
  EXPECT_EQ(sextant_cpu_rank(), gcc_rank);
#endif
}
