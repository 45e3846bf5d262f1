#pragma once
#include <cmath>
#include <string>
#include <vector>

#include "sextant/core/constants.hpp"
#include "sextant/elements/params.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/physics/kinematics.hpp"
#include "sextant/physics/thomas_bmt.hpp"

namespace sextant {
/// Thin RF cavity: delta(ptau) = (q V/(p0 c)) (1 + a_n) sin(phi),
///   phi = phi_s + 2 pi h ((df/f) n + sum_{m<n} y_m) + phi_n - omega_RF tau / c,
/// with f_RF = h f_rev (1 + df/f), n the turn, and a_n, phi_n, y_n the RF system's
/// amplitude, phase and frequency noise (TrackContext; 0 without ring.rf.noise; the
/// frequency noise's change of omega_RF, y_n omega_RF tau / c, left out). (A particle with tau < 0 arrives late
/// and sees a later phase.) The stable phase phi_s is pi above transition (slip factor
/// > 0: the falling zero crossing) and 0 below; NaN means "choose from the slip
/// factor", which Ring set-up does from the tracker's own optics.
/// The longitudinal gap field also turns the spin (same thin-field kick as a
/// deflector edge).
struct RFCavity {
  static constexpr const char* kind = "rf_cavity";
  static constexpr const char* madx_keyword = "RFCAVITY";
  static constexpr const char* doc = "thin RF cavity (energy kick and the spin kick of its gap field)";
  std::string name;
  bool enabled = true;
  double voltage = 0.0;           // peak voltage V in volts
  double harmonic = 1.0;          // harmonic number h (> 0)
  double frequency_offset = 0.0;  // relative RF frequency error df/f
  double phase = std::nan("");    // stable phase phi_s (rad); NaN: from the slip factor

  static const std::vector<Param<RFCavity>>& params() {
    using R = RFCavity;
    static const std::vector<Param<R>> p = {
        {{"voltage", "V", "peak voltage", ParamSpec::Real, 0.0, 0.0, 1e12, false, true},
         [](const R& e) { return e.voltage; }, [](R& e, double v) { e.voltage = v; }},
        {{"harmonic", "1", "harmonic number h: f_RF = h f_rev (1 + df/f)", ParamSpec::Integer, 1.0, 1.0, 1e9, false, true},
         [](const R& e) { return e.harmonic; }, [](R& e, double v) { e.harmonic = v; }},
        {{"frequency_offset", "1", "relative RF frequency error df/f", ParamSpec::Real, 0.0, -0.5, 0.5},
         [](const R& e) { return e.frequency_offset; }, [](R& e, double v) { e.frequency_offset = v; }},
        {{"phase", "rad", "stable phase phi_s (default: pi above transition, 0 below, from the slip factor)",
          ParamSpec::Real, std::nan(""), -1e3, 1e3},
         [](const R& e) { return e.phase; }, [](R& e, double v) { e.phase = v; }},
        {{"enabled", "", "cavity on", ParamSpec::Boolean, 1.0, 0, 1}, [](const R& e) { return e.enabled ? 1.0 : 0.0; },
         [](R& e, double v) { e.enabled = v != 0.0; }},
    };
    return p;
  }
  struct Cache {
    double kick = 0.0;         // q V/(p0 c)
    double wave_number = 0.0;  // omega_RF/c in 1/m
    double phase_s = 0.0;
  };
  void prepare(const PrepareContext& c, Cache& k) const {
    const double pc = c.reference.p0_MeV * 1e6;
    k.kick = c.reference.species.charge * voltage / pc;
    k.wave_number = constants::two_pi * harmonic * (1.0 + frequency_offset) * c.reference.beta0 / c.circumference;
    k.phase_s = std::isnan(phase) ? constants::pi : phase;
  }
};

template <class V>
inline mask_t<V> push(const Prepared<RFCavity>& prf, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  const RFCavity& rf = prf.e;
  if (!rf.enabled || prf.c.kick == 0.0) return active;
  // 2 pi h ((df/f) n + the frequency noise's sum of df/f) reduced modulo 2 pi before use
  // so that long runs keep precision.
  const double cycles = rf.harmonic * rf.frequency_offset * static_cast<double>(c.turn) + rf.harmonic * c.rf_frequency_sum;
  const double drift_phase = 6.283185307179586477 * (cycles - std::floor(cycles));
  const V phi = prf.c.phase_s + drift_phase + c.rf_phase_noise - prf.c.wave_number * p.tau;
  const V sin_phi = apply_where(mask_t<V>(true), phi, phi, [](double a) { return std::sin(a); });
  const V eps_before = mechanical_energy(c.kin, p.ptau, V(0.0));
  p.ptau += prf.c.kick * (1.0 + c.rf_amplitude_noise) * sin_phi;
  if (c.spin)
    rotate_spin(p,
                longitudinal_field_spin_kick(c.kin, p.px, p.py, eps_before, mechanical_energy(c.kin, p.ptau, V(0.0))));
  return active;
}
}  // namespace sextant
