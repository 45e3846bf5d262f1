#pragma once
#include <cmath>
#include <string>

#include "sextant/elements/bend_field.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
/// Magnetic sector dipole with a uniform vertical field, hard edges (no edge focusing:
/// a sector magnet), curved frame.
/// @param length  arc length, m (> 0)
/// @param radius  design radius, m (> 0)
/// @param field   B_y in T; NaN (default) means the field that bends the reference,
///                B = p0/(q R)
/// @param electric_field  optional radial E0 (V/m) superposed (a Wien-filter-like bend);
///                cylindrical potential
struct SectorDipole {
  std::string name;
  double length = 0.0;
  double radius = 0.0;
  double field = std::nan("");
  double electric_field = 0.0;
  StepperSettings stepper{3, 2};
  BendField cache;
  NewtonCache newton;
};

template <class V>
inline mask_t<V> push(const SectorDipole& d, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  const BendField& f = d.cache;
  const bool has_e = f.kind != BendField::None;
  if (has_e && c.spin) hard_edge_spin_kick(f, c.kin, p, true);
  active = integrate(f, c.kin, 0.0, d.length, d.stepper.stages, d.stepper.steps, p, c.spin, &d.newton, active);
  if (has_e && c.spin) hard_edge_spin_kick(f, c.kin, p, false);
  return active;
}
}  // namespace sextant
