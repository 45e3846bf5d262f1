// Knobs from the spin optics (optics/spin_optimize.hpp): the minimiser's optimum against
// a second method, the predicted rates' own dependence on the knob fitted by hand (each
// particle's rate is a polynomial in a sextupole strength: the field is linear in it, and
// the orbit's and slip's changes make the rate quadratic at most to this order), and the
// refusals. A 12-cell version of the paper's ring keeps each evaluation to 0.4 s.
#include <gtest/gtest.h>

#include <cmath>

#include "sextant/optics/spin_optimize.hpp"
#include "sextant/setup/build.hpp"

using namespace sextant;

namespace {
const std::vector<std::string> kSmallRing = {"ring.cells=12",
                                             "ring.circumference=174",
                                             "ring.rf.harmonic=20",
                                             "control.pid.enabled=false",
                                             "beam.particles=24",
                                             "beam.transverse.emittance_x=1e-9",
                                             "beam.transverse.emittance_y=1e-9"};

std::vector<double> rates_at(const Ring& ring, const Particles& beam, double k) {
  Ring r = ring;
  r.set_knob("sextupole.strength", k);
  r.prepare();
  return beam_spin_optics(r, Frame::cw(), 3, &beam).predicted.rate;
}
}  // namespace

TEST(SpinOptimize, OneFamilyOptimumAgainstTheRatesFittedInTheKnob) {
  const Scenario sc = load_scenario("", kSmallRing);
  const Ring ring = build_ring(sc);
  std::vector<double> deltas;
  const Particles beam = build_beam(sc, ring, deltas);
  // Each particle's rate at k0 - d, k0, k0 + d: r_i(k) = a_i + b_i (k - k0) + c_i (k - k0)^2
  // through them. On this small ring the optimum lies near k0 = -0.03 T/m^2.
  const double k0 = -0.03, d = 0.005;
  const auto m = rates_at(ring, beam, k0 - d), z = rates_at(ring, beam, k0), p = rates_at(ring, beam, k0 + d);
  const std::size_t n = z.size();
  ASSERT_EQ(n, beam.size());
  auto at = [&](double kk, double& mean, double& var) {
    const double k = kk - k0;
    std::vector<double> r(n);
    mean = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double b = (p[i] - m[i]) / (2 * d), c = (p[i] - 2 * z[i] + m[i]) / (2 * d * d);
      r[i] = z[i] + b * k + c * k * k;
      mean += r[i] / static_cast<double>(n);
    }
    var = 0.0;
    for (double v : r) var += (v - mean) * (v - mean) / static_cast<double>(n);
  };
  // The fitted model's variance minimum (a grid, then golden sections) and mean zero
  // (bisection) over [k0 - d, k0 + d].
  double best = 0.0, best_var = 1e300, mean = 0, var = 0;
  for (int j = -500; j <= 500; ++j) {
    at(k0 + j * 1e-5, mean, var);
    if (var < best_var) best_var = var, best = k0 + j * 1e-5;
  }
  double lo = best - 1e-5, hi = best + 1e-5;
  for (int it = 0; it < 80; ++it) {
    const double a = lo + 0.382 * (hi - lo), b = hi - 0.382 * (hi - lo);
    double va, vb;
    at(a, mean, va);
    at(b, mean, vb);
    (va < vb ? hi : lo) = va < vb ? b : a;
  }
  const double k_sct = 0.5 * (lo + hi);
  double zlo = k0 - d, zhi = k0 + d, mlo;
  at(zlo, mlo, var);
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (zlo + zhi);
    double mm;
    at(mid, mm, var);
    if ((mm < 0) == (mlo < 0)) zlo = mid, mlo = mm;
    else zhi = mid;
  }
  const double k_mean = 0.5 * (zlo + zhi);

  SpinOptimizeSettings s;
  s.knobs = {{"sextupole.strength", -0.05, 0.01}};
  s.objective = "sct";
  const SpinOptimizeResult sct = optimize_spin(ring, Frame::cw(), beam, s);
  s.objective = "mean_rate";
  const SpinOptimizeResult zero = optimize_spin(ring, Frame::cw(), beam, s);
  EXPECT_TRUE(sct.converged) << sct.stop;
  EXPECT_TRUE(zero.converged) << zero.stop;
  // The model's truncation (a cubic term in k over +-d) and the minimiser's tolerance
  // (6e-8 T/m^2) against 1e-4 of the optimum (measured: 1.6e-5 for sct, 6e-8 for the mean).
  EXPECT_NEAR(sct.optimum[0], k_sct, 1e-4 * std::abs(k_sct)) << "model optimum " << k_sct;
  EXPECT_NEAR(zero.optimum[0], k_mean, 1e-4 * std::abs(k_mean)) << "model zero " << k_mean;
  // The optimum improves on the start, and the history holds every evaluation.
  const PredictedFigures f0 = predicted_figures(sct.at_start().predicted), f1 = predicted_figures(sct.at_optimum().predicted);
  EXPECT_GT(f1.sct, 10.0 * f0.sct);
  EXPECT_GE(sct.history.size(), 3u);
  double best_seen = 0;
  for (const auto& h : sct.history) best_seen = std::max(best_seen, h.figures().sct);
  EXPECT_NEAR(f1.sct, best_seen, 1e-9 * best_seen);
}

