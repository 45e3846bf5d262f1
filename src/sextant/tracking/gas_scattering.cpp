#include "sextant/tracking/gas_scattering.hpp"

#include <cmath>

#include "sextant/core/constants.hpp"

namespace sextant {

namespace {
uint64_t splitmix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
double unit(uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; }  // [0, 1)
}  // namespace

GasDraws gas_draws(uint64_t seed, uint64_t particle, uint64_t turn) {
  const uint64_t key = splitmix(splitmix(splitmix(seed) ^ particle) ^ turn);
  const uint64_t a = splitmix(key), b = splitmix(a), c = splitmix(b);
  // Box-Muller on (0, 1] x [0, 1).
  const double r = std::sqrt(-2.0 * std::log(1.0 - unit(a))), phi = constants::two_pi * unit(b);
  return {{r * std::cos(phi), r * std::sin(phi)}, unit(c)};
}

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
      ++lost_;
    }
  }
}
}  // namespace sextant
