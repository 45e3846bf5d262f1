// The counting polarimeter (control/polarimeter.hpp) against its statistics: the scatter
// of the estimated polarization against the binomial error of an asymmetry,
// sigma(P) = sqrt((1 - A^2 P^2) / N) / A for N counts in a pair of counters (for small
// A P the familiar 1/(A sqrt(N)), i.e. a relative error 1/(A P sqrt(N)); e.g. Ohlsen,
// Rep. Prog. Phys. 35 (1972) 717, on the asymmetry of a polarimeter's counts), the
// stated errors covering the truth at their level, the beam's exponential decay by the
// extraction, and the loop's state through a checkpoint.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "sextant/control/control_system.hpp"
#include "sextant/control/polarimeter.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/lattice/ring.hpp"

using namespace sextant;

TEST(CountingPolarimeter, TheScatterOfTheEstimateIsTheBinomialErrorFrom1e3To1e9Events) {
  const double A = 0.6, px = 0.3, py = -0.2;
  std::mt19937_64 g(7);
  constexpr int kDraws = 20000;
  for (double events : {1e3, 1e5, 1e7, 1e9}) {
    double sx = 0, sxx = 0, sy = 0, syy = 0;
    for (int k = 0; k < kDraws; ++k) {
      const PolarizationEstimate e = estimate_polarization(draw_counts(events, px, py, A, g), A);
      sx += e.px, sxx += e.px * e.px, sy += e.py, syy += e.py * e.py;
    }
    const double mx = sx / kDraws, my = sy / kDraws;
    const double rx = std::sqrt(sxx / kDraws - mx * mx), ry = std::sqrt(syy / kDraws - my * my);
    // Each pair of counters sees half the events.
    const double want_x = std::sqrt((1 - A * A * px * px) / (0.5 * events)) / A;
    const double want_y = std::sqrt((1 - A * A * py * py) / (0.5 * events)) / A;
    // 2 %: the scatter of an rms over 20000 draws is 0.5 %.
    EXPECT_NEAR(rx / want_x, 1.0, 0.02) << events;
    EXPECT_NEAR(ry / want_y, 1.0, 0.02) << events;
    // Unbiased to the mean's own scatter (4 sigma) and the ratio's O(1/N) bias.
    EXPECT_NEAR(mx, px, 4 * want_x / std::sqrt(kDraws) + 2.0 / events) << events;
    EXPECT_NEAR(my, py, 4 * want_y / std::sqrt(kDraws) + 2.0 / events) << events;
  }
}

TEST(CountingPolarimeter, TheStatedErrorsCoverTheTruthAtTheirLevel) {
  const double A = 0.55, px = -0.4, py = 0.1;
  std::mt19937_64 g(11);
  constexpr int kDraws = 20000;
  for (double events : {400.0, 1e6}) {
    int in_x = 0, in_y = 0, in2_x = 0;
    for (int k = 0; k < kDraws; ++k) {
      const PolarizationEstimate e = estimate_polarization(draw_counts(events, px, py, A, g), A);
      in_x += std::abs(e.px - px) <= e.px_error;
      in2_x += std::abs(e.px - px) <= 2 * e.px_error;
      in_y += std::abs(e.py - py) <= e.py_error;
      // The asymmetry's error is the estimate's times A.
      EXPECT_DOUBLE_EQ(e.asym_x_error, A * e.px_error);
    }
    // One and two sigma of a Gaussian, to 4 binomial sigma of the fraction (0.013, 0.0063).
    EXPECT_NEAR(in_x / double(kDraws), 0.6827, 0.013) << events;
    EXPECT_NEAR(in_y / double(kDraws), 0.6827, 0.013) << events;
    EXPECT_NEAR(in2_x / double(kDraws), 0.9545, 0.0063) << events;
  }
}

TEST(CountingPolarimeter, ACounterPairWithoutCountsIsNotAMeasurement) {
  const PolarizationEstimate e = estimate_polarization(PolarimeterCounts{3, 1, 0, 0}, 0.6);
  EXPECT_TRUE(std::isnan(e.px) && std::isnan(e.px_error) && std::isnan(e.asym_x));
  EXPECT_DOUBLE_EQ(e.asym_y, 0.5);
  EXPECT_DOUBLE_EQ(e.py, 0.5 / 0.6);
  EXPECT_DOUBLE_EQ(e.asym_y_error, std::sqrt(0.75 / 4));
}

