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
}  // namespace sextant
