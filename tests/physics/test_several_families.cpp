// Several sextupole families in one loop without an oracle (docs/theory.md, "Several
// families"): a pilot bunch of another emittance read apart by the polarimeter, the
// response matrix of the two signals to the two families measured by test runs, and the
// decoupled loop. Checked against the spin optics' predicted rates (a second method, no
// tracking) and against the optimiser's two-family optimum of the same beam.
#include <gtest/gtest.h>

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
          "control.pid.knob=sextupole.qf", "control.pid2.enabled=true",      "control.pid2.kp=30",
          "control.pid2.kd=30",          "control.scheme=response_matrix", "output.hdf5=false"};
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

TEST(SeveralFamilies, TwoFamiliesOnTwoSignalsOutlastTheOneFamilyLoopAsTheOptimiserPredicts) {
  // 40 ms of storage (23 synchrotron periods; the fit on the second half), the paper's
  // gains on sextupole.qf, a tenth of them on sextupole.qd (its signal's response, the
  // pilot's, is 14 times the beam's: the same loop factor), cumulative window.
  std::vector<std::string> keys = two_family_keys();
  keys.push_back("tracking.duration=0.04");
  const RunOutcome two = run_scenario(load_scenario("", keys), RunOptions{});
  const RunOutcome one = run_scenario(
      load_scenario("", {"beam.particles=24", "beam.momentum.sigma=1e-4", "beam.transverse.emittance_x=1e-7",
                         "beam.transverse.emittance_y=1e-7", "tracking.duration=0.04", "output.hdf5=false"}),
      RunOptions{});
  ASSERT_EQ(two.result.beams().size(), 2u);
  EXPECT_EQ(two.result.beams()[1]->name, "pilot");
  EXPECT_EQ(two.result.lost, 0u);
  const double sct_two = two.result.beams()[0]->spin_coherence_time, sct_one = one.result.spin_coherence_time;
  // The independent estimate: the optimiser's two-family optimum of this beam (74
  // particles, examples/spin-analysis) predicts 629 s against 73.5 s where the one-family
  // loop drives the mean rate to zero, 8.6 times. Tracked here: 567 s against 68.9 s
  // (8.2 times; the loop has not settled in 40 ms). Asserted: more than 7 times.
  EXPECT_GT(sct_two, 7.0 * sct_one) << sct_two << " s against " << sct_one << " s";
  // Each family's sample holds its signal and the decoupled error; the summary the matrix.
  const ControlSample& last = two.control->last_sample();
  ASSERT_EQ(last.family.size(), 2u);
  for (const auto& f : last.family) EXPECT_TRUE(std::isfinite(f.signal));
  EXPECT_EQ(last.family[0].signal, last.measured);
  EXPECT_FALSE(two.summary.response_matrix.empty());
  // The recorded matrix as the key takes it gives the same run, without its test runs.
  keys.push_back("control.response.matrix=" + two.summary.response_matrix);
  const RunOutcome given = run_scenario(load_scenario("", keys), RunOptions{});
  EXPECT_EQ(given.control->applied(0), two.control->applied(0));
  EXPECT_EQ(given.control->applied(1), two.control->applied(1));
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
