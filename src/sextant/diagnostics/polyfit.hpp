#pragma once
#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <vector>

namespace sextant {
/// Least-squares y = c0 + c1 x + c2 x^2 (x scaled internally for conditioning), with the
/// coefficient of determination R^2. Fewer than 3 points: the lower orders only.
struct Poly2 {
  std::array<double, 3> c{0, 0, 0};
  double r2 = 0;
};
inline Poly2 polyfit(const std::vector<double>& x, const std::vector<double>& y, int degree) {
  Poly2 out;
  const int n = static_cast<int>(x.size());
  degree = std::min(degree, n - 1);
  if (n == 0 || degree < 0) return out;
  double scale = 0;
  for (double v : x) scale = std::max(scale, std::abs(v));
  if (scale == 0) scale = 1;
  Eigen::MatrixXd A(n, degree + 1);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const double u = x[static_cast<std::size_t>(i)] / scale;
    double p = 1;
    for (int j = 0; j <= degree; ++j, p *= u) A(i, j) = p;
    b(i) = y[static_cast<std::size_t>(i)];
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
  double s = 1;
  for (int j = 0; j <= degree; ++j, s *= scale) out.c[static_cast<std::size_t>(j)] = c(j) / s;
  const double mean = b.mean();
  const double ss_tot = (b.array() - mean).square().sum();
  const double ss_res = (A * c - b).squaredNorm();
  out.r2 = ss_tot > 0 ? 1.0 - ss_res / ss_tot : 1.0;
  return out;
}
}  // namespace sextant
