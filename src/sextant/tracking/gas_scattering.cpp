#include "sextant/tracking/gas_scattering.hpp"

#include <cmath>


namespace sextant {

void GasScattering::turn(TurnContext& ctx) {
  Particles& beam = ctx.beam();
  const uint64_t turn = static_cast<uint64_t>(ctx.turn);
  for (std::size_t i = 0; i < beam.size(); ++i) {
    if (beam.lost[i]) continue;
    const GasDraws d = gas_draws(s_.seed, i, turn);
    ParticleState p = beam.get(i);
    p.px += s_.kick_x * d.normal[0];
    p.py += s_.kick_y * d.normal[1];
    p.ptau -= s_.energy_loss;
    beam.set(i, p);
    if (d.uniform < s_.loss_probability) {
      beam.lost[i] = 1;
      beam.lost_turn[i] = ctx.turn - 1;  // lost in the turn just done
      beam.lost_element[i] = kLostToGas;
    }
  }
}
}  // namespace sextant
