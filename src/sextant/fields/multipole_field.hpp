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

/// The same magnet misaligned: its centre at (dx, dy) and rolled by `roll` about s
/// (right-handed: from +x towards +y), a rigid motion of its field pattern,
///   B(r) = R(roll) B_ideal(R(-roll) (r - d)),
/// plus the uniform field (which does not move with the magnet).
struct MisalignedQuadSextField {
  double kq, ks;
  UniformField u;
  double dx, dy, c, s;  // offset (m), cos and sin of the roll
  double curvature() const { return 0.0; }
  template <class V>
  SEXTANT_INLINE void eval(const V& x, const V& y, double, FieldValueT<V>& f) const {
    f = FieldValueT<V>{};
    const V x0 = x - dx, y0 = y - dy;
    const V xe = c * x0 + s * y0, ye = c * y0 - s * x0;
    const V bxe = kq * ye - 2.0 * ks * xe * ye;
    const V bye = kq * xe - ks * (xe * xe - ye * ye);
    f.bx = c * bxe - s * bye + u.bx;
    f.by = s * bxe + c * bye + u.by;
  }
};
}  // namespace sextant
