#pragma once
// The shared field stepper: implicit Gauss-Legendre collocation for the orbit (exact,
// non-paraxial Hamiltonian equations in s; symplectic for any number of stages) and a
// Magnus integrator of the same order for the spin, using the orbit at the Gauss nodes.
// Elements supply only a Field (curvature h and the normalised fields at a point).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "sextant/core/simd.hpp"
#include "sextant/physics/kinematics.hpp"
#include "sextant/physics/orbit_equations.hpp"
#include "sextant/physics/thomas_bmt.hpp"
#include "sextant/integrators/numerics.hpp"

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
  bool decoupled = false;  // J has no (x, px) <-> (y, py) terms: m is two blocks
  double hs = 0.0;
  double jacobian[4][4] = {};
  double m[12][12] = {};
  double predictor[12][4] = {};  // m (1 (x) I4): the stage slopes of the linearised equations from f
  // d/d(ptau) of m and predictor (central difference over +-1e-4): the design-orbit
  // Jacobian changes with the energy offset, and m + ptau m_ptau follows it per particle.
  double m_ptau[12][12] = {};
  double predictor_ptau[12][4] = {};
  double jacobian_pm[2][4][4] = {};  // J at ptau = +-1e-4 (to tell when to rebuild)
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

/// Spin rotation over one step from the generators w_j at the Gauss nodes (rotation
/// vectors per unit s). Magnus expansions truncated at the order of the orbit method
/// (Blanes, Casas, Oteo, Ros, Phys. Rep. 470 (2009) 151, sec. 5.1; for so(3) the
/// commutator [A, B] is the cross product a x b).
template <class V>
SEXTANT_INLINE Vec3T<V> magnus(const Vec3T<V> (&w)[1], double hs) {
  return {hs * w[0][0], hs * w[0][1], hs * w[0][2]};
}
template <class V>
SEXTANT_INLINE Vec3T<V> magnus(const Vec3T<V> (&w)[2], double hs) {
  // Omega = h/2 (w1 + w2) - sqrt(3)/12 h^2 [w1, w2]
  const Vec3T<V> c = cross(w[0], w[1]);
  constexpr double k = 0.14433756729740644113;  // sqrt(3)/12
  Vec3T<V> o;
  for (int i = 0; i < 3; ++i) o[i] = 0.5 * hs * (w[0][i] + w[1][i]) - k * hs * hs * c[i];
  return o;
}
template <class V>
SEXTANT_INLINE Vec3T<V> magnus(const Vec3T<V> (&w)[3], double hs) {
  // a1 = h w2, a2 = sqrt(15) h/3 (w3 - w1), a3 = 10 h/3 (w3 - 2 w2 + w1),
  // C1 = [a1, a2], C2 = -1/60 [a1, 2 a3 + C1],
  // Omega = a1 + a3/12 + 1/240 [-20 a1 - a3 + C1, a2 + C2].
  constexpr double s15 = 3.87298334620741688518;
  Vec3T<V> a1, a2, a3;
  for (int i = 0; i < 3; ++i) {
    a1[i] = hs * w[1][i];
    a2[i] = s15 * hs / 3.0 * (w[2][i] - w[0][i]);
    a3[i] = 10.0 * hs / 3.0 * (w[2][i] - 2.0 * w[1][i] + w[0][i]);
  }
  const Vec3T<V> c1 = cross(a1, a2);
  Vec3T<V> t;
  for (int i = 0; i < 3; ++i) t[i] = 2.0 * a3[i] + c1[i];
  Vec3T<V> c2 = cross(a1, t);
  for (int i = 0; i < 3; ++i) c2[i] *= -1.0 / 60.0;
  Vec3T<V> l, r;
  for (int i = 0; i < 3; ++i) {
    l[i] = -20.0 * a1[i] - a3[i] + c1[i];
    r[i] = a2[i] + c2[i];
  }
  const Vec3T<V> lr = cross(l, r);
  Vec3T<V> o;
  for (int i = 0; i < 3; ++i) o[i] = a1[i] + a3[i] / 12.0 + lr[i] / 240.0;
  return o;
}

