#pragma once
// Lanes of particles for the trackers. Every stepper is written once, as a template over
// the number type V: V = double tracks one particle, V = Lanes tracks `kLanes` particles
// at once in SIMD registers (std::experimental::simd, libstdc++'s Parallelism TS v2;
// kLanes = 8 with AVX-512, 4 with AVX2, 2 with SSE2). Only element-wise operations
// act on Lanes, and every data-dependent branch (the stage iteration's convergence test,
// a particle lost) is taken per lane with a mask, so a particle's result never depends
// on which particles share its register: the same bits as tracking it alone with the
// same V.
#include <cmath>
#include <experimental/simd>
#include <type_traits>

// Forces inlining of the small per-lane kernels: a call passes 64-byte vectors through memory.
#define SEXTANT_INLINE inline __attribute__((always_inline))

namespace sextant {
namespace stdx = std::experimental;
#ifdef SEXTANT_LANES
using Lanes = stdx::simd<double, stdx::simd_abi::deduce_t<double, SEXTANT_LANES>>;
#else
using Lanes = stdx::native_simd<double>;
#endif
using LaneMask = Lanes::mask_type;
inline constexpr int kLanes = static_cast<int>(Lanes::size());

template <class V>
struct MaskOf {
  using type = bool;
};
template <>
struct MaskOf<Lanes> {
  using type = LaneMask;
};
template <class V>
using mask_t = typename MaskOf<V>::type;

inline bool any(bool m) { return m; }
inline bool any(const LaneMask& m) { return stdx::any_of(m); }
inline bool all(bool m) { return m; }
inline bool all(const LaneMask& m) { return stdx::all_of(m); }
inline int count(bool m) { return m ? 1 : 0; }
inline int count(const LaneMask& m) { return stdx::popcount(m); }

/// m ? a : b per lane.
inline double select(bool m, double a, double b) { return m ? a : b; }
inline Lanes select(const LaneMask& m, const Lanes& a, const Lanes& b) {
  Lanes r = b;
  stdx::where(m, r) = a;
  return r;
}
/// x = v where m.
inline void assign_where(bool m, double& x, double v) {
  if (m) x = v;
}
inline void assign_where(const LaneMask& m, Lanes& x, const Lanes& v) { stdx::where(m, x) = v; }

inline double vmax(double a, double b) { return std::max(a, b); }
SEXTANT_INLINE Lanes vmax(const Lanes& a, const Lanes& b) {
  Lanes r = a;
  stdx::where(a < b, r) = b;
  return r;
}
inline double vabs(double a) { return std::abs(a); }
inline Lanes vabs(const Lanes& a) { return stdx::abs(a); }
/// The size a convergence test measures: |a| (a truncated power series: its largest coefficient, maps/tpsa.hpp).
inline double vnorm(double a) { return std::abs(a); }
inline Lanes vnorm(const Lanes& a) { return stdx::abs(a); }
inline bool vfinite(double a) { return std::isfinite(a); }
inline LaneMask vfinite(const Lanes& a) { return stdx::isfinite(a); }
inline double vsqrt(double a) { return std::sqrt(a); }
inline Lanes vsqrt(const Lanes& a) { return stdx::sqrt(a); }

/// f applied to the lanes where m holds (a scalar library function on a rare path).
template <class F>
inline double apply_where(bool m, double x, double fallback, F&& f) {
  return m ? f(x) : fallback;
}
template <class F>
inline Lanes apply_where(const LaneMask& m, const Lanes& x, Lanes fallback, F&& f) {
  for (int l = 0; l < kLanes; ++l)
    if (m[l]) fallback[l] = f(static_cast<double>(x[l]));
  return fallback;
}

/// log1p(z), vectorisable, given w = z/(2+z): 2 atanh(w) from its series for |z| <= 1/64
/// (truncation below 1e-21 relative; about 2 ulp), std::log1p(z) elsewhere. The
/// deflector potential needs it at z = x/R ~ 1e-3.
template <class V>
SEXTANT_INLINE V log1p_from_atanh_argument(const V& w, const V& z) {
  const V w2 = w * w;
  V r = 2.0 * w * (1.0 + w2 * (1.0 / 3.0 + w2 * (1.0 / 5.0 + w2 * (1.0 / 7.0 + w2 * (1.0 / 9.0)))));
  const auto big = vabs(z) > 1.0 / 64.0;
  if (any(big)) r = apply_where(big, z, r, [](double a) { return std::log1p(a); });
  return r;
}
}  // namespace sextant
