#pragma once
// The orbit's equations of motion in curvilinear coordinates with s as the independent
// variable (exact, non-paraxial Hamiltonian; total energy as the energy coordinate),
// and the exact field-free drift. docs/theory.md, "Orbit".
#include "sextant/core/simd.hpp"
#include "sextant/physics/kinematics.hpp"

namespace sextant {

/// Whether a field type has a longitudinal magnetic field (a solenoid-like B_s): only
/// such fields pay for its force terms.
template <class Field>
inline constexpr bool has_longitudinal_b = requires { Field::longitudinal_b; };

/// Orbit right-hand side from K = -(1+hx) P_s + ptau/beta0 - (1+hx) q A_s/p0:
///   x' = (1+hx) px/P_s, y' = (1+hx) py/P_s, tau' = 1/beta0 - (1+hx) eps/P_s,
///   px' = h P_s + (1+hx)(eps e_x/P_s - b_y), py' = (1+hx)(eps e_y/P_s + b_x),
/// plus, for a field with a longitudinal B (has_longitudinal_b), the Lorentz force of
/// b_s on the kinetic momenta: px' += b_s y', py' -= b_s x'.
/// Returns false (per lane) where P_s^2 <= 0 (the particle turns back: lost). With
/// WithTau = false, dz[4] (tau', which never feeds back) is not computed.
template <bool WithTau = true, class V, class Field>
SEXTANT_INLINE mask_t<V> orbit_rhs(const Field& field, const Kinematics& k, double s, const V* z, const V& ptau, V* dz,
                                   FieldValueT<V>& fv, V& eps, V& ps) {
  field.eval(z[0], z[2], s, fv);
  // Everything from the small quantities d_eps = ptau - u and dps = P_s - 1, so that
  // tau' (a difference of O(1) numbers) keeps full relative precision:
  //   P_s^2 - 1 = d_eps (2/beta0 + d_eps) - px^2 - py^2   (since 1 + b^2 = 1/beta0^2).
  const V d_eps = ptau - fv.u;
  eps = k.inv_beta0 + d_eps;
  const V ps2m1 = d_eps * (2.0 * k.inv_beta0 + d_eps) - z[1] * z[1] - z[3] * z[3];
  const mask_t<V> ok = ps2m1 > -1.0;
  if (!any(ok)) return ok;
  ps = vsqrt(1.0 + ps2m1);
  const double h = field.curvature();
  const V hx = h * z[0];
  const V g = 1.0 + hx;
  const V inv_ps = 1.0 / ps;
  const V g_ps = g * inv_ps;
  dz[0] = g_ps * z[1];
  dz[1] = h * ps + g * (eps * fv.ex * inv_ps - fv.by);
  dz[2] = g_ps * z[3];
  dz[3] = g * (eps * fv.ey * inv_ps + fv.bx);
  if constexpr (has_longitudinal_b<Field>) {
    dz[1] += fv.bs * dz[2];
    dz[3] -= fv.bs * dz[0];
  }
  if constexpr (WithTau) {
    const V dps = ps2m1 / (ps + 1.0);
    dz[4] = (dps * k.inv_beta0 - d_eps - hx * eps) * inv_ps;  // = 1/beta0 - (1+hx) eps/P_s
  }
  return ok;
}

/// Exact field-free straight drift of length L (no paraxial expansion). Returns false
/// (per lane) where the particle has no forward momentum.
template <class V>
SEXTANT_INLINE mask_t<V> exact_drift(const Kinematics& k, double L, ParticleStateT<V>& p) {
  // Same small-quantity form as the field stepper (see orbit_rhs).
  const V d_eps = p.ptau;
  const V ps2m1 = d_eps * (2.0 * k.inv_beta0 + d_eps) - p.px * p.px - p.py * p.py;
  const mask_t<V> ok = ps2m1 > -1.0;
  if (!any(ok)) return ok;
  const V ps = vsqrt(1.0 + ps2m1);
  const V inv_ps = 1.0 / ps;
  p.x += L * p.px * inv_ps;
  p.y += L * p.py * inv_ps;
  p.tau += L * (ps2m1 / (ps + 1.0) * k.inv_beta0 - d_eps) * inv_ps;
  return ok;
}

}  // namespace sextant
