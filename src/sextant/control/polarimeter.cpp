#include "sextant/control/polarimeter.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "sextant/core/error.hpp"

namespace sextant {

namespace {
double poisson(double mean, std::mt19937_64& g) {
  if (!(mean > 0.0)) return 0.0;
  std::poisson_distribution<int64_t> p(mean);
  return static_cast<double>(p(g));
}
// (a - b)/(a + b), its binomial error, and the estimate and error over A.
void pair(double a, double b, double A, double& asym, double& asym_error, double& p, double& p_error) {
  const double n = a + b;
  if (!(n > 0.0)) {
    asym = asym_error = p = p_error = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  asym = (a - b) / n;
  asym_error = std::sqrt(std::max(0.0, 1.0 - asym * asym) / n);
  p = asym / A;
  p_error = asym_error / A;
}
}  // namespace

PolarimeterCounts draw_counts(double events, double px, double py, double A, std::mt19937_64& g) {
  const double q = 0.25 * events;
  PolarimeterCounts c;
  c.left = poisson(q * (1.0 + A * py), g);
  c.right = poisson(q * (1.0 - A * py), g);
  c.up = poisson(q * (1.0 - A * px), g);
  c.down = poisson(q * (1.0 + A * px), g);
  return c;
}

PolarizationEstimate estimate_polarization(const PolarimeterCounts& c, double A) {
  PolarizationEstimate e;
  pair(c.down, c.up, A, e.asym_x, e.asym_x_error, e.px, e.px_error);
  pair(c.left, c.right, A, e.asym_y, e.asym_y_error, e.py, e.py_error);
  return e;
}

std::vector<AnalyserBin> analyser_bins(const std::vector<std::vector<double>>& table, double theta_min,
                                       double theta_max, const std::string& where) {
  const auto fail = [&where](const std::string& why) { throw InputError(where + ": " + why); };
  if (table.size() < 2) fail("an A(theta) table needs two rows or more (theta in degrees, A, dsigma/dOmega)");
  for (std::size_t k = 0; k < table.size(); ++k) {
    const std::vector<double>& r = table[k];
    const std::string row = "row " + std::to_string(k + 1);
    if (r.size() != 3) fail(row + " has " + std::to_string(r.size()) + " numbers; each row is theta (deg), A, dsigma/dOmega");
    if (!(r[0] >= 0.0 && r[0] < 180.0)) fail(row + ": theta must be in [0, 180) degrees");
    if (k > 0 && !(r[0] > table[k - 1][0])) fail(row + ": theta must rise from row to row");
    if (!(std::abs(r[1]) <= 1.0)) fail(row + ": an analysing power lies in [-1, 1]");
    if (!(r[2] >= 0.0)) fail(row + ": a cross section cannot be negative");
  }
  if (!(theta_min < theta_max) || theta_min < table.front()[0] || theta_max > table.back()[0]) {
    char b[200];
    std::snprintf(b, sizeof b, "the acceptance %g to %g degrees must be a range inside the table's %g to %g", theta_min,
                  theta_max, table.front()[0], table.back()[0]);
    fail(b);
  }
  // 8-point Gauss-Legendre nodes and weights on [-1, 1].
  static constexpr double x[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267, 0.9602898564975363};
  static constexpr double w[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745, 0.1012285362903763};
  constexpr double deg = 3.14159265358979323846 / 180.0;
  std::vector<AnalyserBin> bins;
  double total = 0.0;
  for (std::size_t k = 0; k + 1 < table.size(); ++k) {
    const double t0 = table[k][0], t1 = table[k + 1][0];
    const double a = std::max(t0, theta_min), b = std::min(t1, theta_max);
    if (!(a < b)) continue;
    double n = 0.0, na = 0.0;
    for (int j = 0; j < 8; ++j) {
      const double t = 0.5 * (a + b) + 0.5 * (b - a) * (j < 4 ? -x[3 - j] : x[j - 4]);
      const double f = (t - t0) / (t1 - t0);
      const double A = table[k][1] + f * (table[k + 1][1] - table[k][1]);
      const double sigma = table[k][2] + f * (table[k + 1][2] - table[k][2]);
      const double dn = w[j < 4 ? 3 - j : j - 4] * sigma * std::sin(t * deg);
      n += dn;
      na += dn * A;
    }
    n *= 0.5 * (b - a);
    na *= 0.5 * (b - a);
    bins.push_back({n, n > 0.0 ? na / n : 0.0});
    total += n;
  }
  if (!(total > 0.0)) fail("the cross section is zero over the acceptance: no events to count");
  for (AnalyserBin& b : bins) b.share /= total;
  return bins;
}

std::vector<PolarimeterCounts> draw_counts(double events, double px, double py, const std::vector<AnalyserBin>& bins,
                                           std::mt19937_64& g) {
  std::vector<PolarimeterCounts> c;
  c.reserve(bins.size());
  for (const AnalyserBin& b : bins) c.push_back(draw_counts(events * b.share, px, py, b.analysing_power, g));
  return c;
}

PolarimeterCounts total_counts(const std::vector<PolarimeterCounts>& bins) {
  PolarimeterCounts t;
  for (const PolarimeterCounts& c : bins) t += c;
  return t;
}

namespace {
// The least-squares P of a pair over the bins and its error (NaN without weight).
void weighted_pair(const std::vector<PolarimeterCounts>& bins, const std::vector<AnalyserBin>& analyser,
                   double PolarimeterCounts::*a, double PolarimeterCounts::*b, double& p, double& p_error) {
  double num = 0.0, den = 0.0;
  for (std::size_t k = 0; k < bins.size(); ++k) {
    const double A = analyser[k].analysing_power;
    num += A * (bins[k].*a - bins[k].*b);
    den += A * A * (bins[k].*a + bins[k].*b);
  }
  if (!(den > 0.0)) {
    p = p_error = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  p = num / den;
  double var = 0.0;
  for (std::size_t k = 0; k < bins.size(); ++k) {
    const double A = analyser[k].analysing_power;
    var += A * A * (bins[k].*a + bins[k].*b) * std::max(0.0, 1.0 - A * A * p * p);
  }
  p_error = std::sqrt(var) / den;
}
}  // namespace

PolarizationEstimate estimate_polarization(const std::vector<PolarimeterCounts>& bins,
                                           const std::vector<AnalyserBin>& analyser) {
  if (bins.size() != analyser.size()) throw std::logic_error("estimate_polarization: one count per analyser bin");
  const PolarimeterCounts t = total_counts(bins);
  PolarizationEstimate e;
  double unused_p, unused_error;
  pair(t.down, t.up, 1.0, e.asym_x, e.asym_x_error, unused_p, unused_error);
  pair(t.left, t.right, 1.0, e.asym_y, e.asym_y_error, unused_p, unused_error);
  weighted_pair(bins, analyser, &PolarimeterCounts::down, &PolarimeterCounts::up, e.px, e.px_error);
  weighted_pair(bins, analyser, &PolarimeterCounts::left, &PolarimeterCounts::right, e.py, e.py_error);
  return e;
}

double extracted_fraction(double t0, double t1, double lifetime) {
  // exp(-t0/T) (1 - exp(-(t1 - t0)/T)), with expm1 for periods short against the lifetime.
  return -std::exp(-t0 / lifetime) * std::expm1(-(t1 - t0) / lifetime);
}
}  // namespace sextant
