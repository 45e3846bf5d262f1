#pragma once
#include <cmath>

namespace sextant {
/// Streaming least-squares line y = a + b t (Welford's updates, so long runs with
/// millions of samples keep full precision).
struct OnlineLinearFit {
  double n = 0, mean_t = 0, mean_y = 0, ctt = 0, cty = 0, cyy = 0;
  void add(double t, double y) {
    n += 1.0;
    const double dt = t - mean_t, dy = y - mean_y;
    mean_t += dt / n;
    mean_y += dy / n;
    ctt += dt * (t - mean_t);
    cty += dt * (y - mean_y);
    cyy += dy * (y - mean_y);
  }
  double slope() const { return ctt > 0 ? cty / ctt : 0.0; }
  double intercept() const { return mean_y - slope() * mean_t; }
  /// Standard error of the slope from the scatter of the residuals.
  double slope_error() const {
    if (n < 3 || ctt <= 0) return 0.0;
    const double ssr = std::max(0.0, cyy - cty * cty / ctt);
    return std::sqrt(ssr / (n - 2.0) / ctt);
  }
};
}  // namespace sextant