namespace {
Ring paper_ring() { return make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{}); }
PolarimeterSettings counting(double lifetime) {
  PolarimeterSettings p;
  p.turns_per_period = 26;
  p.cumulative = false;
  p.counting = true;
  p.intensity = 1e10;
  p.lifetime = lifetime;
  p.efficiency = 0.01;
  p.analysing_power = 0.6;
  return p;
}
// A fixed beam polarization for `periods` periods.
void feed(ControlSystem& cs, Ring& ring, int64_t& turn, int64_t periods, const double s[3]) {
  for (int64_t k = 0; k < periods * cs.polarimeter().turns_per_period; ++k) {
    ++turn;
    cs.on_turn(turn, turn * ring.revolution_period(), s, ring);
  }
}
// A control system's checkpoint, and a second one restored from it as a resume builds it
// (from the scenario, on a ring of its own): both run 20 more periods to the same bits.
void expect_the_same_after_a_checkpoint(ControlSystem& a, Ring& ring, int64_t turn, const PolarimeterSettings& p,
                                        const double s[3]) {
  Writer w;
  {
    Archive ar(w);
    a.transfer(ar);
  }
  Ring ring_b = paper_ring();
  ControlSystem b(ring_b, p, {}, {});
  Reader r(w.data());
  {
    Archive ar(r);
    b.transfer(ar);
  }
  EXPECT_TRUE(r.done());
  int64_t turn_b = turn;
  feed(a, ring, turn, 20, s);
  feed(b, ring_b, turn_b, 20, s);
  ASSERT_EQ(a.samples().size(), b.samples().size());
  for (std::size_t k = 0; k < a.samples().size(); ++k) {
    EXPECT_EQ(a.samples()[k].counts.up, b.samples()[k].counts.up) << k;
    EXPECT_EQ(a.samples()[k].measured, b.samples()[k].measured) << k;
    // (NaN where a period's window had no up or down counts: the same then too.)
    const double ea = a.samples()[k].estimate.px_error, eb = b.samples()[k].estimate.px_error;
    EXPECT_TRUE(std::isnan(ea) ? std::isnan(eb) : ea == eb) << k;
  }
}
}  // namespace

TEST(CountingPolarimeter, TheBeamAndTheCountsDecayAsTheExtractionSays) {
  Ring ring = paper_ring();
  // A lifetime of 100 periods, to see the decay over 300.
  const double period = 26 * ring.revolution_period(), lifetime = 100 * period;
  ControlSystem cs(ring, counting(lifetime), {}, {});
  const double s[3] = {0.2, 0.05, 0.97};
  int64_t turn = 0;
  feed(cs, ring, turn, 300, s);
  ASSERT_EQ(cs.samples().size(), 300u);
  // The intensity at each period's end, and the events of each third against the model:
  // I0 (exp(-t0/T) - exp(-t1/T)) efficiency, Poisson within 4 sigma.
  double events[3] = {0, 0, 0};
  for (std::size_t k = 0; k < 300; ++k) {
    const ControlSample& x = cs.samples()[k];
    EXPECT_NEAR(x.intensity, 1e10 * std::exp(-x.time / lifetime), 1e-12 * 1e10) << k;
    events[k / 100] += x.counts.total();
  }
  for (int third = 0; third < 3; ++third) {
    const double t0 = third * 100 * period, t1 = (third + 1) * 100 * period;
    const double want = 1e10 * (std::exp(-t0 / lifetime) - std::exp(-t1 / lifetime)) * 0.01;
    EXPECT_NEAR(events[third], want, 4 * std::sqrt(want)) << third;
  }
  // So the measurement's error grows as the beam is used up: e^(1/2) per lifetime.
  const double e_first = cs.samples()[10].estimate.px_error, e_last = cs.samples()[210].estimate.px_error;
  EXPECT_NEAR(e_last / e_first, std::exp(1.0), 0.1 * std::exp(1.0));
}

TEST(CountingPolarimeter, TheWindowCountsGiveWhatTheLoopReadsAndACheckpointKeepsThem) {
  for (bool cumulative : {false, true}) {
    Ring ring = paper_ring();
    PolarimeterSettings p = counting(1000.0);
    p.cumulative = cumulative;
    ControlSystem a(ring, p, {}, {});
    const double s[3] = {-0.1, 0.0, 0.99};
    int64_t turn = 0;
    feed(a, ring, turn, 40, s);
    PolarimeterCounts sum;
    for (const auto& x : a.samples()) sum += x.counts;
    const ControlSample& last = a.samples().back();
    const PolarizationEstimate want = estimate_polarization(cumulative ? sum : last.counts, 0.6);
    EXPECT_EQ(last.measured, want.px);
    EXPECT_EQ(last.estimate.px_error, want.px_error);
    EXPECT_EQ(last.noise, last.measured - last.window_sx);
    // Through a checkpoint: the same draws and sums after it.
    expect_the_same_after_a_checkpoint(a, ring, turn, p, s);
  }
}

