#pragma once
// How a beam's particles go round its ring in the turn loop: element by element
// (ElementPusher, the tracker's own lanes) or by the Taylor maps of the ring's static
// stretches (RingMap, maps/ring_map.hpp). The loop sees only this interface, so map mode
// lives above the loop, and each beam of a run may go round its own ring with its own
// pusher.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "sextant/core/particles.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {

class Pusher {
 public:
  virtual ~Pusher() = default;
  /// Once, before the first turn: the pieces the loop tracks end at `cuts` (element
  /// indices after which observers look at the beam, ascending, the last the ring's size).
  virtual void plan(const Ring&, const std::vector<std::size_t>& /*cuts*/) {}
  /// Lanes through elements [first, last) (consecutive cuts) of turn `turn` (0-based): a
  /// lane lost on the way leaves `alive` and gets the element index in lost_element[lane].
  virtual void track(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, std::size_t first, std::size_t last,
                     int64_t turn, const TrackOptions& opt, int32_t* lost_element) const = 0;
  /// After every turn (`turns_done` of them; `last`: the run's last): what in the ring
  /// changed since prepare() that this pusher would track with stale constants ("" when
  /// nothing). The loop ends the run with that as an InputError.
  virtual std::string stale(const Ring& ring, int64_t turns_done, bool last) const = 0;
  /// Once, after plan and before the first turn of this run (a resume's first turn
  /// included): particles [first, last) of `beam` as they start.
  virtual void start(const Ring&, const Particles& /*beam*/, std::size_t /*first*/, std::size_t /*last*/,
                     const TrackOptions&) {}
  /// After every turn, after the observers: follow what they changed (knobs).
  virtual void update(const Ring&) {}
  /// After every turn: why this pusher cannot go on ("" when it can; map mode: a particle
  /// left the maps' validated domain). The loop ends the run with that as an InputError.
  virtual std::string refuse() const { return ""; }
};

/// Element by element (track_lanes): the whole ring checked for staleness every turn.
class ElementPusher final : public Pusher {
 public:
  void track(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, std::size_t first, std::size_t last,
             int64_t turn, const TrackOptions& opt, int32_t* lost_element) const override {
    track_lanes(ring, p, alive, first, last, turn, opt, lost_element);
  }
  std::string stale(const Ring& ring, int64_t, bool) const override { return ring.stale(0, ring.elements.size()); }
};
}  // namespace sextant
