// Observers of the turn loop a user sets up from a scenario: knob ramps and beam monitors.
#include <gtest/gtest.h>

#include <fstream>

#include "sextant/app/runner.hpp"
#include "sextant/control/knob_ramp.hpp"
#include "tmp_file.hpp"

using namespace sextant;

namespace {
using test_helpers::write_tmp;
}  // namespace

TEST(Ramp, PiecewiseLinearAndHeldAtTheEnds) {
  RampFunction r{{1.0, 2.0, 4.0}, {10.0, 20.0, 0.0}};
  EXPECT_DOUBLE_EQ(r.at(0.0), 10.0);
  EXPECT_DOUBLE_EQ(r.at(1.5), 15.0);
  EXPECT_DOUBLE_EQ(r.at(3.0), 10.0);
  EXPECT_DOUBLE_EQ(r.at(9.0), 0.0);
}

TEST(Ramp, BadFilesNameFileAndLine) {
  auto error = [](const std::string& text) {
    try {
      read_ramp_file(write_tmp("ramp_bad.csv", text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("t,k,v\n0,a,1\n").find(":1: a ramp file starts with the header"), std::string::npos);
  EXPECT_NE(error("time,knob,value\n0,a,1\n0,a,2\n").find(":3: times of knob 'a' must increase"), std::string::npos);
  EXPECT_NE(error("time,knob,value\n0,a,x\n").find(":2: value expects a finite number"), std::string::npos);
  EXPECT_NE(error("time,knob,value\n").find("no rows"), std::string::npos);
}

TEST(Ramp, AQuadrupoleRampWhileThePidHoldsTheSpin) {
  const std::string ramp = write_tmp("ramp_q.csv",
                                     "time,knob,value\n"
                                     "0,quadrupole.gradient,0.05\n"
                                     "0.0015,quadrupole.gradient,0.0505\n");
  const Scenario sc = load_scenario("", {"tracking.duration=0.002", "output.hdf5=false", "control.ramp.file=" + ramp});
  const RunOutcome r = run_scenario(sc);
  EXPECT_DOUBLE_EQ(r.ring.knob("quadrupole.gradient"), 0.0505);  // held after 1.5 ms
  for (const auto& e : r.ring.elements)
    if (const auto* q = std::get_if<Quadrupole>(&e)) {
      EXPECT_DOUBLE_EQ(std::abs(q->gradient), 0.0505);
    }
  EXPECT_TRUE(r.control->active());
  const Scenario plain = load_scenario("", {"tracking.duration=0.002", "output.hdf5=false"});
  const RunOutcome p = run_scenario(plain);
  // The loop acted on the ramped ring: a different k_s history than without the ramp.
  EXPECT_NE(r.result.final_sextupole_strength, p.result.final_sextupole_strength);
  EXPECT_EQ(r.result.lost, 0u);
}

TEST(Ramp, AKnobALoopDrivesCannotBeRamped) {
  const std::string ramp = write_tmp("ramp_s.csv", "time,knob,value\n0,sextupole.strength,0.001\n");
  const Scenario sc = load_scenario("", {"tracking.duration=0.0002", "control.ramp.file=" + ramp});
  EXPECT_THROW(run_scenario(sc), InputError);
  const Scenario unknown = load_scenario(
      "", {"tracking.duration=0.0002", "control.ramp.file=" + write_tmp("ramp_u.csv", "time,knob,value\n0,nope,1\n")});
  EXPECT_THROW(run_scenario(unknown), InputError);
}

TEST(Monitors, BeamMeansAtEveryCellAndTheLastOneIsThePolarimeter) {
  const std::vector<std::string> sets = {"tracking.duration=0.0005", "output.hdf5=false", "beam.particles=12"};
  std::vector<std::string> with = sets;
  with.push_back("ring.monitors=true");
  const RunOutcome plain = run_scenario(load_scenario("", sets));
  const RunOutcome mon = run_scenario(load_scenario("", with));
  // Monitors change nothing: the same bits for every particle.
  ASSERT_EQ(plain.result.particles.size(), mon.result.particles.size());
  for (std::size_t i = 0; i < plain.result.particles.size(); ++i) {
    EXPECT_EQ(plain.result.particles[i].spin_rate, mon.result.particles[i].spin_rate);
    EXPECT_EQ(plain.result.particles[i].sx, mon.result.particles[i].sx);
  }
  const auto& ms = mon.result.monitors;
  ASSERT_EQ(ms.size(), 48u);
  const int64_t turns = mon.result.turns;
  for (const auto& m : ms) ASSERT_EQ(static_cast<int64_t>(m.turn.size()), turns);
  // BPM47 closes the last cell, at s = C: the polarimeter's place, so its <s_x> is the
  // turn record's, bit for bit, turn by turn.
  const MonitorSeries& last = ms.back();
  EXPECT_EQ(last.name, "BPM47");
  for (int64_t n = 0; n < turns; ++n) {
    EXPECT_EQ(last.sx[static_cast<std::size_t>(n)], mon.result.turn_means[static_cast<std::size_t>(n + 1)].mean_sx);
    EXPECT_EQ(last.turn[static_cast<std::size_t>(n)], static_cast<double>(n + 1));
  }
  // The beam's mean delta is conserved to the synchrotron oscillation: ~0 for the
  // symmetric quantile beam (|<delta>| << sigma = 1e-4).
  EXPECT_LT(std::abs(ms[10].delta.back()), 1e-6);
}

TEST(Monitors, AMonitorInARingFile) {
  const std::string ring = write_tmp("mon_ring.yaml",
                                     "elements:\n"
                                     "  D:  {type: deflector, length: 6.85, radius: 52.33014528}\n"
                                     "  O:  {type: drift, length: 3.625}\n"
                                     "  QF: {type: quadrupole, length: 0.4, gradient: 0.05, family: F}\n"
                                     "  QD: {type: quadrupole, length: 0.4, gradient: -0.05, family: D}\n"
                                     "  BPM: {type: monitor}\n"
                                     "sequence:\n"
                                     "  - {repeat: 24, sequence: [D, O, QF, O, D, O, QD, O]}\n"
                                     "  - BPM\n");
  const Scenario sc = load_scenario(
      write_tmp("mon_sc.yaml", "ring:\n  preset: file\n  lattice_file: " + ring + "\n  rf:\n    enabled: false\n"),
      {"tracking.duration=0.0002", "output.hdf5=false", "control.pid.enabled=false"});
  const RunOutcome r = run_scenario(sc);
  ASSERT_EQ(r.result.monitors.size(), 1u);
  EXPECT_EQ(r.result.monitors[0].name, "BPM");
  EXPECT_EQ(static_cast<int64_t>(r.result.monitors[0].sx.size()), r.result.turns);
}

#include "sextant/control/control_system.hpp"
#include "sextant/diagnostics/turn_record.hpp"
#include "sextant/setup/build.hpp"

namespace sextant {
namespace {
// Memory independent of the storage time: a run keeps at most kMaxTurnSamples beam-mean
// samples (every turn_stride_for turns) and about kMaxControlSamples control samples.
TEST(LongRuns, TheBeamMeanStrideKeepsTheRecordBounded) {
  EXPECT_EQ(turn_stride_for(0), 1);
  EXPECT_EQ(turn_stride_for(kMaxTurnSamples - 1), 1);  // turns 0..2^20-1: every turn
  EXPECT_EQ(turn_stride_for(kMaxTurnSamples), 2);
  for (int64_t turns : {kMaxTurnSamples, int64_t{257814}, int64_t{257814000}, int64_t{1} << 40}) {
    const int64_t s = turn_stride_for(turns);
    EXPECT_LE(turns / s + 1, kMaxTurnSamples) << turns;  // samples at turns 0, s, 2s, ...
    if (s > 1) {
      EXPECT_GT(turns / (s - 1) + 1, kMaxTurnSamples) << turns;  // the smallest such stride
    }
  }
}

// Thinning the control record changes what is recorded, never what the loop does: the
// same k_s bit for bit, the recorded samples those of every stride-th period and the last.
TEST(LongRuns, ControlSamplesThinnedTheLoopUnchanged) {
  const Scenario sc = load_scenario("", {});
  auto drive = [&](int64_t most, std::vector<ControlSample>& out) {
    Ring ring = build_ring(sc);
    auto cs = build_control(sc, ring);
    const int64_t periods = 101, tpp = cs->polarimeter().turns_per_period;
    cs->limit_samples(periods, most);
    const double T0 = ring.revolution_period();
    for (int64_t t = 1; t <= periods * tpp; ++t) {
      const double s[3] = {1e-4 * std::sin(1e-3 * static_cast<double>(t)), 0.0, 1.0};
      cs->on_turn(t, static_cast<double>(t) * T0, s, ring);
    }
    Particles beam;
    TurnContext ctx(ring, beam, nullptr);
    cs->finish(ctx);
    out = cs->samples();
    EXPECT_EQ(cs->periods(), periods);
    return cs->applied(0);
  };
  std::vector<ControlSample> all, thin;
  const double k_all = drive(1000, all), k_thin = drive(10, thin);
  EXPECT_EQ(k_all, k_thin);
  ASSERT_EQ(all.size(), 101u);
  ASSERT_EQ(thin.size(), 11u);  // periods 1, 12, ..., 100 (stride 11) and the last, 101
  for (std::size_t k = 0; k + 1 < thin.size(); ++k) EXPECT_EQ(thin[k].time, all[11 * k].time) << k;
  EXPECT_EQ(thin.back().time, all.back().time);
  EXPECT_EQ(thin.back().mean_sx, all.back().mean_sx);
}
}  // namespace
}  // namespace sextant

#include <random>

#include "sextant/diagnostics/spin_rate_fit.hpp"

// The spin-rate fit's per-turn angle: the wrapped difference of the two atan2 angles, by a
// series below 0.01 rad and atan2 above, to round-off on both sides of the switch, at
// the wrap through +-pi, for spins of any in-plane length.
TEST(RateFitAngle, InPlaneTurnIsTheWrappedAngleDifference) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-constants::pi, constants::pi), len(1e-3, 1.0);
  double worst_series = 0.0, worst_atan2 = 0.0;
  for (int n = 0; n < 200000; ++n) {
    const double a0 = u(rng);
    // Steps from 1e-12 rad to 3 rad, on both sides of the 0.01 switch.
    const double step = std::pow(10.0, -12.0 + 12.5 * (n % 1000) / 1000.0) * (n % 2 ? 1.0 : -1.0);
    const double a1 = a0 + step, l0 = len(rng), l1 = len(rng);
    const double got = in_plane_turn(l0 * std::sin(a0), l0 * std::cos(a0), l1 * std::sin(a1), l1 * std::cos(a1));
    // The exact turn is `step` (|step| < pi); the inputs carry the sin/cos round-off,
    // about 1e-16 rad.
    const double err = std::abs(got - step);
    double& worst = std::abs(step) < 0.0099 ? worst_series : worst_atan2;
    worst = std::max(worst, err);
  }
  EXPECT_LT(worst_series, 1e-15);
  EXPECT_LT(worst_atan2, 2e-15);
  // Across the wrap: from just below +pi to just above -pi is a small positive turn.
  const double a0 = constants::pi - 1e-3, a1 = -constants::pi + 2e-3;
  EXPECT_NEAR(in_plane_turn(std::sin(a0), std::cos(a0), std::sin(a1), std::cos(a1)), 3e-3, 1e-15);
  EXPECT_EQ(in_plane_turn(0.0, 1.0, 0.0, 1.0), 0.0);
  EXPECT_NEAR(in_plane_turn(0.0, 1.0, 0.0, -1.0), constants::pi, 1e-15);  // half a turn: +pi
}

// tracking.pace: the loop never runs ahead of the paced clock, says how late it ran, and
// moves no bit of the physics.
TEST(Pace, APacedRunKeepsTheClockAndTheBits) {
  // Four particles (the test's cost under the sanitizers), the PID on.
  const std::vector<std::string> base = {"tracking.duration=0.001", "output.hdf5=false", "beam.particles=4"};
  const RunOutcome fast = run_scenario(load_scenario("", base));
  EXPECT_EQ(fast.pacer->factor(), 0.0);
  EXPECT_GT(fast.pacer->real_time_factor(), 0.0);  // timed even when not paced
  // 1 ms of storage at 0.02 storage seconds per wall second: 0.05 s of wall time at least.
  std::vector<std::string> paced = base;
  paced.push_back("tracking.pace=0.02");
  const RunOutcome slow = run_scenario(load_scenario("", paced));
  ASSERT_EQ(slow.pacer->factor(), 0.02);
  // sleep_until never returns early; the last turn may end up to Pacer::kSlack early.
  const double timed = slow.result.duration - slow.result.duration / static_cast<double>(slow.result.turns);
  const double slack = std::chrono::duration<double>(Pacer::kSlack).count();
  EXPECT_LE(slow.pacer->real_time_factor(), timed / (timed / 0.02 - slack) * (1 + 1e-9));
  EXPECT_EQ(slow.pacer->periods(), slow.control->periods());
  EXPECT_GE(slow.pacer->lag_max(), 0.0);
  ASSERT_EQ(slow.result.particles.size(), fast.result.particles.size());
  for (std::size_t i = 0; i < fast.result.particles.size(); ++i)
    EXPECT_EQ(slow.result.particles[i].spin_rate, fast.result.particles[i].spin_rate) << i;
  EXPECT_EQ(slow.result.final_sextupole_strength, fast.result.final_sextupole_strength);
  for (const char* bad : {"fast", "-1", "0", "1x"})
    EXPECT_THROW(run_scenario(load_scenario("", {"tracking.duration=0.0001", std::string("tracking.pace=") + bad})),
                 InputError)
        << bad;
}
