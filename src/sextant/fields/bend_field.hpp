#pragma once
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "sextant/core/simd.hpp"
#include "sextant/physics/kinematics.hpp"
#include "sextant/physics/thomas_bmt.hpp"

namespace sextant {
/// Field in a curved sector (deflector or magnetic dipole) in the frame with curvature
/// h = 1/R: an electrostatic potential of field index n, a uniform dipole field and
/// the ring's uniform imperfection field, with an optional soft-edge profile f(s).
///
/// Potential (normalised u = q phi/(p0 c), zero on the design orbit), r = R + x:
///   n = 1 (cylindrical, exact):  u = e0 R ln(r/R)                 E_r = -E0 R/r
///   n = 2 (spherical, exact):    u = e0 R (1 - R/rho), rho^2 = r^2 + y^2
///   other n: the mid-plane potential u0(r) with E_r = -E0 (R/r)^n and the vertical
///   dependence Laplace's equation gives, to order y^4:
///     u = u0 + y^2 u2 + y^4 u4, u2 = (n-1) e0 R^n r^(-n-1)/2, u4 = -(n-1)(n+1)^2 e0 R^n r^(-n-3)/24.
/// Soft edge: phi(x, y, s) = f(s) phi(x, y), f = sin^2 ramp over the first and last
/// `fringe` metres of `length`, so E_s = -f'(s) phi/(1+hx) (which turns the spin) and
/// the total energy is conserved exactly. The frame curvature frame_h is separate from
/// the potential's 1/R: the half of each ramp outside the hard edge lies in the
/// straight (frame_h = 0).
struct BendField {
  enum Kind { None = 0, Cylindrical = 1, Spherical = 2, General = 3 };
  double h = 0.0;        // 1/R of the potential
  double frame_h = 0.0;  // curvature of the reference frame here
  double radius = 0.0;   // R
  double e0 = 0.0;       // q E0/(p0 c) on the design orbit, 1/m
  int kind = None;
  double n = 1.0;
  double bdip = 0.0;                  // q B_dipole/p0
  double ubx = 0.0, uby = 0.0;        // uniform imperfection field
  double length = 0.0, fringe = 0.0;  // fringe = 0: hard edge
  // Misalignment of the electrodes (deflector dx, tilt): the potential pattern moved
  // radially by dx and rolled by the tilt about s, u(r) = u_ideal(R(-tilt)(r - dx x_hat)),
  // E(r) = R(tilt) E_ideal(...), in the element's curved frame (first order in dx/R and
  // tilt: the frame's curvature stays that of the design orbit).
  bool moved = false;
  double dx = 0.0, tilt_c = 1.0, tilt_s = 0.0;

  double curvature() const { return frame_h; }

  /// potential_of<K> of the electrodes as placed (misalignment applied).
  template <int K, class V>
  SEXTANT_INLINE void placed_potential(const V& x, const V& y, V& u, V& ex, V& ey) const {
    if (!moved) return potential_of<K>(x, y, u, ex, ey);
    const V x0 = x - dx;
    const V xe = tilt_c * x0 + tilt_s * y, ye = tilt_c * y - tilt_s * x0;
    V exe, eye;
    potential_of<K>(xe, ye, u, exe, eye);
    ex = tilt_c * exe - tilt_s * eye;
    ey = tilt_s * exe + tilt_c * eye;
  }

  /// The potential and its field for a kind K fixed at compile time (the element
  /// resolves its kind once, at prepare: BendFieldOf<K> below).
  template <int K, class V>
  SEXTANT_INLINE void potential_of(const V& x, const V& y, V& u, V& ex, V& ey) const {
    const double R = radius;
    if constexpr (K == Cylindrical) {
      // ln(r/R) = 2 atanh(x/(2R + x)) and E_r = -E0 R/(R + x), from one division.
      const V a = 2.0 * R + x, b = R + x;
      const V inv_ab = 1.0 / (a * b);
      u = e0 * R * log1p_from_atanh_argument(x * b * inv_ab, h * x);
      ex = -e0 * R * (a * inv_ab);
      ey = 0.0;
    } else if constexpr (K == Spherical) {
      const V r = R + x;
      const V rho2 = r * r + y * y, rho = vsqrt(rho2);
      const V f = e0 * R * R / (rho2 * rho);
      // 1 - R/rho = (rho - R)/rho with rho - R = (2 R x + x^2 + y^2)/(rho + R): no cancellation.
      u = e0 * R * ((2.0 * R * x + x * x + y * y) / (rho + R)) / rho;
      ex = -f * r;
      ey = -f * y;
    } else if constexpr (K == General) {
      if constexpr (std::is_same_v<V, double>) {
        general_potential(x, y, u, ex, ey);
      } else if constexpr (!std::is_same_v<V, Lanes>) {
        (void)x, (void)y, (void)u, (void)ex, (void)ey;
        throw std::invalid_argument("a deflector with field index n other than 1 or 2 has no power-series form (map mode)");
      } else {
        for (int l = 0; l < kLanes; ++l) {  // pow and expm1: one lane at a time
          double ul, exl, eyl;
          general_potential(x[l], y[l], ul, exl, eyl);
          u[l] = ul;
          ex[l] = exl;
          ey[l] = eyl;
        }
      }
    } else {
      (void)R;
      u = ex = ey = 0.0;
    }
  }
  /// The same with the kind chosen at run time (edge kicks: once per edge).
  template <class V>
  void potential(const V& x, const V& y, V& u, V& ex, V& ey) const {
    switch (kind) {
      case Cylindrical:
        return placed_potential<Cylindrical>(x, y, u, ex, ey);
      case Spherical:
        return placed_potential<Spherical>(x, y, u, ex, ey);
      case General:
        return placed_potential<General>(x, y, u, ex, ey);
      default:
        return placed_potential<None>(x, y, u, ex, ey);
    }
  }
  void general_potential(double x, double y, double& u, double& ex, double& ey) const {
    const double R = radius, r = R + x;
    const double q = R / r;
    const double qn = std::pow(q, n);
    // (r/R)^(1-n) - 1 written with expm1/log1p: no cancellation near the orbit.
    const double u0 = e0 * R / (1.0 - n) * std::expm1((1.0 - n) * std::log1p(h * x));
    const double u2 = 0.5 * (n - 1.0) * e0 * qn / r;
    const double u4 = -(n - 1.0) * (n + 1.0) * (n + 1.0) * e0 * qn / (24.0 * r * r * r);
    const double y2 = y * y;
    u = u0 + y2 * (u2 + y2 * u4);
    ex = -(e0 * qn - y2 * ((n + 1.0) * u2 + y2 * (n + 3.0) * u4) / r);
    ey = -(2.0 * y * u2 + 4.0 * y * y2 * u4);
  }

