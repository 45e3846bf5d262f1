#include "sextant/tracking/tracker.hpp"

#include <cmath>

namespace sextant {

int track_elements(const Ring& ring, ParticleState& p, std::size_t first, std::size_t last, int64_t turn,
                   const TrackOptions& opt) {
  TrackContext ctx{ring.kinematics(), opt.spin, turn};
  const double ap = ring.aperture;
  for (std::size_t i = first; i < last; ++i) {
    const Element& el = ring.elements[i];
    if (!opt.rf && std::holds_alternative<RFCavity>(el)) continue;
    const bool ok = std::visit([&](const auto& e) { return push(e, ctx, p); }, el);
    if (!ok || !(std::abs(p.x) <= ap) || !(std::abs(p.y) <= ap) || !std::isfinite(p.tau) || !std::isfinite(p.px) ||
        !std::isfinite(p.py))
      return static_cast<int>(i);
  }
  return -1;
}
}  // namespace sextant
