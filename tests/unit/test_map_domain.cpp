// Map mode knows its domain: every build probes the maps against element tracking on a
// grid of boxes about the design orbit (RingMap::validate), a particle that starts a map
// outside the largest box that passed stops the run or is counted, and an order too low
// for a vertical-rate study is refused.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "sextant/app/runner.hpp"
#include "sextant/core/error.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/maps/ring_map.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/tracking/tracker.hpp"

using namespace sextant;

namespace {
RunOutcome run(std::vector<std::string> sets) {
  sets.push_back("tracking.mode=map");
  sets.push_back("output.figures=false");
  RunOptions o;
  o.record = false;
  return run_scenario(load_scenario("", sets), o);
}
}  // namespace

// The default beam (74 particles, their own closed orbits up to 1 cm off the design
// orbit by dispersion) is inside; the domain is reported and holds its tolerance.
TEST(MapDomain, TheDefaultBeamIsInsideAndTheDomainIsMeasured) {
  const RunOutcome r = run({"tracking.duration=0.001"});
  ASSERT_TRUE(r.result.map);
  const MapDomain& d = r.result.map->domain;
  EXPECT_TRUE(d.passed);
  EXPECT_GE(d.shadows, 2u);
  EXPECT_EQ(d.turns, RingMap::kShadowTurns);
  EXPECT_GE(d.amplitude_x, 1e-2);  // the dispersive orbits of delta = +-2.5e-4
  EXPECT_EQ(d.amplitude_y, 1e-4);  // a flat beam: the floor
  EXPECT_LE(d.spin_rate_error, 1e-7);
  EXPECT_LE(d.orbit_error, MapDomain::kOrbitTolerance);
  EXPECT_EQ(r.result.map->outside_domain, 0);
  for (const auto& w : r.warnings) EXPECT_EQ(w.find("map mode"), std::string::npos) << w;
}

// A 3 cm beam at a strong sextupole: outside the domain. The default stops with the
// domain named (exit 2 from the CLI); `warn` counts the passes and says so. A tighter
// tolerance shrinks the domain.
TEST(MapDomain, ABeamOutsideStopsTheRunOrIsCounted) {
  const std::vector<std::string> wide = {"beam.transverse.radius=0.03", "ring.sextupole.strength=0.5",
                                         "control.pid.enabled=false", "tracking.duration=0.0002"};
  try {
    run(wide);
    FAIL() << "a 3 cm beam at k_s = 0.5 ran in map mode without a word";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("outside what the maps reproduce"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("shadow particle"), std::string::npos) << e.what();
  }
  std::vector<std::string> warn = wide;
  warn.push_back("tracking.map.outside=warn");
  const RunOutcome r = run(warn);
  EXPECT_GT(r.result.map->outside_domain, 0);
  EXPECT_FALSE(r.result.map->domain.passed);
  EXPECT_GT(r.result.map->domain.spin_rate_error, 1e-7);
  bool said = false;
  for (const auto& w : r.warnings) said = said || w.find("the shadow check failed") != std::string::npos;
  EXPECT_TRUE(said);
  // The default beam against a tolerance below its measured error: the check fails.
  EXPECT_THROW(run({"tracking.duration=0.0002", "tracking.map.tolerance=1e-12"}), InputError);
  // A radial field lifts the closed orbits off the plane: the box covers them.
  const RunOutcome lifted = run({"tracking.duration=0.002", "ring.imperfections.radial_field=1e-7"});
  EXPECT_TRUE(lifted.result.map->domain.passed);
  EXPECT_GT(lifted.result.map->domain.amplitude_y, 1e-4);
  EXPECT_EQ(lifted.result.map->outside_domain, 0);
}

// A particle that starts a map outside the box the shadows covered is counted, and with
// stop_outside the pusher refuses to go on.
TEST(MapDomain, APassFromOutsideTheShadowsBoxIsCounted) {
  Ring ring = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  RingMap map(MapSettings{});
  map.plan(ring, {ring.elements.size()});
  Particles beam;
  beam.resize(1);
  ParticleState p;
  p.x = 1e-3;
  beam.set(0, p);
  const TrackOptions opt;
  map.start(ring, beam, 0, 1, opt);
  ASSERT_TRUE(map.stats().domain.passed);
  EXPECT_LT(map.stats().domain.amplitude_x, 3e-3);  // a 1 mm betatron amplitude, and a tenth
  EXPECT_EQ(map.refuse(), "");
  ParticleStateT<Lanes> lanes;
  LaneMask alive(false);
  int32_t where[kLanes];
  p.x = 5e-3;  // five times as far
  set_lane(lanes, 0, p);
  alive[0] = true;
  map.track(ring, lanes, alive, 0, ring.elements.size(), 0, opt, where);
  EXPECT_GE(map.stats().outside_domain, 1);
  EXPECT_NE(map.refuse().find("outside the box the shadow check covered"), std::string::npos) << map.refuse();
}

