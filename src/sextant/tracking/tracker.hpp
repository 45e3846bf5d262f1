#pragma once
#include <cstdint>

#include "sextant/lattice/ring.hpp"

namespace sextant {

struct TrackOptions {
  bool spin = true;
  bool rf = true;  // false: cavities are skipped (4D optics, RF-off studies)
};

/// Tracks one particle through elements [first, last) of the ring. Returns -1, or the
/// index of the element where the particle was lost (no forward momentum, non-finite
/// coordinates, or outside the aperture).
int track_elements(const Ring& ring, ParticleState& p, std::size_t first, std::size_t last, int64_t turn,
                   const TrackOptions& opt);

/// One full turn from s = 0 (the polarimeter) back to s = 0.
inline int track_turn(const Ring& ring, ParticleState& p, int64_t turn, const TrackOptions& opt) {
  return track_elements(ring, p, 0, ring.elements.size(), turn, opt);
}
}  // namespace sextant