/// One Gauss-Legendre step of length hs from s0, for the lanes in `active`; returns the
/// lanes that took it (the others, lost here or inactive, are left as they were). The
/// stage equations are solved by simplified-Newton (or fixed-point) iteration to
/// round-off, so the orbit map is symplectic to round-off. Each lane stops iterating at
/// its own convergence: its result is that of tracking it alone.
template <int S, class Field, class V>
inline mask_t<V> gl_step(const Field& field, const Kinematics& k, double s0, double hs, ParticleStateT<V>& p,
                         bool track_spin, const NewtonCache* newton, mask_t<V> active) {
  using T = gl::Tableau<S>;
  using M = mask_t<V>;
  const V y0[4] = {p.x, p.px, p.y, p.py};
  // K: stage slopes of (x, px, y, py); Z, fv, eps, ps: each lane's stage points and
  // fields at its last evaluation. tau never feeds back: its slopes come at the end.
  V K[S][4], Z[S][4];
  FieldValueT<V> fv[S];
  V eps[S], ps[S];
  {
    V d0[5];
    FieldValueT<V> f0;
    V e0, p0;
    active = active && orbit_rhs<false>(field, k, s0 + 0.5 * hs, y0, p.ptau, d0, f0, e0, p0);
    if (!any(active)) return active;
    if (newton) {
      // First guess from the linearised stage equations, K = (I - hs A (x) J)^-1 (1 (x) f0):
      // off by the non-linear part only, which saves an iteration.
      for (int a = 0; a < 4 * S; ++a) {
        V acc = newton->predictor[a][0] * d0[0];
        V acc1 = newton->predictor_ptau[a][0] * d0[0];
        for (int c = 1; c < 4; ++c) {
          acc += newton->predictor[a][c] * d0[c];
          acc1 += newton->predictor_ptau[a][c] * d0[c];
        }
        K[a / 4][a % 4] = acc + p.ptau * acc1;
      }
    } else {
      for (int j = 0; j < S; ++j)
        for (int i = 0; i < 4; ++i) K[j][i] = d0[i];
    }
  }
  // This particle's Newton matrix, m + ptau m_ptau (only the blocks that are not zero).
  constexpr int N = 4 * S;
  V mat[N][N];
  if (newton) {
    for (int a = 0; a < N; ++a)
      for (int b = 0; b < N; ++b)
        if (!newton->decoupled || (a % 4) / 2 == (b % 4) / 2)
          mat[a][b] = newton->m[a][b] + p.ptau * newton->m_ptau[a][b];
  }
  M ok = active;
  constexpr int max_iterations = 40;
  constexpr double tolerance = 2e-16;
  V previous = 1e300;
  for (int it = 0; it < max_iterations; ++it) {
    V Zn[S][4];
    for (int j = 0; j < S; ++j)
      for (int i = 0; i < 4; ++i) {
        V acc = T::a[j][0] * K[0][i];
        for (int l = 1; l < S; ++l) acc += T::a[j][l] * K[l][i];
        Zn[j][i] = y0[i] + hs * acc;
      }
    V R[S][4], epsn[S], psn[S];
    FieldValueT<V> fvn[S];
    V scale = 0.0;
    for (int j = 0; j < S; ++j) {
      V d[5];
      const M o = orbit_rhs<false>(field, k, s0 + T::c[j] * hs, Zn[j], p.ptau, d, fvn[j], epsn[j], psn[j]);
      if (!all(o)) {  // lost here: no forward momentum at a stage point
        const M lost = active && !o;
        ok = ok && !lost;
        active = active && !lost;
        if (!any(active)) return ok;
      }
      for (int i = 0; i < 4; ++i) {
        R[j][i] = d[i] - K[j][i];
        scale = vmax(scale, vnorm(d[i]));
      }
    }
    // The lanes still iterating take this evaluation and its correction.
    const bool every = all(active);
    for (int j = 0; j < S; ++j) {
      if (every) {
        for (int i = 0; i < 4; ++i) Z[j][i] = Zn[j][i];
        fv[j] = fvn[j];
        eps[j] = epsn[j];
        ps[j] = psn[j];
      } else {
        for (int i = 0; i < 4; ++i) assign_where(active, Z[j][i], Zn[j][i]);
        assign_where(active, fv[j], fvn[j]);
        assign_where(active, eps[j], epsn[j]);
        assign_where(active, ps[j], psn[j]);
      }
    }
    V change = 0.0;
    const V* r = &R[0][0];
    auto correct = [&](int a, const V& acc) {
      V& kk = K[a / 4][a % 4];
      if (every)
        kk += acc;
      else
        assign_where(active, kk, kk + acc);
      change = vmax(change, vnorm(acc));
    };
    if (!newton) {
      for (int a = 0; a < 4 * S; ++a) correct(a, r[a]);
    } else if (newton->decoupled) {
      // (x, px) and (y, py) do not couple on the design orbit: two 2S x 2S blocks.
      for (int a = 0; a < N; ++a) {
        const int plane = (a % 4) / 2 * 2;  // 0: horizontal, 2: vertical
        V acc = mat[a][plane] * r[plane];
        acc += mat[a][plane + 1] * r[plane + 1];
        for (int l = 1; l < S; ++l) {
          acc += mat[a][4 * l + plane] * r[4 * l + plane];
          acc += mat[a][4 * l + plane + 1] * r[4 * l + plane + 1];
        }
        correct(a, acc);
      }
    } else {
      for (int a = 0; a < N; ++a) {
        V acc = mat[a][0] * r[0];
        for (int b = 1; b < N; ++b) acc += mat[a][b] * r[b];
        correct(a, acc);
      }
    }
    // Converged to round-off, relative to the size of the stage slopes (an absolute
    // tolerance would stop early for the tiny offsets of a finite-difference map and
    // break symplecticity): the correction just applied, or the next one predicted from
    // the contraction rate theta = change/previous (theta/(1-theta) change, Hairer &
    // Wanner, Solving ODEs II, IV.8), is below round-off; or no longer improving.
    const V tol = tolerance * scale;
    M done = change <= tol;
    if (it >= 1) {
      const V theta = change / previous;
      done = done || (theta < 0.5 && change * theta <= tol * (1.0 - theta));
    }
    if (it >= 2) {
      const M stall = change >= previous;
      // Round-off in the slopes is relative to the terms that cancel in them: the
      // centripetal and field terms of size |h| in a bend, the slopes themselves elsewhere.
      const M bad = active && stall && !done && change > kStallTolerance * (scale + std::abs(field.curvature()));
      if (any(bad)) numerics_counters.stalled_steps += static_cast<uint64_t>(count(bad));
      done = done || stall;
    }
    active = active && !done;
    if (!any(active)) break;
    previous = change;
  }
  if (any(active)) numerics_counters.nonconverged_steps += static_cast<uint64_t>(count(active));
  ParticleStateT<V> q = p;
  V tau_slope[S];
  const double h = field.curvature();
  for (int j = 0; j < S; ++j) {
    // tau' = 1/beta0 - (1+hx) eps/P_s at the final stage points, from the same small
    // quantities as orbit_rhs.
    const V d_eps = p.ptau - fv[j].u;
    const V ps2m1 = d_eps * (2.0 * k.inv_beta0 + d_eps) - Z[j][1] * Z[j][1] - Z[j][3] * Z[j][3];
    const V ps1 = ps[j] + 1.0;
    const V r = 1.0 / (ps1 * ps[j]);  // dps = ps2m1/(P_s+1) and 1/P_s from one division
    tau_slope[j] = ps2m1 * r * k.inv_beta0 - (d_eps + h * Z[j][0] * eps[j]) * (ps1 * r);
  }
  {
    V acc = T::b[0] * tau_slope[0];
    for (int j = 1; j < S; ++j) acc += T::b[j] * tau_slope[j];
    q.tau = p.tau + hs * acc;
  }
  V y1[4];
  for (int i = 0; i < 4; ++i) {
    V acc = T::b[0] * K[0][i];
    for (int j = 1; j < S; ++j) acc += T::b[j] * K[j][i];
    y1[i] = y0[i] + hs * acc;
  }
  if (track_spin) {
    Vec3T<V> w[S];
    for (int j = 0; j < S; ++j) w[j] = spin_generator(k, h, Z[j][0], Z[j][1], Z[j][3], eps[j], ps[j], fv[j]);
    rotate_spin(q, magnus(w, hs));
  }
  q.x = y1[0];
  q.px = y1[1];
  q.y = y1[2];
  q.py = y1[3];
  assign_where(ok, p, q);
  return ok;
}

