#pragma once
// The shared field stepper: implicit Gauss-Legendre collocation for the orbit (exact,
// non-paraxial Hamiltonian equations in s; symplectic for any number of stages) and a
// Magnus integrator of the same order for the spin, using the orbit at the Gauss nodes.
// Elements supply only a Field (curvature h and the normalised fields at a point).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "sextant/integrators/kinematics.hpp"

namespace sextant {

/// Integrator choice for one element: number of Gauss-Legendre stages (1, 2, 3 give
/// orbit and spin orders 2, 4, 6) and number of equal steps over the element.
struct StepperSettings {
  int stages = 3;
  int steps = 1;
};

/// Simplified-Newton matrix for the stage equations of one element's steps:
/// (I - hs A (x) J)^-1 with J the 4x4 Jacobian of (x', px', y', py') with respect to
/// (x, px, y, py) on the design orbit. tau never feeds back into the slopes, so only
/// these four are coupled. With it the stage iteration contracts by the size of the
/// non-linear part of the field over a step (~|x|/R) instead of by hs/R: 3-5 iterations
/// to round-off instead of 10-15. It changes only how fast the iteration converges,
/// never what it converges to. stages = 0: none (plain fixed-point iteration).
struct NewtonCache {
  int stages = 0;
  double hs = 0.0;
  double jacobian[4][4] = {};
  double m[12][12] = {};
};

namespace gl {
// Butcher tableaux of the Gauss-Legendre methods (Hairer, Lubich, Wanner, "Geometric
// Numerical Integration", II.1.3). Nodes c, matrix a, weights b.
template <int S>
struct Tableau;
template <>
struct Tableau<1> {
  static constexpr double c[1] = {0.5};
  static constexpr double a[1][1] = {{0.5}};
  static constexpr double b[1] = {1.0};
};
template <>
struct Tableau<2> {
  static constexpr double r3 = 0.28867513459481288225;  // sqrt(3)/6
  static constexpr double c[2] = {0.5 - r3, 0.5 + r3};
  static constexpr double a[2][2] = {{0.25, 0.25 - r3}, {0.25 + r3, 0.25}};
  static constexpr double b[2] = {0.5, 0.5};
};
template <>
struct Tableau<3> {
  static constexpr double s15 = 3.87298334620741688518;  // sqrt(15)
  static constexpr double c[3] = {0.5 - s15 / 10.0, 0.5, 0.5 + s15 / 10.0};
  static constexpr double a[3][3] = {{5.0 / 36.0, 2.0 / 9.0 - s15 / 15.0, 5.0 / 36.0 - s15 / 30.0},
                                     {5.0 / 36.0 + s15 / 24.0, 2.0 / 9.0, 5.0 / 36.0 - s15 / 24.0},
                                     {5.0 / 36.0 + s15 / 30.0, 2.0 / 9.0 + s15 / 15.0, 5.0 / 36.0}};
  static constexpr double b[3] = {5.0 / 18.0, 4.0 / 9.0, 5.0 / 18.0};
};
}  // namespace gl

/// Orbit right-hand side from K = -(1+hx) P_s + ptau/beta0 - (1+hx) q A_s/p0:
///   x' = (1+hx) px/P_s, y' = (1+hx) py/P_s, tau' = 1/beta0 - (1+hx) eps/P_s,
///   px' = h P_s + (1+hx)(eps e_x/P_s - b_y), py' = (1+hx)(eps e_y/P_s + b_x).
/// Returns false when P_s^2 <= 0 (the particle turns back: lost).
template <class Field>
inline bool orbit_rhs(const Field& field, const Kinematics& k, double s, const double* z, double ptau, double* dz,
                      FieldValue& fv, double& eps, double& ps) {
  field.eval(z[0], z[2], s, fv);
  // Everything from the small quantities d_eps = ptau - u and dps = P_s - 1, so that
  // tau' (a difference of O(1) numbers) keeps full relative precision:
  //   P_s^2 - 1 = d_eps (2/beta0 + d_eps) - px^2 - py^2   (since 1 + b^2 = 1/beta0^2).
  const double d_eps = ptau - fv.u;
  eps = k.inv_beta0 + d_eps;
  const double ps2m1 = d_eps * (2.0 * k.inv_beta0 + d_eps) - z[1] * z[1] - z[3] * z[3];
  if (!(ps2m1 > -1.0)) return false;
  ps = std::sqrt(1.0 + ps2m1);
  const double dps = ps2m1 / (ps + 1.0);
  const double h = field.curvature();
  const double hx = h * z[0];
  const double g = 1.0 + hx;
  const double inv_ps = 1.0 / ps;
  dz[0] = g * z[1] * inv_ps;
  dz[1] = h * ps + g * (eps * fv.ex * inv_ps - fv.by);
  dz[2] = g * z[3] * inv_ps;
  dz[3] = g * (eps * fv.ey * inv_ps + fv.bx);
  dz[4] = (dps * k.inv_beta0 - d_eps - hx * eps) * inv_ps;  // = 1/beta0 - (1+hx) eps/P_s
  return true;
}

/// Spin rotation over one step from the generators w_j at the Gauss nodes (rotation
/// vectors per unit s). Magnus expansions truncated at the order of the orbit method
/// (Blanes, Casas, Oteo, Ros, Phys. Rep. 470 (2009) 151, sec. 5.1; for so(3) the
/// commutator [A, B] is the cross product a x b).
template <int S>
inline Vec3 magnus(const Vec3 (&w)[S], double hs);
template <>
inline Vec3 magnus<1>(const Vec3 (&w)[1], double hs) {
  return {hs * w[0][0], hs * w[0][1], hs * w[0][2]};
}
template <>
inline Vec3 magnus<2>(const Vec3 (&w)[2], double hs) {
  // Omega = h/2 (w1 + w2) - sqrt(3)/12 h^2 [w1, w2]
  const Vec3 c = cross(w[0], w[1]);
  constexpr double k = 0.14433756729740644113;  // sqrt(3)/12
  Vec3 o;
  for (int i = 0; i < 3; ++i) o[i] = 0.5 * hs * (w[0][i] + w[1][i]) - k * hs * hs * c[i];
  return o;
}
template <>
inline Vec3 magnus<3>(const Vec3 (&w)[3], double hs) {
  // a1 = h w2, a2 = sqrt(15) h/3 (w3 - w1), a3 = 10 h/3 (w3 - 2 w2 + w1),
  // C1 = [a1, a2], C2 = -1/60 [a1, 2 a3 + C1],
  // Omega = a1 + a3/12 + 1/240 [-20 a1 - a3 + C1, a2 + C2].
  constexpr double s15 = 3.87298334620741688518;
  Vec3 a1, a2, a3;
  for (int i = 0; i < 3; ++i) {
    a1[i] = hs * w[1][i];
    a2[i] = s15 * hs / 3.0 * (w[2][i] - w[0][i]);
    a3[i] = 10.0 * hs / 3.0 * (w[2][i] - 2.0 * w[1][i] + w[0][i]);
  }
  const Vec3 c1 = cross(a1, a2);
  Vec3 t;
  for (int i = 0; i < 3; ++i) t[i] = 2.0 * a3[i] + c1[i];
  Vec3 c2 = cross(a1, t);
  for (int i = 0; i < 3; ++i) c2[i] *= -1.0 / 60.0;
  Vec3 l, r;
  for (int i = 0; i < 3; ++i) {
    l[i] = -20.0 * a1[i] - a3[i] + c1[i];
    r[i] = a2[i] + c2[i];
  }
  const Vec3 lr = cross(l, r);
  Vec3 o;
  for (int i = 0; i < 3; ++i) o[i] = a1[i] + a3[i] / 12.0 + lr[i] / 240.0;
  return o;
}

/// One Gauss-Legendre step of length hs from s0. The stage equations are solved by
/// fixed-point iteration to round-off (the orbit map is then symplectic to round-off);
/// the contraction per iteration is about hs/R, so a few iterations suffice.
template <int S, class Field>
inline bool gl_step(const Field& field, const Kinematics& k, double s0, double hs, ParticleState& p, bool track_spin,
                    const NewtonCache* newton) {
  using T = gl::Tableau<S>;
  const double y0[5] = {p.x, p.px, p.y, p.py, p.tau};
  double K[S][5], Z[S][5];
  FieldValue fv[S];
  double eps[S], ps[S];
  {
    double d0[5];
    FieldValue f0;
    double e0, p0;
    if (!orbit_rhs(field, k, s0 + 0.5 * hs, y0, p.ptau, d0, f0, e0, p0)) return false;
    for (int j = 0; j < S; ++j)
      for (int i = 0; i < 5; ++i) K[j][i] = d0[i];
  }
  constexpr int max_iterations = 40;
  double previous = 1e300;
  for (int it = 0; it < max_iterations; ++it) {
    double change = 0.0, scale = 0.0;
    for (int j = 0; j < S; ++j)
      for (int i = 0; i < 5; ++i) {
        double acc = 0.0;
        for (int l = 0; l < S; ++l) acc += T::a[j][l] * K[l][i];
        Z[j][i] = y0[i] + hs * acc;
      }
    double R[S][4];
    for (int j = 0; j < S; ++j) {
      double d[5];
      if (!orbit_rhs(field, k, s0 + T::c[j] * hs, Z[j], p.ptau, d, fv[j], eps[j], ps[j])) return false;
      for (int i = 0; i < 4; ++i) {
        R[j][i] = d[i] - K[j][i];
        scale = std::max(scale, std::abs(d[i]));
      }
      K[j][4] = d[4];  // tau' does not feed back: explicit
    }
    if (newton) {
      const double* r = &R[0][0];
      for (int a = 0; a < 4 * S; ++a) {
        double acc = 0.0;
        for (int b = 0; b < 4 * S; ++b) acc += newton->m[a][b] * r[b];
        K[a / 4][a % 4] += acc;
        change = std::max(change, std::abs(acc));
      }
    } else {
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < 4; ++i) {
          K[j][i] += R[j][i];
          change = std::max(change, std::abs(R[j][i]));
        }
    }
    // Converged to round-off, relative to the size of the stage slopes (an absolute
    // tolerance would stop early for the tiny offsets of a finite-difference map and
    // break symplecticity); or no longer improving.
    if (change <= 2e-16 * scale || (it >= 2 && change >= previous)) break;
    previous = change;
  }
  double y1[5];
  for (int i = 0; i < 5; ++i) {
    double acc = 0.0;
    for (int j = 0; j < S; ++j) acc += T::b[j] * K[j][i];
    y1[i] = y0[i] + hs * acc;
  }
  if (track_spin) {
    Vec3 w[S];
    const double h = field.curvature();
    for (int j = 0; j < S; ++j) w[j] = spin_generator(k, h, Z[j][0], Z[j][1], Z[j][3], eps[j], ps[j], fv[j]);
    rotate_spin(p, magnus<S>(w, hs));
  }
  p.x = y1[0];
  p.px = y1[1];
  p.y = y1[2];
  p.py = y1[3];
  p.tau = y1[4];
  return true;
}