TEST(CountingPolarimeter, AnUpdateErrorMakesTheLoopWaitForItsCountsAndHoldTheKnobMeanwhile) {
  Ring ring = paper_ring();
  PolarimeterSettings p = counting(1000.0);
  // About 200 counts in the down-up pair per period: sigma(<s_x>) = 0.118 per period, so
  // an error of 0.03 needs about 16 periods' counts.
  p.efficiency = 400 * 1000.0 / (1e10 * 26 * ring.revolution_period());
  p.update_error = 0.03;
  FamilySettings f;
  f.pid.kp = 0.01;
  f.pid.kd = 0;
  f.pid.ki = 5.0;  // the integral term sees the interval
  ControlSystem cs(ring, p, {f}, {});
  const double s[3] = {0.01, 0.0, 0.99};
  int64_t turn = 0;
  feed(cs, ring, turn, 200, s);
  const double period = 26 * ring.revolution_period();
  int updates = 0;
  double e_tot = 0, last_set = 0.0;  // k_s at injection
  PolarimeterCounts since;
  for (const ControlSample& x : cs.samples()) {
    since += x.counts;
    const PolarizationEstimate e = estimate_polarization(since, p.analysing_power);
    EXPECT_EQ(x.estimate.px_error, e.px_error);
    EXPECT_EQ(x.updated, e.px_error <= 0.03);
    if (x.updated) {
      ++updates;
      EXPECT_GT(x.update_periods, 8);  // (0.118 / 0.03)^2 = 15.5 periods, give or take the counts
      EXPECT_EQ(x.measured, e.px);
      // The PID's integral over the interval since its last update.
      e_tot += (0.0 - e.px) * period * x.update_periods;
      EXPECT_NEAR(x.family[0].i, 5.0 * e_tot, 1e-15);
      last_set = x.family[0].set;
      since = {};
    } else {
      EXPECT_EQ(x.family[0].set, last_set);  // held
    }
  }
  EXPECT_GE(updates, 8);
  EXPECT_LE(updates, 20);
  // Through a checkpoint in the middle of an interval: the counts since the last update,
  // the held set value and the draws continue to the same bits.
  feed(cs, ring, turn, 7, s);
  Writer w;
  {
    Archive ar(w);
    cs.transfer(ar);
  }
  Ring ring_b = paper_ring();  // rebuilt from the scenario, as a resume does; its knob from the checkpoint
  ControlSystem b(ring_b, p, {f}, {});
  Reader r(w.data());
  {
    Archive ar(r);
    b.transfer(ar);
  }
  ring_b.set_knob("sextupole.strength", ring.knob("sextupole.strength"));
  int64_t turn_b = turn;
  feed(cs, ring, turn, 60, s);
  feed(b, ring_b, turn_b, 60, s);
  ASSERT_EQ(cs.samples().size(), b.samples().size());
  for (std::size_t k = 0; k < cs.samples().size(); ++k) {
    EXPECT_EQ(cs.samples()[k].updated, b.samples()[k].updated) << k;
    EXPECT_EQ(cs.samples()[k].family[0].set, b.samples()[k].family[0].set) << k;
  }
}

