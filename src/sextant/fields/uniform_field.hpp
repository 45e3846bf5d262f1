#pragma once
#include "sextant/physics/kinematics.hpp"

namespace sextant {
/// Uniform magnetic field over the ring (the paper's stray vertical field B_V and an
/// optional radial one), normalised q B/p0 in 1/m; every element adds it.
struct UniformField {
  double bx = 0.0, by = 0.0;
  bool zero() const { return bx == 0.0 && by == 0.0; }
};

/// The uniform field alone in a straight frame (a drift with stray fields).
struct StraightUniformField {
  UniformField u;
  double curvature() const { return 0.0; }
  template <class V>
  void eval(const V&, const V&, double, FieldValueT<V>& f) const {
    f = FieldValueT<V>{};
    f.bx = u.bx;
    f.by = u.by;
  }
};

/// The uniform field plus a longitudinal magnetic field b_s = q B_s/p0 (1/m) in a
/// straight frame: a drift with a solenoid-like stray field (the longitudinal-field
/// imperfection). B_s uniform over the element, no fringe (its end fields, of order
/// B_s r/2, are left out: docs/theory.md, "Field errors").
/// Optionally at a constant potential u0 = q phi/(p0 c) (a drift held at a potential:
/// no field inside, the kinetic energy lowered by u0).
struct StraightSolenoidField {
  static constexpr bool longitudinal_b = true;
  UniformField u;
  double bs = 0.0;
  double u0 = 0.0;
  double curvature() const { return 0.0; }
  template <class V>
  void eval(const V&, const V&, double, FieldValueT<V>& f) const {
    f = FieldValueT<V>{};
    f.u = u0;
    f.bx = u.bx;
    f.by = u.by;
    f.bs = bs;
  }
};
}  // namespace sextant
