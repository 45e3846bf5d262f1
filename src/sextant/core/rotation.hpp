#pragma once
#include <array>
#include <cmath>

namespace sextant {
using Vec3 = std::array<double, 3>;

inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Rotates s in place by the rotation vector w (axis w/|w|, angle |w|, right-handed),
/// Rodrigues' formula. The spin is only ever rotated, never added to, so |s| = 1 is
/// kept to round-off. For small angles sin and 1-cos come from their series so that
/// rotations of 1e-12 rad are not lost.
inline void rotate(Vec3& s, const Vec3& w) {
  const double th2 = dot(w, w);
  if (th2 == 0.0) return;
  const double th = std::sqrt(th2);
  double sinc, omc;  // sin(th)/th, (1-cos th)/th^2
  if (th < 1e-4) {
    sinc = 1.0 - th2 / 6.0 * (1.0 - th2 / 20.0);
    omc = 0.5 * (1.0 - th2 / 12.0 * (1.0 - th2 / 30.0));
  } else {
    sinc = std::sin(th) / th;
    const double h = std::sin(0.5 * th) / th;
    omc = 2.0 * h * h;
  }
  const Vec3 wxs = cross(w, s);
  const Vec3 wxwxs = cross(w, wxs);
  for (int i = 0; i < 3; ++i) s[i] += sinc * wxs[i] + omc * wxwxs[i];
}
}  // namespace sextant
