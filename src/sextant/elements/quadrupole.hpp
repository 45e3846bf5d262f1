#pragma once
#include <string>

#include "sextant/elements/track_context.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
/// Thick magnetic quadrupole with an optional overlapping sextupole field (the paper's
/// sextupoles sit inside the quads), exact kinematics:
///   B_x = g y - 2 k_s x y,   B_y = g x - k_s (x^2 - y^2).
/// @param length     in m (> 0)
/// @param gradient   g in T/m; g > 0 focuses a positive particle horizontally
/// @param sextupole  k_s in T/m^2 (the paper's definition of k_s)
struct Quadrupole {
  std::string name;
  double length = 0.0;
  double gradient = 0.0;
  double sextupole = 0.0;
  StepperSettings stepper{3, 1};
  // cached by Ring::prepare: normalised strengths q g/p0 (1/m^2), q k_s/p0 (1/m^3)
  double kq = 0.0, ks = 0.0;
  UniformField uniform;
  NewtonCache newton;
};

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

template <class V>
inline mask_t<V> push(const Quadrupole& q, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  return integrate(QuadSextField{q.kq, q.ks, q.uniform}, c.kin, 0.0, q.length, q.stepper.stages, q.stepper.steps, p,
                   c.spin, &q.newton, active);
}
}  // namespace sextant
