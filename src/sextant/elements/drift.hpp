#pragma once
#include <string>

#include "sextant/elements/track_context.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
/// Field-free straight section.
/// @param length  in m (> 0)
/// With a uniform imperfection field present the drift is integrated by the field
/// stepper (straight frame, uniform B); otherwise it is the exact drift map.
struct Drift {
  std::string name;
  double length = 0.0;
  StepperSettings stepper{3, 1};
  UniformField uniform;  // cached by Ring::prepare
};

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

template <class V>
inline mask_t<V> push(const Drift& d, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  if (d.uniform.zero()) return active && exact_drift(c.kin, d.length, p);
  return integrate(StraightUniformField{d.uniform}, c.kin, 0.0, d.length, d.stepper.stages, d.stepper.steps, p, c.spin,
                   nullptr, active);
}
}  // namespace sextant
