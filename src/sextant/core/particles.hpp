#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sextant/core/simd.hpp"

namespace sextant {

/// One particle's full state as the steppers see it (held in registers inside the
/// element loop). Canonical phase space in the curvilinear frame, normalised by p0:
///   x, y       transverse positions (m); x radially outward, y up
///   px, py     transverse momenta P_x/p0, P_y/p0
///   tau        s/beta0 - c t (m): positive = ahead of the reference particle
///   ptau       (E_total - E0)/(p0 c), E_total = kinetic + rest + q*phi: conserved in static fields
///   s          spin unit vector (s_x, s_y, s_s) in the local frame
/// t_ref is the absolute time offset of the reference particle is not stored: the
/// tracker knows the turn.
/// ParticleStateT<Lanes> holds kLanes particles, one per SIMD lane (core/simd.hpp).
template <class V>
struct ParticleStateT {
  V x = 0, px = 0, y = 0, py = 0, tau = 0, ptau = 0;
  V sx = 0, sy = 0, ss = 1;
};
using ParticleState = ParticleStateT<double>;

/// p = q in the lanes where m holds.
template <class V>
inline void assign_where(const mask_t<V>& m, ParticleStateT<V>& p, const ParticleStateT<V>& q) {
  if (all(m)) {
    p = q;
    return;
  }
  using P = ParticleStateT<V>;
  for (auto f : {&P::x, &P::px, &P::y, &P::py, &P::tau, &P::ptau, &P::sx, &P::sy, &P::ss}) assign_where(m, p.*f, q.*f);
}

/// One lane of a ParticleStateT<Lanes>, read and written as a particle.
inline ParticleState lane(const ParticleStateT<Lanes>& p, int l) {
  return {p.x[l], p.px[l], p.y[l], p.py[l], p.tau[l], p.ptau[l], p.sx[l], p.sy[l], p.ss[l]};
}
inline void set_lane(ParticleStateT<Lanes>& p, int l, const ParticleState& s) {
  p.x[l] = s.x;
  p.px[l] = s.px;
  p.y[l] = s.y;
  p.py[l] = s.py;
  p.tau[l] = s.tau;
  p.ptau[l] = s.ptau;
  p.sx[l] = s.sx;
  p.sy[l] = s.sy;
  p.ss[l] = s.ss;
}

/// lost_element of a particle lost between turns to a single scattering on the residual
/// gas (no element): particles.csv names it "residual gas".
inline constexpr int32_t kLostToGas = -2;

/// Beam as a struct of arrays (one contiguous column per coordinate), the layout for
/// SIMD and for threads over particles. Lost particles keep their last state and are
/// flagged with the turn and element index where they were lost.
struct Particles {
  std::vector<double> x, px, y, py, tau, ptau, sx, sy, ss;
  std::vector<uint8_t> lost;
  std::vector<int64_t> lost_turn;
  std::vector<int32_t> lost_element;

  std::size_t size() const { return x.size(); }
  void resize(std::size_t n) {
    for (auto* v : {&x, &px, &y, &py, &tau, &ptau, &sx, &sy, &ss}) v->assign(n, 0.0);
    ss.assign(n, 1.0);
    lost.assign(n, 0);
    lost_turn.assign(n, -1);
    lost_element.assign(n, -1);
  }
  /// Calls f(mine, theirs) for each array of this beam and of `o`, in one order.
  template <class F>
  void each_array(const Particles& o, F&& f) {
    for (auto m : {&Particles::x, &Particles::px, &Particles::y, &Particles::py, &Particles::tau, &Particles::ptau,
                   &Particles::sx, &Particles::sy, &Particles::ss})
      f(this->*m, o.*m);
    f(lost, o.lost);
    f(lost_turn, o.lost_turn);
    f(lost_element, o.lost_element);
  }
  /// Appends every particle of `o` (a second beam behind the first).
  void append(const Particles& o) {
    each_array(o, [](auto& mine, const auto& theirs) { mine.insert(mine.end(), theirs.begin(), theirs.end()); });
  }
  /// Sets this beam (of its size) to particles [first, first + size()) of `o`.
  void copy_from(const Particles& o, std::size_t first) {
    const auto n = static_cast<std::ptrdiff_t>(size()), f = static_cast<std::ptrdiff_t>(first);
    each_array(o, [&](auto& mine, const auto& theirs) { std::copy(theirs.begin() + f, theirs.begin() + f + n, mine.begin()); });
  }
  ParticleState get(std::size_t i) const { return {x[i], px[i], y[i], py[i], tau[i], ptau[i], sx[i], sy[i], ss[i]}; }
  void set(std::size_t i, const ParticleState& p) {
    x[i] = p.x;
    px[i] = p.px;
    y[i] = p.y;
    py[i] = p.py;
    tau[i] = p.tau;
    ptau[i] = p.ptau;
    sx[i] = p.sx;
    sy[i] = p.sy;
    ss[i] = p.ss;
  }
};
}  // namespace sextant