  /// Ramp value f and slope f' (1/m) at s in [0, length].
  void profile(double s, double& f, double& df) const {
    f = 1.0;
    df = 0.0;
    if (fringe <= 0.0) return;
    constexpr double half_pi = 1.5707963267948966192;
    if (s < fringe) {
      const double a = half_pi * s / fringe;
      f = std::sin(a) * std::sin(a);
      df = half_pi / fringe * std::sin(2.0 * a);
    } else if (s > length - fringe) {
      const double a = half_pi * (length - s) / fringe;
      f = std::sin(a) * std::sin(a);
      df = -half_pi / fringe * std::sin(2.0 * a);
    }
  }

  /// The field with the kind chosen per call (tests, one-off evaluations); the steppers
  /// use BendFieldOf<K>, resolved once per element.
  template <class V>
  void eval(const V& x, const V& y, double s, FieldValueT<V>& fv) const {
    switch (kind) {
      case Cylindrical:
        return eval_of<Cylindrical>(x, y, s, fv);
      case Spherical:
        return eval_of<Spherical>(x, y, s, fv);
      case General:
        return eval_of<General>(x, y, s, fv);
      default:
        return eval_of<None>(x, y, s, fv);
    }
  }
  template <int K, class V>
  SEXTANT_INLINE void eval_of(const V& x, const V& y, double s, FieldValueT<V>& fv) const {
    V u, ex, ey;
    placed_potential<K>(x, y, u, ex, ey);
    double f, df;
    profile(s, f, df);
    fv.u = f * u;
    fv.ex = f * ex;
    fv.ey = f * ey;
    // A_s with (1+hx) A_s = -B_y0 (x + h x^2/2) + B_x0 y (1+hx): uniform B_y, and B_x with
    // the small companion B_y = -h B_x0 y/(1+hx). Being the curl of A the field is
    // divergence-free; it is not curl-free in the curved frame: curl_s = h^2 B_x0 y/(1+hx)^2,
    // 4e-7 B_x0 per metre at y = 1 mm, R = 50 m (the uniform imperfection is a model field).
    fv.bx = ubx;
    fv.by = bdip + uby;
    if (df != 0.0 || (frame_h != 0.0 && ubx != 0.0)) {
      const V inv_g = 1.0 / (1.0 + frame_h * x);
      fv.es = -df * u * inv_g;
      fv.by -= frame_h * ubx * y * inv_g;
    } else {
      fv.es = 0.0;
    }
  }
};
/// A bend field whose kind is a compile-time constant: the stepper's field.
template <int K>
struct BendFieldOf {
  const BendField& f;
  double curvature() const { return f.frame_h; }
  template <class V>
  SEXTANT_INLINE void eval(const V& x, const V& y, double s, FieldValueT<V>& fv) const {
    f.eval_of<K>(x, y, s, fv);
  }
};

/// Calls fn(BendFieldOf<kind>{f}): one switch per element, none per field evaluation.
template <class Fn>
SEXTANT_INLINE decltype(auto) with_bend_kind(const BendField& f, Fn&& fn) {
  switch (f.kind) {
    case BendField::Cylindrical:
      return fn(BendFieldOf<BendField::Cylindrical>{f});
    case BendField::Spherical:
      return fn(BendFieldOf<BendField::Spherical>{f});
    case BendField::General:
      return fn(BendFieldOf<BendField::General>{f});
    default:
      return fn(BendFieldOf<BendField::None>{f});
  }
}

/// Spin kick of a hard electrostatic edge of `f` at the particle's position (entering:
/// kinetic energy from the straight's to the value inside; leaving: back).
template <class V>
inline void hard_edge_spin_kick(const BendField& f, const Kinematics& k, ParticleStateT<V>& p, bool entering) {
  V u, ex, ey;
  f.potential(p.x, p.y, u, ex, ey);
  const V outside = mechanical_energy(k, p.ptau, V(0.0));
  const V inside = outside - u;
  rotate_spin(p, longitudinal_field_spin_kick(k, p.px, p.py, entering ? outside : inside, entering ? inside : outside));
}
}  // namespace sextant
