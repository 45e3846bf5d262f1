#pragma once
#include <cmath>

#include "sextant/core/particles.hpp"
#include "sextant/core/reference.hpp"
#include "sextant/core/rotation.hpp"

namespace sextant {

/// Per-ring constants the steppers need, computed once from the reference.
struct Kinematics {
  double inv_beta0 = 1.0;  // 1/beta0
  double b = 1.0;          // m c / p0 = 1/(beta0 gamma0)
  double G = 0.0;          // anomaly
  double eta = 0.0;        // EDM coefficient
  static Kinematics from(const Reference& r) {
    Kinematics k;
    k.inv_beta0 = 1.0 / r.beta0;
    k.b = 1.0 / r.beta_gamma();
    k.G = r.species.anomaly;
    k.eta = r.species.edm_eta;
    return k;
  }
};

/// Fields at a point, normalised: u = q phi/(p0 c) (dimensionless), e = q E/(p0 c) and
/// b = q B/p0 (both in 1/m). Components in the local frame (x, y, s).
template <class V>
struct FieldValueT {
  V u = 0, ex = 0, ey = 0, es = 0, bx = 0, by = 0;
};
using FieldValue = FieldValueT<double>;

/// f = g in the lanes where m holds.
template <class V>
inline void assign_where(const mask_t<V>& m, FieldValueT<V>& f, const FieldValueT<V>& g) {
  using F = FieldValueT<V>;
  for (auto c : {&F::u, &F::ex, &F::ey, &F::es, &F::bx, &F::by}) assign_where(m, f.*c, g.*c);
}

/// Mechanical energy over p0 c: eps = 1/beta0 + ptau - u (the potential has taken its
/// share of the total energy), so gamma = eps / b.
template <class V>
inline V mechanical_energy(const Kinematics& k, const V& ptau, const V& u) {
  return k.inv_beta0 + ptau - u;
}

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
  const Vec3T<V> bf{f.bx, f.by, V(0.0)};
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
template <class V>
SEXTANT_INLINE Vec3T<V> longitudinal_field_spin_kick(const Kinematics& k, const V& px, const V& py, const V& eps_from,
                                                     const V& eps_to) {
  const V mid = 0.5 * (eps_from + eps_to), half = 0.5 * (eps_to - eps_from);
  static constexpr double node = 0.7745966692414833770;  // sqrt(3/5)
  static constexpr double wts[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double nodes[3] = {-node, 0.0, node};
  const V p2 = px * px + py * py;
  V integral = 0.0;
  for (int i = 0; i < 3; ++i) {
    const V eps = mid + half * nodes[i];
    const V ps = vsqrt(eps * eps - k.b * k.b - p2);
    const V epb = eps + k.b;
    integral += wts[i] * ((k.G * epb + k.b) / (epb * ps));  // (G + b/(eps+b))/P_s
  }
  integral *= half * (1.0 / k.b);  // d(gamma) = d(eps)/b; zero when the energy does not change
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

/// delta = |p|/p0 - 1 for a particle where the potential is zero.
inline double delta_from_ptau(const Kinematics& k, double ptau) {
  const double eps = k.inv_beta0 + ptau;
  return std::sqrt(eps * eps - k.b * k.b) - 1.0;
}
inline double ptau_from_delta(const Kinematics& k, double delta) {
  const double p = 1.0 + delta;
  return std::sqrt(p * p + k.b * k.b) - k.inv_beta0;
}
}  // namespace sextant
