#pragma once
// Truncated power series (TPSA) in the five phase-space variables of a static ring
// segment, (x, px, y, py, ptau), for the map mode (maps/ring_map.hpp). A Tps is a number
// type the steppers accept as their V (core/simd.hpp): pushing Tps variables through an
// element's push gives the Taylor expansion of its map about the design orbit, exact to
// round-off in every coefficient up to the truncation order, from the same code that
// tracks (Berz, "Modern Map Methods in Particle Beam Physics", 1999, ch. 2).
//
// Conventions for the steppers' data-dependent branches (their masks are plain bools
// for a Tps): a comparison compares the constant parts (the design point); vabs is the
// absolute value of the constant part; vnorm, used by the stage iteration's convergence
// test, is the largest coefficient in magnitude, so the iteration runs until every
// coefficient has converged. A scalar library function on a rare path (apply_where) has
// no series form and is an error, not a silent constant.
//
// The truncation order is a per-thread setting (TpsOrder, up to kMaxOrder); the storage
// is fixed-size so that a Tps lives in registers/stack like a double.
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "sextant/core/simd.hpp"

namespace sextant {
namespace tpsa {
inline constexpr int kVars = 5;        // x, px, y, py, ptau
inline constexpr int kMaxOrder = 5;    // highest truncation order
inline constexpr int kMaxSize = 252;   // monomials of degree <= 5 in 5 variables: C(10, 5)
/// Radius (in the normalised variables: m, rad, 1) at which vnorm weighs the terms: ten
/// times the largest betatron and energy amplitudes a stored beam has.
inline constexpr double kNormRadius = 1e-2;

/// Monomials in graded order: index 0 the constant, then the degree-1 ones (x, px, y, py,
/// ptau), then degree 2, ... so that those of degree <= d are exactly [0, size(d)).
struct Tables {
  int size[kMaxOrder + 1] = {};                    // monomials of degree <= d
  uint8_t exponent[kMaxSize][kVars] = {};          // exponents of monomial i
  uint8_t degree[kMaxSize] = {};                   // total degree of monomial i
  int16_t product[kMaxSize][kMaxSize] = {};        // index of monomial i * monomial j (-1 beyond kMaxOrder)
  int16_t parent[kMaxSize] = {};                   // monomial i = monomial parent[i] * variable last_var[i]
  uint8_t last_var[kMaxSize] = {};
  double norm_weight[kMaxSize] = {};              // kNormRadius^degree
  Tables();
  /// Index of the monomial with these exponents (-1 if its degree is above kMaxOrder).
  int index(const int (&e)[kVars]) const;
};
const Tables& tables();

/// The truncation order of this thread's series (1..kMaxOrder; default 3).
int order();
/// Sets this thread's truncation order for its lifetime (a scope guard).
class OrderScope {
 public:
  explicit OrderScope(int o);
  ~OrderScope();
  OrderScope(const OrderScope&) = delete;
  OrderScope& operator=(const OrderScope&) = delete;

 private:
  int previous_;
};

/// A series used where no series form exists (apply_where's library-function path).
struct SeriesError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
}  // namespace tpsa

class Tps {
 public:
  // Coefficients [0, top) may be non-zero; the rest are zero (top = 0: the zero series,
  // 1: a constant). Only the first size(order()) are ever used.
  std::array<double, tpsa::kMaxSize> c;
  int top = 0;

  Tps() { c[0] = 0.0; }
  Tps(double v) {  // NOLINT: implicit, as for double and Lanes (V x = 0)
    c[0] = v;
    top = v != 0.0 ? 1 : 0;
  }
  /// The variable number `var` (0..4: x, px, y, py, ptau) about the value `at`.
  static Tps variable(int var, double at = 0.0);

  double constant() const { return top > 0 ? c[0] : 0.0; }
  double coefficient(int i) const { return i < top ? c[i] : 0.0; }
  /// Value at the point dz (deviations of the five variables from the expansion point).
  double evaluate(const double (&dz)[tpsa::kVars]) const;

