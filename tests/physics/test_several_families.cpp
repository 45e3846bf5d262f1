// Several sextupole families in one loop without an oracle (docs/theory.md, "Several
// families"): a pilot bunch of another emittance read apart by the polarimeter, the
// response matrix of the two signals to the two families measured by test runs, and the
// decoupled loop. Checked against the spin optics' predicted rates (a second method, no
// tracking) and against the optimiser's two-family optimum of the same beam.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sextant/app/run_directory.hpp"
#include "sextant/app/runner.hpp"
#include "sextant/control/control_system.hpp"
#include "sextant/core/error.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/optics/spin_optimize.hpp"
#include "sextant/setup/build.hpp"

namespace sextant {
namespace {

TEST(SeveralFamilies, TheDecouplingMatrixLeavesEachFamilyItsOwnSignalsResponse) {
  // W = diag(R) R^-1: W R = diag(R), so a change of (W e)_f moves family f alone.
  const std::vector<std::vector<double>> r = {{2.0, 1.0}, {3.0, 4.0}};
  const auto w = decoupling_matrix(r);
  for (std::size_t i = 0; i < 2; ++i)
    for (std::size_t j = 0; j < 2; ++j) {
      double wr = 0.0;
      for (std::size_t k = 0; k < 2; ++k) wr += w[i][k] * r[k][j];
      EXPECT_NEAR(wr, i == j ? r[i][i] : 0.0, 1e-15) << i << j;
    }
  // A diagonal R: each family on its own signal, the one-signal loop's errors.
  const auto d = decoupling_matrix({{5.0, 0.0}, {0.0, -7.0}});
  EXPECT_EQ(d[0][0], 1.0);
  EXPECT_EQ(d[1][1], 1.0);
  EXPECT_EQ(d[0][1], 0.0);
  EXPECT_EQ(d[1][0], 0.0);
  // Signals that do not tell the families apart, and a matrix of the wrong shape.
  EXPECT_THROW(decoupling_matrix({{1.0, 2.0}, {2.0, 4.0}}), InputError);
  EXPECT_THROW(decoupling_matrix({{1.0, 2.0}}), InputError);
}

// The beam of examples/spin-analysis (hybrid696, eps_x = eps_y = 1e-7, sigma_delta =
// 1e-4) with 24 particles, a pilot bunch of four times its vertical emittance, and the
// loop on sextupole.qf (the beam's signal) and sextupole.qd (the pilot's).
std::vector<std::string> two_family_keys() {
  return {"beam.particles=24",           "beam.momentum.sigma=1e-4",        "beam.transverse.emittance_x=1e-7",
          "beam.transverse.emittance_y=1e-7", "beam.pilot.particles=24",     "beam.pilot.emittance_y_factor=4",
          "control.pid.knob=sextupole.qf", "control.pid.kp=100",             "control.pid.kd=100",
          "control.pid2.enabled=true",   "control.pid2.kp=8",               "control.pid2.kd=8",
          "control.scheme=response_matrix", "output.hdf5=false"};
}

// The second method for a response matrix: each bunch's mean of the predicted averaged
// rates (spin optics, Omega(0) + K delta_hat^2 + K_x J_x + K_y J_y per particle),
// differentiated in each knob by the same central difference as the test runs.
void predict_response(const Scenario& sc, std::vector<std::vector<double>>& out) {
  const Ring ring = build_ring(sc);
  std::vector<double> d;
  Particles both = build_beam(sc, ring, d);
  const std::size_t nb = both.size();
  both.append(build_beam(pilot_scenario(sc), ring, d));
  const double step = sc.settings().control.response.step;
  const char* knobs[2] = {"sextupole.qf", "sextupole.qd"};
  out.assign(2, std::vector<double>(2));
  for (std::size_t f = 0; f < 2; ++f) {
    std::vector<double> mean[2];
    for (double k : {step, -step}) {
      Ring r = ring;
      r.set_knob(knobs[f], ring.knob(knobs[f]) + k);
      // One map for both bunches: the beam's particles first, then the pilot's.
      const PredictedRates all = beam_spin_optics(r, Frame::cw(), 3, &both).predicted;
      ASSERT_EQ(all.rate.size(), both.size());
      for (std::size_t b = 0; b < 2; ++b) {
        PredictedRates one;
        one.rate.assign(all.rate.begin() + (b ? nb : 0), b ? all.rate.end() : all.rate.begin() + nb);
        mean[b].push_back(predicted_figures(one).mean);
      }
    }
    for (std::size_t b = 0; b < 2; ++b) out[b][f] = (mean[b][0] - mean[b][1]) / (2.0 * step);
  }
}
std::vector<std::vector<double>> predicted_response(const Scenario& sc) {
  std::vector<std::vector<double>> out;
  predict_response(sc, out);
  return out;
}

TEST(SeveralFamilies, TheMeasuredResponseMatrixAgreesWithTheSpinOpticsPrediction) {
  const Scenario sc = load_scenario("", two_family_keys());
  Ring ring = build_ring(sc);
  const auto control = build_control(sc, ring);
  const auto R = response_matrix(sc, ring, *control, RunOptions{});
  ASSERT_EQ(R.size(), 2u);
  const auto predicted = predicted_response(sc);
  for (std::size_t f = 0; f < 2; ++f)
    for (std::size_t b = 0; b < 2; ++b) {
      // The test run fits 2 synchrotron periods from injection (the prediction averages
      // over the oscillations). Measured (rad/s per T/m^2), test run against prediction:
      // qf 30.53 / 30.80 (beam), -368.3 / -357.2 (pilot); qd 3.95 / 2.95, 425.0 / 412.6:
      // within 2.9 % of the largest response; asserted to 4 %.
      EXPECT_NEAR(R[b][f], predicted[b][f], 0.04 * std::abs(R[1][1])) << "signal " << b << ", family " << f;
    }
  // The pilot's larger vertical emittance is what tells the families apart: its
  // responses differ from the beam's by more than the beam's own.
  EXPECT_GT(std::abs(R[1][1] - R[0][1]), 2.0 * std::abs(R[0][1]));
}

// The knobs' mean over the rate fit's window: the setting whose predicted rates the
// tracked ones average to (the rates are linear in the knobs).
std::vector<double> window_mean_knobs(const RunOutcome& r) {
  std::vector<double> mean(r.control->families().size(), 0.0);
  double n = 0;
  for (const ControlSample& s : r.control->samples())
    if (s.time >= r.summary.fit_start_time) {
      for (std::size_t f = 0; f < mean.size(); ++f) mean[f] += s.family[f].applied;
      n += 1;
    }
  for (double& m : mean) m /= n;
  return mean;
}

double predicted_sct(const Scenario& sc, double qf, double qd) {
  Ring ring = build_ring(sc);
  ring.set_knob("sextupole.qf", qf);
  ring.set_knob("sextupole.qd", qd);
  std::vector<double> d;
  const Particles beam = build_beam(sc, ring, d);
  return predicted_figures(beam_spin_optics(ring, Frame::cw(), 3, &beam).predicted).sct;
}

TEST(SeveralFamilies, TwoFamiliesOnTwoSignalsReachTheOptimisersOptimumFromZero) {
  // 100 ms of storage (58 synchrotron periods; the fit on the second half), both families
  // from k = 0, gains for a loop factor |R_ff| tau (K_P + 2 K_D) of about 1 each (R_00
  // = 30.5, R_11 = 425 rad/s per T/m^2), cumulative window.
  std::vector<std::string> keys = two_family_keys();
  keys.push_back("tracking.duration=0.1");
  const Scenario sc = load_scenario("", keys);
  const RunOutcome two = run_scenario(sc, RunOptions{});
  const RunOutcome one = run_scenario(
      load_scenario("", {"beam.particles=24", "beam.momentum.sigma=1e-4", "beam.transverse.emittance_x=1e-7",
                         "beam.transverse.emittance_y=1e-7", "tracking.duration=0.1", "output.hdf5=false"}),
      RunOptions{});
  ASSERT_EQ(two.result.beams().size(), 2u);
  EXPECT_EQ(two.result.beams()[1]->name, "pilot");
  EXPECT_EQ(two.result.lost, 0u);
  const double sct_two = two.result.beams()[0]->spin_coherence_time, sct_one = one.result.spin_coherence_time;
  // Tracked: 631.6 s against 66.8 s for the paper's one-family loop (which drives the
  // beam-mean rate to zero; the optimiser, examples/spin-analysis, predicts 629 s and
  // 73.5 s for the 74-particle beam, 8.6 times). Asserted: more than 7 times.
  EXPECT_GT(sct_two, 7.0 * sct_one) << sct_two << " s against " << sct_one << " s";
  // The second method: the spin optics' SCT at the knobs' mean over the window (628.0 s,
  // 0.6 % from the tracked), and at the optimiser's two-family optimum of the 74-particle
  // beam (qf -0.001106, qd -0.001006 T/m^2: 632 s for this beam). The loop, which knows
  // neither, sits within 1.2e-5 and 1.4e-5 T/m^2 of that optimum.
  const std::vector<double> k = window_mean_knobs(two);
  const double at_loop = predicted_sct(sc, k[0], k[1]), at_optimum = predicted_sct(sc, -0.001106, -0.001006);
  EXPECT_NEAR(at_loop, sct_two, 0.05 * sct_two);
  EXPECT_GT(at_loop, 0.95 * at_optimum) << at_loop << " s against " << at_optimum << " s";
  // Each family's sample holds its signal and the decoupled error; the summary the matrix.
  const ControlSample& last = two.control->last_sample();
  ASSERT_EQ(last.family.size(), 2u);
  for (const auto& f : last.family) EXPECT_TRUE(std::isfinite(f.signal));
  EXPECT_EQ(last.family[0].signal, last.measured);
  EXPECT_FALSE(two.summary.response_matrix.empty());
}

std::vector<std::vector<double>> parse_matrix(const std::string& text) {
  std::vector<std::vector<double>> r;
  std::stringstream rows(text);
  for (std::string row; std::getline(rows, row, ';');) {
    std::istringstream in(row);
    r.emplace_back();
    for (double x; in >> x;) r.back().push_back(x);
  }
  return r;
}

TEST(SeveralFamilies, TheLockInMeasuresTheMatrixInTheFillAndTheLoopClosesOnIt) {
  // control.response.measure = lock_in: no test runs; the first 2 cycles of the dither
  // (half period: 2 synchrotron periods = 35 controller periods; 280 periods, 28.3 ms)
  // with the loops open, then the decoupled loop of the test-run scheme (the same beam
  // and gains). The closed loop's SCT against the test runs' and the spin optics' is
  // examples/two-families' (check.py).
  std::vector<std::string> keys = two_family_keys();
  keys.push_back("control.response.measure=lock_in");
  keys.push_back("tracking.duration=0.03");
  const Scenario sc = load_scenario("", keys);
  const RunOutcome r = run_scenario(sc, RunOptions{});
  const ControlSystem& c = *r.control;
  const int64_t half = 35, stretch = 2 * 4 * half;
  ASSERT_EQ(c.lock_in_periods(), stretch);
  const auto& samples = c.samples();
  ASSERT_GT(samples.size(), static_cast<std::size_t>(stretch + 5));
  // Each family's square wave about its start value (0), family 2's at half the rate;
  // the set value of period n is the one applied over period n + 1.
  const double step = sc.settings().control.response.step;
  for (int64_t n = 0; n + 1 < stretch; ++n)
    for (std::size_t f = 0; f < 2; ++f) {
      const double expected = ((n + 1) / (half << f)) % 2 == 0 ? step : -step;
      ASSERT_EQ(samples[n].family[f].applied, expected) << "period " << n << ", family " << f;
      ASSERT_EQ(samples[n].family[f].error, 0.0);  // open
    }
  // The loops close from the start values, on errors that start near zero (each
  // signal's target shifted by its value at the close): the first loop period acts.
  EXPECT_EQ(samples[stretch - 1].family[0].applied, 0.0);
  EXPECT_EQ(samples[stretch - 1].family[1].applied, 0.0);
  EXPECT_NE(samples[stretch].family[0].error, 0.0);
  EXPECT_LT(std::abs(samples[stretch].family[0].error), 0.1 * std::abs(samples[stretch - 1].measured));
  // The matrix the dither measured against the spin optics' prediction (a second method):
  // measured 30.24 3.373; -360.4 414.5 against 30.80 2.95; -357.2 412.6 (rad/s per
  // T/m^2): within 0.8 % of the largest response (the test runs: 2.9 %); asserted to 4 %
  // as the test runs' are.
  const auto R = parse_matrix(r.summary.response_matrix);
  ASSERT_EQ(R.size(), 2u);
  ASSERT_EQ(R[0].size(), 2u);
  ASSERT_EQ(R[1].size(), 2u);
  const auto predicted = predicted_response(sc);
  for (std::size_t b = 0; b < 2; ++b)
    for (std::size_t f = 0; f < 2; ++f)
      EXPECT_NEAR(R[b][f], predicted[b][f], 0.04 * std::abs(predicted[1][1])) << "signal " << b << ", family " << f;
  EXPECT_EQ(R, c.signals().response);
  auto warned = [](const RunOutcome& o, const std::string& what) {
    for (const auto& w : o.warnings)
      if (w.find(what) != std::string::npos) return true;
    return false;
  };
  // Its error from the two cycles' spread: 0.40 0.30; 0.24 0.21 (within 0.1 % of the
  // largest response), as far as the prediction is from it; no warning. (The matrix and
  // errors as examples/two-families' README quotes them.)
  ASSERT_EQ(c.response_error().size(), 2u);
  const double quoted[2][2][2] = {{{30.24, 0.40}, {3.373, 0.30}}, {{-360.4, 0.24}, {414.5, 0.21}}};
  for (std::size_t b = 0; b < 2; ++b)
    for (std::size_t f = 0; f < 2; ++f) {
      EXPECT_GT(c.response_error()[b][f], 0.0);
      EXPECT_LT(c.response_error()[b][f], 0.01 * std::abs(R[1][1]));
      EXPECT_NEAR(R[b][f], quoted[b][f][0], 0.051 * std::pow(10.0, std::floor(std::log10(std::abs(quoted[b][f][0]))) - 2));
      EXPECT_NEAR(c.response_error()[b][f], quoted[b][f][1], 0.0051);
    }
  EXPECT_FALSE(r.summary.response_matrix_error.empty());
  EXPECT_FALSE(warned(r, "lock-in's responses"));
  EXPECT_FALSE(warned(r, "not synchrotron-averaged"));
  // A dither faster than the synchrotron oscillation is said to be (half period 2
  // controller periods, 0.2 ms, against 1.73 ms).
  std::vector<std::string> fast = keys;
  for (const char* k : {"control.response.test_time=2e-4", "control.response.cycles=1", "tracking.duration=0.002"})
    fast.push_back(k);
  const RunOutcome f = run_scenario(load_scenario("", fast), RunOptions{});
  EXPECT_TRUE(warned(f, "not synchrotron-averaged"));
  EXPECT_TRUE(f.control->response_error().empty());  // one cycle: no spread to estimate from
  EXPECT_TRUE(f.summary.response_matrix_error.empty());
  // On pedm800 the bunch-mean rate's synchrotron oscillation (+-0.05 rad/s about its
  // mean at k = 0 with these 24 particles) buries a 1e-4 dither's response (3.5e-3 rad/s):
  // the cycles give the pilot's responses to +-35 against -65 (the prediction: -44), and
  // the run says so; with 1e-3 they agree to 8 % (examples/two-families).
  std::vector<std::string> p800 = keys;
  for (const char* k : {"ring.preset=pedm800", "control.pid.kp=-30", "control.pid.kd=-30", "control.pid2.kp=-20",
                        "control.pid2.kd=-20", "tracking.duration=0.02"})
    p800.push_back(k);
  const RunOutcome q = run_scenario(load_scenario("", p800), RunOptions{});
  EXPECT_TRUE(warned(q, "lock-in's responses of signal 2 are uncertain"));
  ASSERT_EQ(q.control->response_error().size(), 2u);
  const auto& rq = q.control->signals().response;
  const auto& eq = q.control->response_error();
  EXPECT_NEAR(rq[1][0], -8.03, 0.0051);
  EXPECT_NEAR(rq[1][1], -65.2, 0.051);
  EXPECT_NEAR(eq[1][0], 21.8, 0.051);
  EXPECT_NEAR(eq[1][1], 34.9, 0.051);
}

// A run stopped (as by a signal, a checkpoint written) at the progress `at` and resumed
// from its checkpoint: its knobs and matrix against the uninterrupted run's, bit for bit.
void expect_resume_equal(const std::vector<std::string>& keys, const RunOutcome& ref, double at,
                         const std::string& name) {
  const Scenario sc = load_scenario("", keys);
  const std::string d = ::testing::TempDir() + "lockin-" + name + "-" + std::to_string(::getpid());
  std::filesystem::remove_all(d);
  {
    RunDirectory dir(d, RunDirectory::Mode::Fresh);
    save_run_scenario(d, sc);
  }
  std::atomic<int> stop{0};
  RunOptions o;
  o.checkpoint_dir = d;
  o.stop = &stop;
  o.progress = [&](double f) {
    if (f >= at) stop = 1;
  };
  const RunOutcome cut = run_scenario(sc, o);
  ASSERT_TRUE(cut.result.interrupted) << name;
  std::ifstream in(d + "/checkpoint.bin", std::ios::binary);
  std::ostringstream blob;
  blob << in.rdbuf();
  const std::string b = blob.str();
  RunOptions again;
  again.resume = &b;
  const RunOutcome resumed = run_scenario(sc, again);
  std::filesystem::remove_all(d);
  EXPECT_EQ(resumed.summary.response_matrix, ref.summary.response_matrix) << name;
  EXPECT_FALSE(ref.summary.response_matrix_error.empty());
  EXPECT_EQ(resumed.summary.response_matrix_error, ref.summary.response_matrix_error) << name;
  EXPECT_EQ(resumed.warnings.size(), ref.warnings.size()) << name;
  ASSERT_EQ(resumed.control->samples().size(), ref.control->samples().size()) << name;
  for (std::size_t n = 0; n < ref.control->samples().size(); ++n)
    for (std::size_t f = 0; f < 2; ++f)
      ASSERT_EQ(resumed.control->samples()[n].family[f].applied, ref.control->samples()[n].family[f].applied)
          << name << ": period " << n << ", family " << f;
  EXPECT_EQ(resumed.result.beams()[0]->spin_rate_mean, ref.result.beams()[0]->spin_rate_mean) << name;
}

TEST(SeveralFamilies, TheLockInResumesBitForBitInItsStretchAndAfterTheClose) {
  // 8 + 8 particles, a short dither (half period 10 controller periods, two cycles: 80
  // periods, 8 ms) with polarimeter noise, 12 ms of storage: stopped in the stretch and
  // after the loops closed.
  std::vector<std::string> keys = two_family_keys();
  for (const char* k : {"beam.particles=8", "beam.pilot.particles=8", "control.response.measure=lock_in",
                        "control.response.test_time=1e-3", "control.polarimeter.noise=1e-6",
                        "tracking.duration=0.012", "output.checkpoint_interval=1e9"})
    keys.push_back(k);
  const RunOutcome ref = run_scenario(load_scenario("", keys), RunOptions{});
  expect_resume_equal(keys, ref, 0.25, "stretch");
  expect_resume_equal(keys, ref, 0.8, "closed");
}

TEST(SeveralFamilies, TheRecordedMatrixGivesTheSameLoopWithoutItsTestRuns) {
  std::vector<std::string> keys = two_family_keys();
  keys.push_back("tracking.duration=0.005");
  const RunOutcome measured = run_scenario(load_scenario("", keys), RunOptions{});
  keys.push_back("control.response.matrix=" + measured.summary.response_matrix);
  const RunOutcome given = run_scenario(load_scenario("", keys), RunOptions{});
  EXPECT_EQ(given.control->applied(0), measured.control->applied(0));
  EXPECT_EQ(given.control->applied(1), measured.control->applied(1));
  EXPECT_EQ(given.summary.response_matrix, measured.summary.response_matrix);
}

TEST(SeveralFamilies, EachFamilyHasItsOwnStrengthLimits) {
  // The paper's "limiting the maximum sextupole strength ... for each sextupole family":
  // the second family held above -2e-4 T/m^2 (it goes to about -1e-3 unlimited), the
  // first family free; the matrix given (no test runs).
  std::vector<std::string> keys = two_family_keys();
  for (const char* k : {"control.response.matrix=30.53 3.949; -368.3 425.0", "control.pid2.output_min=-2e-4",
                        "tracking.duration=0.02"})
    keys.push_back(k);
  const RunOutcome r = run_scenario(load_scenario("", keys), RunOptions{});
  double low[2] = {0.0, 0.0};
  for (const ControlSample& s : r.control->samples())
    for (std::size_t f = 0; f < 2; ++f) low[f] = std::min(low[f], s.family[f].set);
  EXPECT_EQ(low[1], -2e-4);   // held at its limit
  EXPECT_LT(low[0], -5e-4);   // the first family is not
  EXPECT_THROW(run_scenario(load_scenario("", {"control.pid2.output_min=1", "control.pid2.output_max=0"}), RunOptions{}),
               InputError);
}

TEST(SeveralFamilies, AnIllConditionedMatrixIsWarnedAbout) {
  // A pilot of twice the momentum spread on a beam without vertical emittance (hybrid696,
  // measured): the two families act on both signals almost alike, condition number 3.2e4.
  auto warned = [](const std::string& matrix) {
    std::vector<std::string> keys = two_family_keys();
    keys.push_back("control.response.matrix=" + matrix);
    keys.push_back("tracking.duration=1e-4");
    const RunOutcome r = run_scenario(load_scenario("", keys), RunOptions{});
    for (const auto& w : r.warnings)
      if (w.find("condition number") != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(warned("159.25 -132.44; 443.27 -368.74"));
  EXPECT_FALSE(warned("30.53 3.949; -368.3 425.0"));  // the vertical pilot's: ~24
}

TEST(SeveralFamilies, TheSchemeRefusesWhatItCannotRead) {
  // Each refused with its own reason.
  auto refused = [](const std::string& extra, const std::string& why) {
    std::vector<std::string> keys = two_family_keys();
    keys.push_back(extra);
    keys.push_back("beam.intensity=1e10");
    keys.push_back("tracking.duration=1e-4");
    try {
      run_scenario(load_scenario("", keys), RunOptions{});
      ADD_FAILURE() << extra << " ran";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << extra << ": " << e.what();
    }
  };
  refused("beam.pilot.particles=0", "needs a second signal");
  refused("control.pid2.enabled=false", "one signal per family");
  refused("control.polarimeter.model=counting", "counting model counts one beam");
  refused("beam.direction=both", "beside one beam");
  refused("control.response.matrix=1 2; 2 4", "singular");
  refused("control.response.matrix=1 2 3; 4 5 6", "each row needs 2");
  refused("control.response.matrix=1 x; 2 3", "'x' is not a number");
  // The lock-in: a dither as long as the run, and one the actuator's play swallows.
  refused("control.response.measure=lock_in", "the whole run or more");
  std::vector<std::string> keys = two_family_keys();
  for (const char* k : {"control.response.measure=lock_in", "control.actuator.hysteresis_width=1e-3",
                        "control.response.test_time=2e-4", "control.response.cycles=1", "tracking.duration=0.002"})
    keys.push_back(k);
  try {
    run_scenario(load_scenario("", keys), RunOptions{});
    ADD_FAILURE() << "a dither inside the hysteresis ran";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("did not move the knobs apart"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace sextant
