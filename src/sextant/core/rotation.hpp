#pragma once
#include <array>
#include <cmath>

#include "sextant/core/simd.hpp"

namespace sextant {
template <class V>
using Vec3T = std::array<V, 3>;
using Vec3 = Vec3T<double>;

template <class V>
SEXTANT_INLINE Vec3T<V> cross(const Vec3T<V>& a, const Vec3T<V>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
template <class V>
SEXTANT_INLINE V dot(const Vec3T<V>& a, const Vec3T<V>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/// Rotates s in place by the rotation vector w (axis w/|w|, angle |w|, right-handed),
/// Rodrigues' formula. The spin is only ever rotated, never added to, so |s| = 1 is
/// kept to round-off. Up to 0.1 rad, sin(th)/th and (1 - cos th)/th^2 come from their
/// Taylor series in th^2 (truncated below 1e-18 relative), so that rotations of 1e-12 rad
/// are not lost and the lanes need no branch; larger angles use std::sin.
template <class V>
SEXTANT_INLINE void rotate(Vec3T<V>& s, const Vec3T<V>& w) {
  const V t = dot(w, w);
  V sinc =
      1.0 - t * (1.0 / 6.0 - t * (1.0 / 120.0 - t * (1.0 / 5040.0 - t * (1.0 / 362880.0 - t * (1.0 / 39916800.0)))));
  V omc = 0.5 -
          t * (1.0 / 24.0 - t * (1.0 / 720.0 - t * (1.0 / 40320.0 - t * (1.0 / 3628800.0 - t * (1.0 / 479001600.0)))));
  const auto large = t >= 0.01;
  if (any(large)) {
    sinc = apply_where(large, t, sinc, [](double t2) {
      const double th = std::sqrt(t2);
      return std::sin(th) / th;
    });
    omc = apply_where(large, t, omc, [](double t2) {
      const double th = std::sqrt(t2);
      const double h = std::sin(0.5 * th) / th;
      return 2.0 * h * h;
    });
  }
  const Vec3T<V> wxs = cross(w, s);
  const Vec3T<V> wxwxs = cross(w, wxs);
  for (int i = 0; i < 3; ++i) s[i] += sinc * wxs[i] + omc * wxwxs[i];
}
}  // namespace sextant