  Tps& operator+=(const Tps& b);
  Tps& operator-=(const Tps& b);
  Tps& operator*=(const Tps& b) { return *this = *this * b; }
  Tps& operator/=(const Tps& b) { return *this = *this / b; }
  Tps& operator+=(double b);
  Tps& operator-=(double b) { return *this += -b; }
  Tps& operator*=(double b);
  Tps& operator/=(double b) { return *this *= 1.0 / b; }

  friend Tps operator+(Tps a, const Tps& b) { return a += b; }
  friend Tps operator-(Tps a, const Tps& b) { return a -= b; }
  friend Tps operator+(Tps a, double b) { return a += b; }
  friend Tps operator+(double b, Tps a) { return a += b; }
  friend Tps operator-(Tps a, double b) { return a -= b; }
  friend Tps operator-(double b, const Tps& a) { return -a + b; }
  friend Tps operator*(Tps a, double b) { return a *= b; }
  friend Tps operator*(double b, Tps a) { return a *= b; }
  friend Tps operator/(Tps a, double b) { return a /= b; }
  friend Tps operator/(double b, const Tps& a) { return inverse(a) * b; }
  friend Tps operator/(const Tps& a, const Tps& b) { return a * inverse(b); }
  friend Tps operator*(const Tps& a, const Tps& b);
  Tps operator-() const {
    Tps r = *this;
    for (int i = 0; i < r.top; ++i) r.c[i] = -r.c[i];
    return r;
  }

  /// 1/a, sqrt(a): from the Taylor series of 1/(a0 + d), sqrt(a0 + d) in the nilpotent
  /// part d = a - a0 (a0 must not be zero, resp. must be positive).
  friend Tps inverse(const Tps& a);
  friend Tps sqrt(const Tps& a);

  // Comparisons: of the constant parts (the design point).
  friend bool operator<(const Tps& a, const Tps& b) { return a.constant() < b.constant(); }
  friend bool operator>(const Tps& a, const Tps& b) { return a.constant() > b.constant(); }
  friend bool operator<=(const Tps& a, const Tps& b) { return a.constant() <= b.constant(); }
  friend bool operator>=(const Tps& a, const Tps& b) { return a.constant() >= b.constant(); }
  friend bool operator<(const Tps& a, double b) { return a.constant() < b; }
  friend bool operator>(const Tps& a, double b) { return a.constant() > b; }
  friend bool operator<=(const Tps& a, double b) { return a.constant() <= b; }
  friend bool operator>=(const Tps& a, double b) { return a.constant() >= b; }
};

// The steppers' vocabulary (core/simd.hpp) for a Tps.
inline Tps vabs(const Tps& a) { return Tps(std::abs(a.constant())); }
inline Tps vmax(const Tps& a, const Tps& b) { return a.constant() < b.constant() ? b : a; }
inline Tps vsqrt(const Tps& a) { return sqrt(a); }
/// The stage iteration's convergence measure: the largest term at the radius
/// tpsa::kNormRadius, max_i |c_i| r^deg(i), so that every coefficient has converged to
/// round-off of what it contributes inside that radius (a plain largest coefficient would
/// let large high-order coefficients hide unconverged linear ones).
Tps vnorm(const Tps& a);
inline bool vfinite(const Tps& a) {
  for (int i = 0; i < a.top; ++i)
    if (!std::isfinite(a.c[i])) return false;
  return true;
}
inline Tps select(bool m, const Tps& a, const Tps& b) { return m ? a : b; }
inline void assign_where(bool m, Tps& x, const Tps& v) {
  if (m) x = v;
}
template <class F>
inline Tps apply_where(bool m, const Tps& x, const Tps& fallback, F&&) {
  if (!m) return fallback;
  throw tpsa::SeriesError("map mode: a library function at a value outside its series' range (constant part " +
                          std::to_string(x.constant()) + ")");
}
}  // namespace sextant