/// Integrates through [s_begin, s_end] in `steps` equal steps with the chosen stages.
/// Returns the lanes that made it through (a lane lost at a step keeps its state there).
template <class Field, class V>
inline mask_t<V> integrate(const Field& field, const Kinematics& k, double s_begin, double s_end, int stages, int steps,
                           ParticleStateT<V>& p, bool track_spin, const NewtonCache* newton = nullptr,
                           mask_t<V> active = mask_t<V>(true)) {
  if (newton && (newton->stages != stages || newton->hs != (s_end - s_begin) / steps)) {
    // A stale or missing Newton matrix: the iteration still converges (more slowly, or
    // not at all for long strong steps, which is counted there), but say so.
    numerics_counters.newton_fallbacks += static_cast<uint64_t>(count(active)) * static_cast<uint64_t>(steps);
    newton = nullptr;
  }
  const double hs = (s_end - s_begin) / steps;
  for (int n = 0; n < steps && any(active); ++n) {
    const double s0 = s_begin + n * hs;
    switch (stages) {
      case 1:
        active = gl_step<1>(field, k, s0, hs, p, track_spin, newton, active);
        break;
      case 2:
        active = gl_step<2>(field, k, s0, hs, p, track_spin, newton, active);
        break;
      default:
        active = gl_step<3>(field, k, s0, hs, p, track_spin, newton, active);
        break;
    }
  }
  return active;
}

