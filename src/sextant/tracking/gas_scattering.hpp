#pragma once
// Residual-gas scattering applied between turns (docs/theory.md, "Residual gas"): after
// every turn each particle gets a Gaussian angle kick in x and y (multiple Coulomb
// scattering over the turn), loses the turn's mean energy (Bethe), and is lost with the
// probability of one scattering beyond the ring's acceptance angle. The random numbers
// come from a counter-based generator keyed by (seed, particle, turn), so the kicks do not
// depend on threads, lanes, ranks or a resume.
#include <cstdint>

#include "sextant/core/counter_random.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

struct GasScatteringSettings {
  double angle_rms = 0;          // rad per plane per turn, of the gas the turn crosses
  // The kick's rms per plane: angle_rms sqrt(<beta>/beta(0)), so that a kick at the
  // ring's start gives the emittance growth of scattering spread round the ring.
  double kick_x = 0, kick_y = 0;
  double energy_loss = 0;        // ptau lost per turn (Delta E / (p0 c))
  double loss_probability = 0;   // per turn: single scattering beyond the acceptance angle
  uint64_t seed = 1;
};

class GasScattering : public Observer {
 public:
  explicit GasScattering(const GasScatteringSettings& s) : s_(s) {}
  void turn(TurnContext& ctx) override;
  const GasScatteringSettings& settings() const { return s_; }

 private:
  GasScatteringSettings s_;
};

/// The generator the kicks use: the counter-based draws for (seed, particle, turn).
using GasDraws = CounterDraws;
inline GasDraws gas_draws(uint64_t seed, uint64_t particle, uint64_t turn) { return counter_draws(seed, particle, turn); }
}  // namespace sextant
