// Beams as a list: a run of several beams, each round its own ring in its own frame,
// gives each beam the results it has when run alone, bit for bit, and the loop and the
// results take any number of beams.
#include <gtest/gtest.h>

#include <cstring>

#include "sextant/core/error.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/maps/ring_map.hpp"
#include "sextant/run/beam_run.hpp"
#include "sextant/setup/build.hpp"

namespace sextant {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The per-particle and beam results of `a` and `b` are the same bits.
void expect_same_beam(const BeamResult& a, const BeamResult& b) {
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    const ParticleResult &p = a.particles[i], &q = b.particles[i];
    for (auto f : {&ParticleResult::delta, &ParticleResult::x0, &ParticleResult::y0, &ParticleResult::spin_rate,
                   &ParticleResult::vertical_spin_rate, &ParticleResult::sx, &ParticleResult::sy, &ParticleResult::ss})
      EXPECT_TRUE(same_bits(p.*f, q.*f)) << a.name << " particle " << i;
  }
  EXPECT_TRUE(same_bits(a.spin_rate_mean, b.spin_rate_mean));
  EXPECT_TRUE(same_bits(a.vertical_spin_rate_mean, b.vertical_spin_rate_mean));
  EXPECT_TRUE(same_bits(a.mean_y, b.mean_y));
  ASSERT_EQ(a.turn_means.size(), b.turn_means.size());
  for (std::size_t t = 0; t < a.turn_means.size(); ++t)
    EXPECT_TRUE(same_bits(a.turn_means[t].mean_sy, b.turn_means[t].mean_sy)) << a.name << " turn " << t;
  EXPECT_EQ(a.direction, b.direction);
}

struct ThreeBeams {
  Ring cw, ccw;
  Particles main, pilot, reversed;
  std::vector<double> d_main, d_pilot, d_reversed;
  ThreeBeams(const std::vector<std::string>& sets) {
    const Scenario sc = load_scenario("", sets);
    cw = build_ring(sc);
    ccw = cw.counter_rotating();
    main = build_beam(sc, cw, d_main);
    reversed = build_beam(sc, ccw, d_reversed, Frame::ccw());
    // The pilot bunch: a beam of its own distribution (three particles off momentum).
    Scenario ps = sc;
    ps.set("beam.particles", "3", "test");
    ps.set("beam.momentum.sigma", "5e-5", "test");
    pilot = build_beam(ps, cw, d_pilot);
  }
  RunSettings settings() const {
    RunSettings st;
    st.turns = 40;
    st.threads = 2;
    return st;
  }
  // One beam alone, in its frame.
  RunResult alone(Ring& ring, Particles beam, const std::vector<double>& d, const std::string& name, Frame f,
                  const MapSettings* map) const {
    RunSettings st = settings();
    st.map = map;
    st.beams = {BeamSpec{name, &ring, 0, beam.size(), f}};
    return run_beam(ring, beam, d, st);
  }
  // The three together: main (cw), pilot (cw), reversed (ccw).
  RunResult together(const MapSettings* map) {
    Particles all = main;
    all.append(pilot);
    all.append(reversed);
    std::vector<double> d = d_main;
    d.insert(d.end(), d_pilot.begin(), d_pilot.end());
    d.insert(d.end(), d_reversed.begin(), d_reversed.end());
    RunSettings st = settings();
    st.map = map;
    const std::size_t a = main.size(), b = a + pilot.size();
    st.beams = {BeamSpec{"cw", &cw, 0, a, Frame::cw()}, BeamSpec{"pilot", &cw, a, b, Frame::cw()},
                BeamSpec{"ccw", &ccw, b, all.size(), Frame::ccw()}};
    return run_beam(cw, all, d, st);
  }
};

void check_three_beams(const MapSettings* map) {
  ThreeBeams t({"beam.particles=10", "ring.sextupole.strength=-0.0016"});
  const RunResult r = t.together(map);
  ASSERT_EQ(r.beams().size(), 3u);
  EXPECT_EQ(r.name, "cw");
  EXPECT_EQ(r.more_beams[0].name, "pilot");
  EXPECT_EQ(r.more_beams[1].name, "ccw");
  EXPECT_EQ(r.more_beams[1].direction, "ccw");
  EXPECT_EQ(r.turns, 40);
  expect_same_beam(r, t.alone(t.cw, t.main, t.d_main, "cw", Frame::cw(), map));
  expect_same_beam(r.more_beams[0], t.alone(t.cw, t.pilot, t.d_pilot, "pilot", Frame::cw(), map));
  expect_same_beam(r.more_beams[1], t.alone(t.ccw, t.reversed, t.d_reversed, "ccw", Frame::ccw(), map));
  // The two-beam figures come from the first beam of each direction.
  const TwoBeamFigures two = two_beam_figures(r);
  ASSERT_TRUE(two.cw && two.ccw);
  EXPECT_EQ(two.cw->name, "cw");
  EXPECT_EQ(two.ccw->name, "ccw");
  EXPECT_TRUE(same_bits(two.edm_estimate, 0.5 * (r.vertical_spin_rate_mean - r.more_beams[1].vertical_spin_rate_mean)));
  if (map) {
    // Each beam's ring has its own maps: three sets of builds.
    ASSERT_TRUE(r.map.has_value());
    EXPECT_EQ(r.map->builds, 3);
  }
}

TEST(Beams, ThreeBeamsEachAsIfAlone) { check_three_beams(nullptr); }

TEST(Beams, ThreeBeamsEachAsIfAloneInMapMode) {
  MapSettings map;
  check_three_beams(&map);
}

TEST(Beams, TheListIsChecked) {
  ThreeBeams t({"beam.particles=4"});
  RunSettings st = t.settings();
  Particles b = t.main;
  auto refused = [&](std::vector<BeamSpec> beams, const char* what) {
    st.beams = std::move(beams);
    try {
      run_beam(t.cw, b, t.d_main, st);
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      return;
    }
    ADD_FAILURE() << "accepted: " << what;
  };
  refused({BeamSpec{"a", &t.cw, 0, 2, Frame::cw()}}, "the last to the end");
  refused({BeamSpec{"a", &t.cw, 0, 2, Frame::cw()}, BeamSpec{"b", &t.cw, 3, 4, Frame::cw()}}, "each next where");
  refused({BeamSpec{"a", &t.cw, 0, 2, Frame::cw()}, BeamSpec{"a", &t.cw, 2, 4, Frame::cw()}}, "two beams named 'a'");
  Ring short_ring = t.cw;
  short_ring.elements.pop_back();
  short_ring.prepare();
  refused({BeamSpec{"a", &t.cw, 0, 2, Frame::cw()}, BeamSpec{"b", &short_ring, 2, 4, Frame::cw()}},
          "different number of elements");
}
}  // namespace
}  // namespace sextant