/// Makes `nc` the simplified-Newton matrix for steps of length hs through `field` with
/// the given stages, from a central-difference Jacobian on the design orbit at s_mid.
/// Keeps it when the Jacobian, step and stages are unchanged (knob changes that do not
/// touch the linear optics, such as sextupoles, cost no inversion).
template <class Field>
inline void update_newton(NewtonCache& nc, const Field& field, const Kinematics& k, double s_mid, double hs,
                          int stages) {
  // Central-difference Jacobian of the transverse slopes on the design orbit at energy offset ptau.
  auto jacobian = [&](double ptau, double(&J)[4][4]) {
    constexpr double d = 1e-7;
    for (int c = 0; c < 4; ++c) {
      double zp[5] = {0, 0, 0, 0, 0}, zm[5] = {0, 0, 0, 0, 0}, fp[5], fm[5], e, q;
      zp[c] = d;
      zm[c] = -d;
      FieldValue fv;
      if (!orbit_rhs(field, k, s_mid, zp, ptau, fp, fv, e, q) || !orbit_rhs(field, k, s_mid, zm, ptau, fm, fv, e, q))
        return false;
      for (int r = 0; r < 4; ++r) J[r][c] = (fp[r] - fm[r]) / (2.0 * d);
    }
    return true;
  };
  constexpr double dp = 1e-4;
  double J[4][4], Jpm[2][4][4];
  if (!jacobian(0.0, J) || !jacobian(dp, Jpm[0]) || !jacobian(-dp, Jpm[1])) {
    nc = NewtonCache{};  // no forward momentum on the design orbit: plain fixed-point iteration
    return;
  }
  if (nc.stages == stages && nc.hs == hs && std::equal(&J[0][0], &J[0][0] + 16, &nc.jacobian[0][0]) &&
      std::equal(&Jpm[0][0][0], &Jpm[0][0][0] + 32, &nc.jacobian_pm[0][0][0]))
    return;
  std::copy(&J[0][0], &J[0][0] + 16, &nc.jacobian[0][0]);
  std::copy(&Jpm[0][0][0], &Jpm[0][0][0] + 32, &nc.jacobian_pm[0][0][0]);
  const int S = std::clamp(stages, 1, 3);
  const double* a = S == 1 ? &gl::Tableau<1>::a[0][0] : S == 2 ? &gl::Tableau<2>::a[0][0] : &gl::Tableau<3>::a[0][0];
  auto newton_matrix = [&](const double(&Jx)[4][4]) {
    Eigen::MatrixXd M = Eigen::MatrixXd::Identity(4 * S, 4 * S);
    for (int j = 0; j < S; ++j)
      for (int l = 0; l < S; ++l)
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) M(4 * j + r, 4 * l + c) -= hs * a[j * S + l] * Jx[r][c];
    return Eigen::MatrixXd(M.inverse());
  };
  const Eigen::MatrixXd M0 = newton_matrix(J);
  const Eigen::MatrixXd M1 = (newton_matrix(Jpm[0]) - newton_matrix(Jpm[1])) / (2.0 * dp);
  for (int r = 0; r < 4 * S; ++r)
    for (int c = 0; c < 4 * S; ++c) {
      nc.m[r][c] = M0(r, c);
      nc.m_ptau[r][c] = M1(r, c);
    }
  nc.stages = stages;
  nc.hs = hs;
  for (int r = 0; r < 4 * S; ++r)
    for (int c = 0; c < 4; ++c) {
      double acc = 0.0, acc1 = 0.0;
      for (int l = 0; l < S; ++l) {
        acc += nc.m[r][4 * l + c];
        acc1 += nc.m_ptau[r][4 * l + c];
      }
      nc.predictor[r][c] = acc;
      nc.predictor_ptau[r][c] = acc1;
    }
  nc.decoupled = true;
  for (int r = 0; r < 4 * S; ++r)
    for (int c = 0; c < 4 * S; ++c)
      if ((r % 4) / 2 != (c % 4) / 2 && (nc.m[r][c] != 0.0 || nc.m_ptau[r][c] != 0.0)) nc.decoupled = false;
}

}  // namespace sextant
