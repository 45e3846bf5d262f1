#pragma once
#include "sextant/fields/uniform_field.hpp"
#include "sextant/physics/kinematics.hpp"

namespace sextant {
/// Quadrupole with an overlapping sextupole in a straight frame, normalised
/// (kq = q g/p0 in 1/m^2, ks = q k_s/p0 in 1/m^3), plus the uniform field:
///   B_x = g y - 2 k_s x y,   B_y = g x - k_s (x^2 - y^2).
struct QuadSextField {
  double kq, ks;
  UniformField u;
  double curvature() const { return 0.0; }
  template <class V>
  SEXTANT_INLINE void eval(const V& x, const V& y, double, FieldValueT<V>& f) const {
    f = FieldValueT<V>{};
    f.bx = kq * y - 2.0 * ks * x * y + u.bx;
    f.by = kq * x - ks * (x * x - y * y) + u.by;
  }
};
}  // namespace sextant
