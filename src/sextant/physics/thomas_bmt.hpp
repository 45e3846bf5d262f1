#pragma once
// The Thomas-BMT equation (with the EDM term) in the rotating curvilinear frame, and the
// spin kicks of thin longitudinal fields; the steppers integrate it with a Magnus
// method (integrators/gauss_legendre.hpp). docs/theory.md, "Spin".
#include "sextant/core/rotation.hpp"
#include "sextant/physics/kinematics.hpp"

namespace sextant {

/// Thomas-BMT spin rotation vector per unit s in the rotating local frame (1/m):
///   w = Omega dt/ds + h y_hat,
///   Omega = -(q/m)[(G + 1/gamma) B - G gamma/(gamma+1) (beta.B) beta - (G + 1/(gamma+1)) beta x E/c]
///           -(q/m)(eta/2)[E/c - gamma/(gamma+1) (beta.E/c) beta + beta x B]      (Jackson's sign)
/// and dt/ds = (1 + h x) eps / (c P_s); the frame turns by -h y_hat per unit s.
template <class V>
SEXTANT_INLINE Vec3T<V> spin_generator(const Kinematics& k, double h, const V& x, const V& px, const V& py,
                                       const V& eps, const V& ps, const FieldValueT<V>& f) {
  // One division for 1/eps, 1/(gamma+1) = b/(eps+b) and 1/P_s.
  const V epb = eps + k.b;
  const V e_epb = eps * epb;
  const V r = 1.0 / (e_epb * ps);
  const V inv_eps = epb * ps * r;
  const V gamma = eps * (1.0 / k.b);
  const Vec3T<V> beta{px * inv_eps, py * inv_eps, ps * inv_eps};
  const Vec3T<V> bf{f.bx, f.by, f.bs};
  const Vec3T<V> ef{f.ex, f.ey, f.es};
  const Vec3T<V> bxe = cross(beta, ef);
  const V bdotb = dot(beta, bf);
  const V inv_gp1 = k.b * eps * ps * r;
  const V c_b = k.G + k.b * inv_eps;
  const V c_bb = k.G * gamma * inv_gp1;
  const V c_e = k.G + inv_gp1;
  Vec3T<V> om;
  for (int i = 0; i < 3; ++i) om[i] = -(c_b * bf[i] - c_bb * bdotb * beta[i] - c_e * bxe[i]);
  if (k.eta != 0.0) {
    const Vec3T<V> bxb = cross(beta, bf);
    const V bdote = dot(beta, ef);
    const V g1 = gamma * inv_gp1;
    for (int i = 0; i < 3; ++i) om[i] -= 0.5 * k.eta * (ef[i] - g1 * bdote * beta[i] + bxb[i]);
  }
  // om is Omega / c times b (since q/(m c) B = (qB/p0) p0/(m c) = b_field / b).
  const V factor = (1.0 + h * x) * eps * (e_epb * r) * (1.0 / k.b);  // (1+hx) eps/(P_s b)
  return {om[0] * factor, om[1] * factor + h, om[2] * factor};
}

/// Spin rotation from a thin longitudinal electric field: a hard deflector edge (the
/// zero-length limit of its fringe, where E_s turns the spin) or a thin RF gap. With
/// q E_s ds = m c^2 d(gamma) and px, py unchanged through the thin region,
///   dtheta = (py, -px, 0) * Integral (G + 1/(gamma+1)) / P_s d(gamma),
///   P_s = sqrt(eps^2 - b^2 - px^2 - py^2), gamma = eps / b,
/// integrated from eps_from to eps_to by 3-point Gauss-Legendre (error ~ d(eps)^7).
/// With an EDM (eta != 0) the field also turns the spin through
/// Omega_EDM = -(q/m)(eta/2)[E/c - gamma/(gamma+1)(beta.E/c) beta], E = E_s s_hat:
///   dtheta_EDM = (eta/2) Integral [px/(eps+b), py/(eps+b), -(eps/P_s - P_s/(eps+b))] d(gamma),
/// the same quadrature (docs/theory.md, "Thin longitudinal fields and the EDM").
template <class V>
SEXTANT_INLINE Vec3T<V> longitudinal_field_spin_kick(const Kinematics& k, const V& px, const V& py, const V& eps_from,
                                                     const V& eps_to) {
  const V mid = 0.5 * (eps_from + eps_to), half = 0.5 * (eps_to - eps_from);
  static constexpr double node = 0.7745966692414833770;  // sqrt(3/5)
  static constexpr double wts[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double nodes[3] = {-node, 0.0, node};
  const V p2 = px * px + py * py;
  V integral = 0.0, edm_t = 0.0, edm_s = 0.0;
  for (int i = 0; i < 3; ++i) {
    const V eps = mid + half * nodes[i];
    const V ps = vsqrt(eps * eps - k.b * k.b - p2);
    const V epb = eps + k.b;
    integral += wts[i] * ((k.G * epb + k.b) / (epb * ps));  // (G + b/(eps+b))/P_s
    if (k.eta != 0.0) {
      edm_t += wts[i] / epb;
      edm_s += wts[i] * (eps / ps - ps / epb);
    }
  }
  const double dgamma = 1.0 / k.b;  // d(gamma) = d(eps)/b; zero when the energy does not change
  integral *= half * dgamma;
  if (k.eta != 0.0) {
    const V e = (0.5 * k.eta * dgamma) * half;
    return {py * integral + px * (e * edm_t), -px * integral + py * (e * edm_t), -(e * edm_s)};
  }
  return {py * integral, -px * integral, V(0.0)};
}

template <class V>
SEXTANT_INLINE void rotate_spin(ParticleStateT<V>& p, const Vec3T<V>& w) {
  Vec3T<V> s{p.sx, p.sy, p.ss};
  rotate(s, w);
  p.sx = s[0];
  p.sy = s[1];
  p.ss = s[2];
}

}  // namespace sextant