// Order 2's vertical-rate error is the size of the EDM signal: refused with an EDM or two
// beams, accepted otherwise; order 3 is accepted.
TEST(MapDomain, OrderTwoIsRefusedForVerticalRates) {
  EXPECT_THROW(run({"tracking.map.order=2", "species.edm=1e-29", "tracking.duration=0.0002"}), InputError);
  EXPECT_THROW(run({"tracking.map.order=2", "beam.direction=both", "tracking.duration=0.0002"}), InputError);
  EXPECT_NO_THROW(run({"tracking.map.order=2", "tracking.duration=0.0002", "tracking.map.outside=warn"}));
  EXPECT_NO_THROW(run({"tracking.map.order=3", "species.edm=1e-29", "tracking.duration=0.0002"}));
}

// A map sees its segment's ends only: a particle whose orbit leaves the aperture inside a
// segment and comes back would be kept. Lanes whose linear envelope inside a segment
// nears the aperture go element by element there, so map mode loses each particle on
// the turn and at the element element mode does, and small amplitudes never pay for it.
TEST(MapDomain, LossesInsideASegmentAreWhereElementModeHasThem) {
  Ring ring = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  MapSettings ms;
  ms.linear_optics = map_linear_optics;  // as run_beam gives them
  RingMap map(ms);
  map.plan(ring, {ring.elements.size()});
  const TrackOptions opt;
  // 32 particles whatever the lanes (8 with AVX-512, 2 in the portable build).
  constexpr int kTurns = 40, kParticles = 32, kRuns = kParticles / kLanes;
  static_assert(kParticles % kLanes == 0);
  int lost_element_mode = 0;
  for (int run = 0; run < kRuns; ++run) {
    ParticleStateT<Lanes> pe, pm;
    LaneMask alive_e(false), alive_m(false);
    int32_t where_e[kLanes], where_m[kLanes];
    int64_t turn_e[kLanes], turn_m[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      // Amplitudes from 5 to 11 cm, with momentum offsets and vertical motion: some
      // are lost on the first turn, some later, some never.
      const int k = run * kLanes + l;
      ParticleState p;
      p.x = 0.05 + 0.06 * k / (kParticles - 1.0);
      p.px = (k % 3 - 1) * 2e-4;
      p.y = (k % 5) * 4e-3;
      p.ptau = (k % 4 - 1.5) * 2e-4;
      set_lane(pe, l, p);
      set_lane(pm, l, p);
      alive_e[l] = alive_m[l] = true;
      where_e[l] = where_m[l] = -1;
      turn_e[l] = turn_m[l] = -1;
    }
    for (int turn = 0; turn < kTurns; ++turn) {
      const LaneMask before_e = alive_e, before_m = alive_m;
      track_lanes(ring, pe, alive_e, 0, ring.elements.size(), turn, opt, where_e);
      map.track(ring, pm, alive_m, 0, ring.elements.size(), turn, opt, where_m);
      for (int l = 0; l < kLanes; ++l) {
        if (before_e[l] && !alive_e[l]) turn_e[l] = turn;
        if (before_m[l] && !alive_m[l]) turn_m[l] = turn;
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      SCOPED_TRACE("particle " + std::to_string(run * kLanes + l));
      EXPECT_EQ(turn_m[l], turn_e[l]);
      EXPECT_EQ(where_m[l], where_e[l]);
      lost_element_mode += turn_e[l] >= 0;
    }
  }
  // The case is a case: some of the 32 are lost, not all.
  EXPECT_GT(lost_element_mode, 4);
  EXPECT_LT(lost_element_mode, kParticles - 4);
  EXPECT_GT(map.stats().near_aperture, 0);
  // A 1 mm particle never goes element by element.
  RingMap small(ms);
  small.plan(ring, {ring.elements.size()});
  ParticleStateT<Lanes> p;
  ParticleState one;
  one.x = 1e-3;
  LaneMask alive(false);
  int32_t where[kLanes];
  for (int l = 0; l < kLanes; ++l) {
    set_lane(p, l, one);
    alive[l] = true;
  }
  for (int turn = 0; turn < 10; ++turn) small.track(ring, p, alive, 0, ring.elements.size(), turn, opt, where);
  EXPECT_EQ(small.stats().near_aperture, 0);
  EXPECT_TRUE(all(alive));
}