TEST(SpinOptimize, RefusesWhatItCannotPredictOrDo) {
  const Scenario sc = load_scenario("", kSmallRing);
  const Ring ring = build_ring(sc);
  std::vector<double> deltas;
  const Particles beam = build_beam(sc, ring, deltas);
  auto refused = [&](SpinOptimizeSettings s, const Ring& r, const std::string& says) {
    try {
      optimize_spin(r, Frame::cw(), beam, s);
      ADD_FAILURE() << says << ": accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  SpinOptimizeSettings s;
  s.knobs = {{"sextupole.qx", -0.01, 0.01}};
  refused(s, ring, "no knob 'sextupole.qx'");
  s.knobs = {{"sextupole.qf", 0.001, 0.01}};
  refused(s, ring, "outside its bounds");
  s.knobs = {{"sextupole.qf", -0.01, 0.01}, {"sextupole.qf", -0.01, 0.01}};
  refused(s, ring, "given twice");
  s.knobs = {{"sextupole.qf", -0.01, 0.01}};
  s.objective = "polarization";
  refused(s, ring, "objective 'polarization'");
  s.objective = "sct";
  const Ring no_rf = build_ring(load_scenario("", [] {
    auto v = kSmallRing;
    v.push_back("ring.rf.enabled=false");
    return v;
  }()));
  refused(s, no_rf, "no RF");
}

// The objective zero: two families zero two chosen coefficients, the chromatic K and the
// vertical-action K_y (what examples/spin-analysis shows one family cannot do), checked
// by a separate spin-optics evaluation at the optimum; the names are the spin-optics
// table's (the app layer reads them; here the getters by hand).
TEST(SpinOptimize, TwoFamiliesZeroTwoChosenCoefficients) {
  const Scenario sc = load_scenario("", kSmallRing);
  const Ring ring = build_ring(sc);
  std::vector<double> deltas;
  const Particles beam = build_beam(sc, ring, deltas);
  SpinOptimizeSettings s;
  s.knobs = {{"sextupole.qf", -0.1, 0.1}, {"sextupole.qd", -0.1, 0.1}};
  s.objective = "zero";
  auto k = [](const BeamSpinOptics& b) { return b.so.averaged.value[1]; };
  auto ky = [](const BeamSpinOptics& b) { return b.so.action_y.value[1]; };
  s.zero = {{"averaged_in_plane_rate_per_delta_hat2", k}, {"averaged_in_plane_rate_per_jy", ky}};
  const SpinOptimizeResult r = optimize_spin(ring, Frame::cw(), beam, s);
  EXPECT_TRUE(r.converged) << r.stop;
  Ring at = ring;
  at.set_knob("sextupole.qf", r.optimum[0]);
  at.set_knob("sextupole.qd", r.optimum[1]);
  const BeamSpinOptics b = beam_spin_optics(at, Frame::cw(), 3, &beam);
  const double k0 = k(r.at_start()), ky0 = ky(r.at_start());
  std::printf("ZERO qf %.6g qd %.6g: K %.3e (start %.3e), K_y %.3e (start %.3e), %zu evaluations\n", r.optimum[0],
              r.optimum[1], k(b), k0, ky(b), ky0, r.history.size());
  EXPECT_LT(std::abs(k(b)), 1e-4 * std::abs(k0));
  EXPECT_LT(std::abs(ky(b)), 1e-4 * std::abs(ky0));
  EXPECT_GT(std::abs(r.optimum[0] - r.optimum[1]), 1e-4);  // two families apart: one could not
  s.zero.clear();
  EXPECT_THROW(optimize_spin(ring, Frame::cw(), beam, s), InputError);  // zero without coefficients
}
