#pragma once
#include <cmath>
#include <string>

#include "sextant/elements/track_context.hpp"

namespace sextant {
/// Thin RF cavity: delta(ptau) = (q V/(p0 c)) sin(phi),
///   phi = phi_s + 2 pi h (df/f) n - omega_RF tau / c,
/// with f_RF = h f_rev (1 + df/f), n the turn. (A particle with tau < 0 arrives late
/// and sees a later phase.) The stable phase phi_s is pi above transition (slip factor
/// > 0: the falling zero crossing) and 0 below; NaN means "choose from the slip
/// factor", which Ring set-up does from the tracker's own optics.
/// The longitudinal gap field also turns the spin (same thin-field kick as a
/// deflector edge).
/// @param voltage           peak voltage V in volts
/// @param harmonic          harmonic number h (> 0)
/// @param frequency_offset  relative RF frequency error df/f
struct RFCavity {
  std::string name;
  bool enabled = true;
  double voltage = 0.0;
  double harmonic = 1.0;
  double frequency_offset = 0.0;
  double phase = std::nan("");
  // cached by Ring::prepare
  double kick = 0.0;       // q V/(p0 c)
  double wave_number = 0;  // omega_RF/c in 1/m
  double phase_s = 0.0;
};

template <class V>
inline mask_t<V> push(const RFCavity& rf, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  if (!rf.enabled || rf.kick == 0.0) return active;
  // 2 pi h (df/f) n reduced modulo 2 pi before use so that long runs keep precision.
  const double cycles = rf.harmonic * rf.frequency_offset * static_cast<double>(c.turn);
  const double drift_phase = 6.283185307179586477 * (cycles - std::floor(cycles));
  const V phi = rf.phase_s + drift_phase - rf.wave_number * p.tau;
  const V sin_phi = apply_where(mask_t<V>(true), phi, phi, [](double a) { return std::sin(a); });
  const V eps_before = mechanical_energy(c.kin, p.ptau, V(0.0));
  p.ptau += rf.kick * sin_phi;
  if (c.spin)
    rotate_spin(p,
                longitudinal_field_spin_kick(c.kin, p.px, p.py, eps_before, mechanical_energy(c.kin, p.ptau, V(0.0))));
  return active;
}
}  // namespace sextant
