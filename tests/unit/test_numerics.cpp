// Numerical honesty: the steppers count non-converged and stalled stage iterations and
// Newton-matrix fallbacks per particle, the run reports them (summary.json "numerics").
#include <gtest/gtest.h>

#include <cmath>

#include "sextant/app/runner.hpp"
#include "sextant/integrators/numerics.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/run/beam_run.hpp"
#include "sextant/tracking/tracker.hpp"

using namespace sextant;

namespace {
// A straight ring of one 10 m quadrupole with only a sextupole field, in a single step:
// for a particle 3 cm off axis with k_s = 3 T/m^2 the orbit bends from 3 cm to 19 cm
// over the step, far beyond what the linear (design-orbit) Newton matrix captures, and
// the stage iteration stops improving long before round-off. (With 1 m, or with 3 T/m^2
// over 10 m in more steps, it converges; stronger fields lose the particle.)
Ring strong_sextupole_ring(double ks) {
  Ring ring;
  ring.reference = Reference::magic(Species::proton());
  ring.elements.push_back(Marker{"polarimeter"});
  Quadrupole q;
  q.name = "Q";
  q.length = 10.0;
  q.gradient = 0.0;
  q.sextupole = ks;
  ring.elements.push_back(q);
  ring.aperture = 10.0;
  ring.prepare();
  return ring;
}
}  // namespace

TEST(Numerics, DefaultRingHasNoNonConvergedStep) {
  // The default study (the paper's headline PID beam, 74 particles, 20 ms): every step
  // converges to round-off. A shorter run of the same beam keeps the test quick.
  const Scenario sc = load_scenario("", {"tracking.duration=0.002", "output.hdf5=false"});
  const RunOutcome r = run_scenario(sc);
  EXPECT_GT(r.result.turns, 0);
  EXPECT_EQ(r.result.numerics.nonconverged_steps, 0u);
  EXPECT_EQ(r.result.numerics.stalled_steps, 0u);
  EXPECT_EQ(r.result.numerics.newton_fallbacks, 0u);
}

TEST(Numerics, SoftEdgesAndSphericalDeflectorsConvergeToo) {
  for (const char* set : {"ring.deflector.edge=soft", "ring.deflector.field_index=2"}) {
    const Scenario sc = load_scenario("", {"tracking.duration=0.0005", "output.hdf5=false", set});
    const RunOutcome r = run_scenario(sc);
    EXPECT_EQ(r.result.numerics.total(), 0u) << set;
  }
}

TEST(Numerics, AStepBuiltToFailIsCountedPerParticle) {
  const Ring ring = strong_sextupole_ring(3.0);
  const NumericsCounters before = numerics_counters;
  ParticleState p;
  p.x = 0.03;
  track_turn(ring, p, 0, TrackOptions{true, true});
  const NumericsCounters one = numerics_counters - before;
  EXPECT_EQ(one.nonconverged_steps + one.stalled_steps, 1u);
  // The same through run_beam, 3 particles: counted once per particle and step, and
  // reported in the run's result (summary.json "numerics").
  Ring r2 = ring;
  Particles beam;
  beam.resize(3);
  for (std::size_t i = 0; i < 3; ++i) beam.x[i] = 0.03;
  RunSettings st;
  st.turns = 1;
  st.threads = 1;
  const RunResult res = run_beam(r2, beam, {0, 0, 0}, st);
  EXPECT_EQ(res.numerics.nonconverged_steps + res.numerics.stalled_steps, 3u);
}

TEST(Numerics, AStaleRingIsNeverTracked) {
  // An element changed after prepare(): its cached constants (here the Newton matrix
  // for 1 step) no longer match it, and tracking refuses rather than use them.
  Ring ring = strong_sextupole_ring(0.0);
  std::get<Quadrupole>(ring.elements[1]).stepper.steps = 4;
  ParticleState p;
  p.x = 1e-3;
  EXPECT_THROW(track_turn(ring, p, 0, TrackOptions{true, true}), InputError);
  Particles beam;
  beam.resize(1);
  RunSettings st;
  st.turns = 1;
  st.threads = 1;
  EXPECT_THROW(run_beam(ring, beam, {0.0}, st), InputError);
  ring.prepare();
  EXPECT_EQ(track_turn(ring, p, 0, TrackOptions{true, true}), -1);
}

TEST(Numerics, AMismatchedNewtonMatrixIsAFallback) {
  // The stepper given a Newton matrix made for other steps integrates without it, and
  // counts each step that did so.
  Ring ring = strong_sextupole_ring(0.0);
  const auto& q = std::get<Prepared<Quadrupole>>(ring.prepared()[1]);
  const NumericsCounters before = numerics_counters;
  ParticleState p;
  p.x = 1e-3;
  integrate(QuadSextField{q.c.kq, q.c.ks, q.c.uniform}, ring.kinematics(), 0.0, q.e.length, 3, 4, p, true,
            &q.c.newton);
  EXPECT_EQ((numerics_counters - before).newton_fallbacks, 4u);  // one per step
}
