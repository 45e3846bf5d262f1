#pragma once
// A counter-based random generator: the numbers for a key (seed, a, b) are a pure
// function of the key (splitmix64 over it, then Box-Muller), so a stochastic process
// that draws by (particle, turn) or (row, index) gives the same bits on any thread
// count, lane grouping, rank split or resume, without a stream to carry.
#include <cmath>
#include <cstdint>

#include "sextant/core/constants.hpp"

namespace sextant {

inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Two standard normals and one number in [0, 1) for the key (seed, a, b).
struct CounterDraws {
  double normal[2];
  double uniform;
};
inline CounterDraws counter_draws(uint64_t seed, uint64_t a, uint64_t b) {
  const auto unit = [](uint64_t x) { return static_cast<double>(x >> 11) * 0x1.0p-53; };  // [0, 1)
  const uint64_t key = splitmix64(splitmix64(splitmix64(seed) ^ a) ^ b);
  const uint64_t u = splitmix64(key), v = splitmix64(u), w = splitmix64(v);
  // Box-Muller on (0, 1] x [0, 1).
  const double r = std::sqrt(-2.0 * std::log(1.0 - unit(u))), phi = constants::two_pi * unit(v);
  return {{r * std::cos(phi), r * std::sin(phi)}, unit(w)};
}
}  // namespace sextant