// An A(theta) table over the counters' acceptance (polarimeter.hpp: analyser_bins). Its
// bins against the integrals done by hand: with A linear in theta and a constant cross
// section, the events over [a, b] go as int sin = cos a - cos b and the mean A as
// int (a0 + a1 t) sin t dt / int sin t dt, int t sin t dt = sin t - t cos t.
TEST(CountingPolarimeter, AnATableIsIntegratedOverTheAcceptance) {
  constexpr double deg = M_PI / 180.0;
  // A = 0.1 + 0.04 theta/deg from 5 to 20 degrees, 3 intervals; acceptance 7 to 18.
  const std::vector<std::vector<double>> table = {{5, 0.3, 2.0}, {10, 0.5, 2.0}, {15, 0.7, 2.0}, {20, 0.9, 2.0}};
  const std::vector<AnalyserBin> bins = analyser_bins(table, 7.0, 18.0, "t");
  ASSERT_EQ(bins.size(), 3u);
  const auto events = [&](double a, double b) { return std::cos(a * deg) - std::cos(b * deg); };
  const auto mean_a = [&](double a, double b) {
    const auto f = [&](double t) { return std::sin(t) - t * std::cos(t); };
    // A(theta) = 0.1 + 0.04 theta / deg = 0.1 + (0.04 / deg) t with t in radians.
    return 0.1 + 0.04 / deg * (f(b * deg) - f(a * deg)) / events(a, b);
  };
  const double edges[4] = {7, 10, 15, 18}, total = events(7, 18);
  double share = 0.0;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(bins[k].share, events(edges[k], edges[k + 1]) / total, 1e-13) << k;
    EXPECT_NEAR(bins[k].analysing_power, mean_a(edges[k], edges[k + 1]), 1e-13) << k;
    share += bins[k].share;
  }
  EXPECT_NEAR(share, 1.0, 1e-15);
  // A cross section linear in theta weights the events by it: sigma = theta over one
  // interval, A constant: the share is all of it, A the constant.
  const std::vector<AnalyserBin> one = analyser_bins({{0, 0.4, 0.0}, {30, 0.4, 30.0}}, 0.0, 30.0, "t");
  ASSERT_EQ(one.size(), 1u);
  EXPECT_DOUBLE_EQ(one[0].share, 1.0);
  EXPECT_NEAR(one[0].analysing_power, 0.4, 1e-15);
}

TEST(CountingPolarimeter, ATableThatIsNotOneIsRefusedByName) {
  const auto refused = [](const std::vector<std::vector<double>>& t, double lo, double hi, const std::string& want) {
    try {
      analyser_bins(t, lo, hi, "control.polarimeter.analysing_power_table");
      ADD_FAILURE() << "accepted; wanted: " << want;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("control.polarimeter.analysing_power_table"), std::string::npos);
    }
  };
  refused({{5, 0.3, 1}}, 5, 5, "two rows or more");
  refused({{5, 0.3}, {10, 0.5, 1}}, 5, 10, "row 1 has 2 numbers");
  refused({{5, 0.3, 1}, {5, 0.5, 1}}, 5, 5, "row 2: theta must rise");
  refused({{5, 0.3, 1}, {10, 1.5, 1}}, 5, 10, "row 2: an analysing power lies in [-1, 1]");
  refused({{5, 0.3, 1}, {10, 0.5, -1}}, 5, 10, "row 2: a cross section cannot be negative");
  refused({{-1, 0.3, 1}, {10, 0.5, 1}}, 0, 10, "row 1: theta must be in [0, 180)");
  refused({{5, 0.3, 1}, {10, 0.5, 1}}, 4, 10, "the acceptance 4 to 10 degrees must be a range inside the table's 5 to 10");
  refused({{5, 0.3, 1}, {10, 0.5, 1}}, 8, 8, "must be a range inside");
  refused({{5, 0.3, 0}, {10, 0.5, 0}}, 5, 10, "the cross section is zero over the acceptance");
}

