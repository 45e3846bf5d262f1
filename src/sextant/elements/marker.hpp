#pragma once
#include <string>
#include <vector>

#include "sextant/elements/params.hpp"
#include "sextant/elements/track_context.hpp"

namespace sextant {
/// Zero-length marker (the polarimeter location when named so).
struct Marker {
  static constexpr const char* kind = "marker";
  static constexpr const char* madx_keyword = "MARKER";
  static constexpr const char* doc = "zero-length marker";
  std::string name;
  static const std::vector<Param<Marker>>& params() {
    static const std::vector<Param<Marker>> p;
    return p;
  }
  struct Cache {};
  void prepare(const PrepareContext&, Cache&) const {}
};
template <class V>
inline mask_t<V> push(const Prepared<Marker>&, const TrackContext&, ParticleStateT<V>&, mask_t<V> active) {
  return active;
}

/// Zero-length beam monitor: the run records the beam means of the orbit and the spin
/// here after every turn (run.h5 /monitors/NAME).
struct Monitor {
  static constexpr const char* kind = "monitor";
  static constexpr const char* madx_keyword = "MONITOR";
  static constexpr const char* doc = "zero-length beam monitor: beam means of orbit and spin every turn";
  std::string name;
  static const std::vector<Param<Monitor>>& params() {
    static const std::vector<Param<Monitor>> p;
    return p;
  }
  struct Cache {};
  void prepare(const PrepareContext&, Cache&) const {}
};
template <class V>
inline mask_t<V> push(const Prepared<Monitor>&, const TrackContext&, ParticleStateT<V>&, mask_t<V> active) {
  return active;
}
}  // namespace sextant