/// Integrates through [s_begin, s_end] in `steps` equal steps with the chosen stages.
template <class Field>
inline bool integrate(const Field& field, const Kinematics& k, double s_begin, double s_end, int stages, int steps,
                      ParticleState& p, bool track_spin, const NewtonCache* newton = nullptr) {
  if (newton && (newton->stages != stages || newton->hs != (s_end - s_begin) / steps)) newton = nullptr;
  const double hs = (s_end - s_begin) / steps;
  for (int n = 0; n < steps; ++n) {
    const double s0 = s_begin + n * hs;
    bool ok = false;
    switch (stages) {
      case 1:
        ok = gl_step<1>(field, k, s0, hs, p, track_spin, newton);
        break;
      case 2:
        ok = gl_step<2>(field, k, s0, hs, p, track_spin, newton);
        break;
      default:
        ok = gl_step<3>(field, k, s0, hs, p, track_spin, newton);
        break;
    }
    if (!ok) return false;
  }
  return true;
}

/// Makes `nc` the simplified-Newton matrix for steps of length hs through `field` with
/// the given stages, from a central-difference Jacobian on the design orbit at s_mid.
/// Keeps it when the Jacobian, step and stages are unchanged (knob changes that do not
/// touch the linear optics, such as sextupoles, cost no inversion).
template <class Field>
inline void update_newton(NewtonCache& nc, const Field& field, const Kinematics& k, double s_mid, double hs,
                          int stages) {
  double J[4][4];
  constexpr double d = 1e-7;
  for (int c = 0; c < 4; ++c) {
    double zp[5] = {0, 0, 0, 0, 0}, zm[5] = {0, 0, 0, 0, 0}, fp[5], fm[5], e, q;
    zp[c] = d;
    zm[c] = -d;
    FieldValue fv;
    if (!orbit_rhs(field, k, s_mid, zp, 0.0, fp, fv, e, q) || !orbit_rhs(field, k, s_mid, zm, 0.0, fm, fv, e, q)) {
      nc = NewtonCache{};  // no forward momentum on the design orbit: plain fixed-point iteration
      return;
    }
    for (int r = 0; r < 4; ++r) J[r][c] = (fp[r] - fm[r]) / (2.0 * d);
  }
  if (nc.stages == stages && nc.hs == hs && std::equal(&J[0][0], &J[0][0] + 16, &nc.jacobian[0][0])) return;
  std::copy(&J[0][0], &J[0][0] + 16, &nc.jacobian[0][0]);
  const int S = std::clamp(stages, 1, 3);
  const double* a = S == 1 ? &gl::Tableau<1>::a[0][0] : S == 2 ? &gl::Tableau<2>::a[0][0] : &gl::Tableau<3>::a[0][0];
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(4 * S, 4 * S);
  for (int j = 0; j < S; ++j)
    for (int l = 0; l < S; ++l)
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) M(4 * j + r, 4 * l + c) -= hs * a[j * S + l] * J[r][c];
  const Eigen::MatrixXd Mi = M.inverse();
  for (int r = 0; r < 4 * S; ++r)
    for (int c = 0; c < 4 * S; ++c) nc.m[r][c] = Mi(r, c);
  nc.stages = stages;
  nc.hs = hs;
}

}  // namespace sextant