// The binned estimate, P = sum A_b (d_b - u_b) / sum A_b^2 n_b: its scatter is the figure
// of merit's error, sqrt(sum A_b^2 n_b (1 - A_b^2 P^2)) / sum A_b^2 n_b (the least-squares
// combination of independent binomial asymmetries: for small A P, 1/sqrt(sum A_b^2 n_b)),
// its stated errors cover the truth at their level, and it beats the summed counts'
// asymmetry over <A> by sqrt(<A^2>)/<A> where A varies over the acceptance.
TEST(CountingPolarimeter, BinnedCountsGiveTheFigureOfMeritsErrorFrom1e3To1e9Events) {
  // Two bins of equal share, A = 0.15 and 0.6: <A> = 0.375, sqrt(<A^2>) = 0.4373.
  const std::vector<AnalyserBin> bins = {{0.5, 0.15}, {0.5, 0.6}};
  const double px = 0.3, py = -0.2;
  std::mt19937_64 g(5);
  constexpr int kDraws = 20000;
  for (double events : {1e3, 1e5, 1e7, 1e9}) {
    double sx = 0, sxx = 0, sy = 0, syy = 0, snaive = 0, snaive2 = 0;
    int in_x = 0;
    for (int k = 0; k < kDraws; ++k) {
      const std::vector<PolarimeterCounts> c = draw_counts(events, px, py, bins, g);
      const PolarizationEstimate e = estimate_polarization(c, bins);
      sx += e.px, sxx += e.px * e.px, sy += e.py, syy += e.py * e.py;
      in_x += std::abs(e.px - px) <= e.px_error;
      const double naive = e.asym_x / 0.375;
      snaive += naive, snaive2 += naive * naive;
    }
    const double mx = sx / kDraws, my = sy / kDraws, mn = snaive / kDraws;
    const double rx = std::sqrt(sxx / kDraws - mx * mx), ry = std::sqrt(syy / kDraws - my * my);
    const double rn = std::sqrt(snaive2 / kDraws - mn * mn);
    // Each pair sees half the events, each bin half of those.
    const auto want = [&](double p) {
      double v = 0, w = 0;
      for (const AnalyserBin& b : bins) {
        const double n = 0.5 * events * b.share, a2 = b.analysing_power * b.analysing_power;
        v += a2 * n * (1 - a2 * p * p);
        w += a2 * n;
      }
      return std::sqrt(v) / w;
    };
    EXPECT_NEAR(rx / want(px), 1.0, 0.02) << events;  // 2 %: an rms over 20000 draws scatters 0.5 %
    EXPECT_NEAR(ry / want(py), 1.0, 0.02) << events;
    EXPECT_NEAR(mx, px, 4 * want(px) / std::sqrt(kDraws) + 2.0 / events) << events;
    EXPECT_NEAR(my, py, 4 * want(py) / std::sqrt(kDraws) + 2.0 / events) << events;
    EXPECT_NEAR(in_x / double(kDraws), 0.6827, 0.013) << events;
    // The summed counts' asymmetry over <A> is unbiased too, with a larger scatter: its
    // binomial error over <A>, sqrt((1 - <A>^2 P^2) / n) / <A>: 1.18 times the above here
    // (sqrt(<A^2>) / <A> = 1.17 for small A P).
    const double naive_want = std::sqrt((1 - 0.375 * 0.375 * px * px) / (0.5 * events)) / 0.375;
    EXPECT_NEAR(rn / naive_want, 1.0, 0.02) << events;
    EXPECT_NEAR(rn / rx, naive_want / want(px), 0.02 * naive_want / want(px)) << events;
    EXPECT_GT(naive_want / want(px), 1.17) << events;
  }
}

TEST(CountingPolarimeter, ATableRunsTheLoopAndACheckpointKeepsItsBinsCounts) {
  Ring ring = paper_ring();
  for (bool cumulative : {false, true}) {
    PolarimeterSettings p = counting(1000.0);
    p.cumulative = cumulative;
    p.intensity = 1e13;  // 1e4 counted events per period
    p.analyser = analyser_bins({{5, 0.2, 3.0}, {10, 0.6, 2.0}, {15, 0.5, 1.0}}, 5, 15, "t");
    ControlSystem a(ring, p, {}, {});
    const double s[3] = {-0.1, 0.0, 0.99};
    int64_t turn = 0;
    feed(a, ring, turn, 40, s);
    // The recorded counts are the bins' sums; the figure of merit is sqrt(<A^2>).
    double a2 = 0;
    for (const AnalyserBin& b : p.analyser) a2 += b.share * b.analysing_power * b.analysing_power;
    EXPECT_DOUBLE_EQ(p.figure_of_merit(), std::sqrt(a2));
    const ControlSample& last = a.samples().back();
    EXPECT_TRUE(std::isfinite(last.measured));
    EXPECT_EQ(last.noise, last.measured - last.window_sx);
    // About 5000 counts per pair and period: the stated error 1/(sqrt(<A^2>) sqrt(n)) to
    // the counts' Poisson scatter (1.4 % in one period) and 1 - A^2 P^2 (0.2 %).
    const double per_period = 0.5 * 0.01 * 1e13 * extracted_fraction(0, a.period(), 1000.0);
    const double n = (cumulative ? 40.0 : 1.0) * per_period;
    EXPECT_NEAR(last.estimate.px_error * std::sqrt(a2 * n), 1.0, 0.06) << cumulative;
    expect_the_same_after_a_checkpoint(a, ring, turn, p, s);
    // A checkpoint of another table's bins is refused.
    Writer w;
    {
      Archive ar(w);
      a.transfer(ar);
    }
    PolarimeterSettings q = p;
    q.analyser.pop_back();
    Ring ring_c = paper_ring();
    ControlSystem c(ring_c, q, {}, {});
    Reader r2(w.data());
    Archive ar2(r2);
    EXPECT_THROW(c.transfer(ar2), InputError);
  }
}
