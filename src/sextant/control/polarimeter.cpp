#include "sextant/control/polarimeter.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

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

double extracted_fraction(double t0, double t1, double lifetime) {
  // exp(-t0/T) (1 - exp(-(t1 - t0)/T)), with expm1 for periods short against the lifetime.
  return -std::exp(-t0 / lifetime) * std::expm1(-(t1 - t0) / lifetime);
}
}  // namespace sextant
