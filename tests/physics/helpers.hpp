#pragma once
#include <cmath>

#include "sextant/core/constants.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant::test_helpers {
/// A ring of `n` identical bends (no straights) of radius R around a full circle.
template <class Bend>
Ring bend_ring(const Reference& ref, int n, double R, Bend proto) {
  Ring ring;
  ring.reference = ref;
  ring.elements.push_back(Marker{"polarimeter"});
  proto.length = constants::two_pi * R / n;
  proto.radius = R;
  for (int i = 0; i < n; ++i) ring.elements.push_back(proto);
  ring.prepare();
  return ring;
}

/// In-plane spin angle advanced over one turn, accumulated element by element
/// (theta = atan2(s_x, s_s), unwrapped), for a particle starting with s = s_hat.
inline double turn_spin_angle(const Ring& ring, ParticleState p, bool rf = false) {
  double total = 0.0;
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    const double before = std::atan2(p.sx, p.ss);
    track_elements(ring, p, i, i + 1, 0, TrackOptions{true, rf});
    total += std::remainder(std::atan2(p.sx, p.ss) - before, constants::two_pi);
  }
  return total;
}
}  // namespace sextant::test_helpers
