#pragma once
#include <string>

#include "sextant/elements/track_context.hpp"

namespace sextant {
/// Zero-length marker (the polarimeter location when named so).
struct Marker {
  std::string name;
  double length = 0.0;
};
inline bool push(const Marker&, const TrackContext&, ParticleState&) { return true; }
}  // namespace sextant
