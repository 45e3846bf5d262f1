// Several sextupole families in one loop without an oracle (docs/theory.md, "Several
// families"): a pilot bunch of another emittance read apart by the polarimeter, the
// response matrix of the two signals to the two families measured by test runs, and the
// decoupled loop. Checked against the spin optics' predicted rates (a second method, no
// tracking) and against the optimiser's two-family optimum of the same beam.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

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

TEST(SeveralFamilies, TheMeasuredResponseMatrixAgreesWithTheSpinOpticsPrediction) {
  const Scenario sc = load_scenario("", two_family_keys());
  Ring ring = build_ring(sc);
  const auto control = build_control(sc, ring);
  const auto R = response_matrix(sc, ring, *control, RunOptions{});
  ASSERT_EQ(R.size(), 2u);
  // The second method: each bunch's mean of the predicted averaged rates (spin optics,
  // Omega(0) + K delta_hat^2 + K_x J_x + K_y J_y per particle), differentiated in each
  // knob by the same central difference.
  std::vector<double> d;
  const Particles beam = build_beam(sc, ring, d);
  const Particles pilot = build_beam(pilot_scenario(sc), ring, d);
  const double step = sc.settings().control.response.step;
  const char* knobs[2] = {"sextupole.qf", "sextupole.qd"};
  for (std::size_t f = 0; f < 2; ++f) {
    std::vector<double> mean[2];
    for (double k : {step, -step}) {
      Ring r = ring;
      r.set_knob(knobs[f], ring.knob(knobs[f]) + k);
      const Particles* bunches[2] = {&beam, &pilot};
      for (std::size_t b = 0; b < 2; ++b)
        mean[b].push_back(predicted_figures(beam_spin_optics(r, Frame::cw(), 3, bunches[b]).predicted).mean);
    }
    for (std::size_t b = 0; b < 2; ++b) {
      const double predicted = (mean[b][0] - mean[b][1]) / (2.0 * step);
      // The test run fits 2 synchrotron periods from injection (the prediction averages
      // over the oscillations). Measured (rad/s per T/m^2), test run against prediction:
      // qf 30.53 / 30.80 (beam), -368.3 / -357.2 (pilot); qd 3.95 / 2.95, 425.0 / 412.6:
      // within 2.9 % of the largest response; asserted to 4 %.
      EXPECT_NEAR(R[b][f], predicted, 0.04 * std::abs(R[1][1])) << "signal " << b << ", family " << knobs[f];
    }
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
}

}  // namespace
}  // namespace sextant
