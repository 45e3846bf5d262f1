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
/// b = q B/p0 (both in 1/m). Components in the local frame (x, y, s). The longitudinal
/// magnetic field bs is read only from fields that declare one (has_longitudinal_b).
template <class V>
struct FieldValueT {
  V u = 0, ex = 0, ey = 0, es = 0, bx = 0, by = 0, bs = 0;
};
using FieldValue = FieldValueT<double>;

/// f = g in the lanes where m holds.
template <class V>
inline void assign_where(const mask_t<V>& m, FieldValueT<V>& f, const FieldValueT<V>& g) {
  using F = FieldValueT<V>;
  for (auto c : {&F::u, &F::ex, &F::ey, &F::es, &F::bx, &F::by, &F::bs}) assign_where(m, f.*c, g.*c);
}

/// Mechanical energy over p0 c: eps = 1/beta0 + ptau - u (the potential has taken its
/// share of the total energy), so gamma = eps / b.
template <class V>
inline V mechanical_energy(const Kinematics& k, const V& ptau, const V& u) {
  return k.inv_beta0 + ptau - u;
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
