#pragma once
#include <cstdint>
#include <type_traits>

#include "sextant/lattice/ring.hpp"

namespace sextant {

class RfNoise;

struct TrackOptions {
  bool spin = true;
  bool rf = true;  // false: cavities are skipped (4D optics, RF-off studies)
  const RfNoise* rf_noise = nullptr;  // the RF system's noise (null: none)
};

/// Tracks one particle through elements [first, last) of the ring. Returns -1, or the
/// index of the element where the particle was lost (no forward momentum, non-finite
/// coordinates, or outside the aperture). A particle lost inside an element (no forward
/// momentum) keeps its state at that element's entrance; one outside the aperture its
/// state at the exit.
int track_elements(const Ring& ring, ParticleState& p, std::size_t first, std::size_t last, int64_t turn,
                   const TrackOptions& opt);

/// One full turn from s = 0 (the polarimeter) back to s = 0.
inline int track_turn(const Ring& ring, ParticleState& p, int64_t turn, const TrackOptions& opt) {
  return track_elements(ring, p, 0, ring.elements.size(), turn, opt);
}

/// (Throws InputError when the ring changed since prepare(): Ring::stale.)

/// The lanes whose orbit after a push is kept: inside the aperture (|x|, |y| <= aperture)
/// and finite. What element and map tracking both count as lost is the rest.
template <class V>
mask_t<V> orbit_kept(const ParticleStateT<V>& q, double aperture) {
  return vabs(q.x) <= aperture && vabs(q.y) <= aperture && vfinite(q.tau) && vfinite(q.px) && vfinite(q.py);
}

/// Marks the lanes in `lost` (none of them before) as lost at element `where`: they
/// leave `alive`, and lost_element[lane] (lost_element[0] for one particle) says where.
template <class M>
void mark_lost(const M& lost, int32_t where, M& alive, int32_t* lost_element) {
  if constexpr (std::is_same_v<M, bool>) {
    if (lost) lost_element[0] = where;
  } else {
    for (int l = 0; l < kLanes; ++l)
      if (lost[l]) lost_element[l] = where;
  }
  alive = alive && !lost;
}

/// One full turn of kLanes particles in SIMD lanes: the lanes in `alive` are tracked
/// (each exactly as track_turn would track it alone); a lane lost on the way leaves
/// `alive` and gets the element index in lost_element[lane].
void track_turn_lanes(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, int64_t turn,
                      const TrackOptions& opt, int32_t* lost_element);
/// The same through elements [first, last) only. These two do not check that the ring
/// is prepared (the turn loop checks it once per turn).
void track_lanes(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, std::size_t first, std::size_t last,
                 int64_t turn, const TrackOptions& opt, int32_t* lost_element);
}  // namespace sextant
