#pragma once
#include <string>

#include "sextant/elements/track_context.hpp"

namespace sextant {
/// Zero-length marker (the polarimeter location when named so).
struct Marker {
  std::string name;
  double length = 0.0;
};
template <class V>
inline mask_t<V> push(const Marker&, const TrackContext&, ParticleStateT<V>&, mask_t<V> active) {
  return active;
}
}  // namespace sextant
