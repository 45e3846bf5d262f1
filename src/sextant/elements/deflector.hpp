#pragma once
#include <cmath>
#include <string>

#include "sextant/elements/bend_field.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
enum class EdgeModel { Hard, Soft };

/// Electrostatic sector deflector (SPEC 1.4), exact potential, curved frame.
/// @param length       arc length on the design orbit, m (> 0)
/// @param radius       design radius R, m (> 0)
/// @param field        E0 on the design orbit in V/m, pointing to the centre for
///                     E0 > 0; NaN (default) means "the field that bends the reference":
///                     E0 = p0 v0/(q R)
/// @param field_index  n in E_r = -E0 (R/r)^n on the mid-plane (1 cylindrical, 2 spherical)
/// @param edge         Hard (default): the zero-length limit of a fringe field. In the
///                     canonical variables used here (total energy as ptau) a hard edge
///                     leaves x, px, y, py, tau, ptau unchanged, while the kinetic energy
///                     steps by -q phi(x, y); its longitudinal field turns the spin by
///                     longitudinal_field_spin_kick(). Soft: a sin^2 ramp of the
///                     potential over `fringe_length` centred on each hard-edge
///                     position (half in the straight outside, half in the bend), so
///                     the field integral equals the hard edge's; the element then
///                     occupies length + fringe_length of the ring (total_length()),
///                     integrated with `fringe_steps` steps per half ramp.
struct Deflector {
  std::string name;
  double length = 0.0;
  double radius = 0.0;
  double field = std::nan("");
  double field_index = 1.0;
  EdgeModel edge = EdgeModel::Hard;
  double fringe_length = 0.0;
  int fringe_steps = 16;
  StepperSettings stepper{3, 1};
  BendField cache;     // by Ring::prepare
  NewtonCache newton;  // by Ring::prepare, for the body steps
  double total_length() const { return edge == EdgeModel::Soft ? length + fringe_length : length; }
};

template <class V>
inline mask_t<V> push(const Deflector& d, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  const BendField& f = d.cache;
  if (d.edge == EdgeModel::Hard) {
    if (c.spin) hard_edge_spin_kick(f, c.kin, p, true);
    active = integrate(f, c.kin, 0.0, d.length, d.stepper.stages, d.stepper.steps, p, c.spin, &d.newton, active);
    if (c.spin) hard_edge_spin_kick(f, c.kin, p, false);
    return active;
  }
  const double l = f.fringe, half = 0.5 * l, L = d.length;
  BendField straight = f;
  straight.frame_h = 0.0;
  const int st = d.stepper.stages;
  active = integrate(straight, c.kin, 0.0, half, st, d.fringe_steps, p, c.spin, nullptr, active);
  active = integrate(f, c.kin, half, l, st, d.fringe_steps, p, c.spin, nullptr, active);
  active = integrate(f, c.kin, l, L, st, d.stepper.steps, p, c.spin, &d.newton, active);
  active = integrate(f, c.kin, L, L + half, st, d.fringe_steps, p, c.spin, nullptr, active);
  return integrate(straight, c.kin, L + half, L + l, st, d.fringe_steps, p, c.spin, nullptr, active);
}
}  // namespace sextant
