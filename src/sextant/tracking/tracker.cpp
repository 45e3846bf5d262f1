#include "sextant/tracking/tracker.hpp"

#include <cmath>

#include "sextant/tracking/rf_noise.hpp"

namespace sextant {
namespace {
template <class V>
void track_range(const Ring& ring, const std::vector<PreparedElement>& elements, ParticleStateT<V>& p,
                 mask_t<V>& alive, std::size_t first, std::size_t last, int64_t turn, const TrackOptions& opt,
                 int32_t* lost_element) {
  TrackContext ctx{ring.kinematics(), opt.spin, turn};
  if (opt.rf_noise) {
    const RfNoiseTurn noise = opt.rf_noise->at(turn);
    ctx.rf_phase_noise = noise.phase;
    ctx.rf_amplitude_noise = noise.amplitude;
    ctx.rf_frequency_sum = noise.frequency_sum;
  }
  const double ap = ring.aperture;
  for (std::size_t i = first; i < last; ++i) {
    const PreparedElement& el = elements[i];
    if (!opt.rf && std::holds_alternative<Prepared<RFCavity>>(el)) continue;
    ParticleStateT<V> q = p;
    const mask_t<V> ok = std::visit([&](const auto& e) { return push(e, ctx, q, alive); }, el);
    assign_where(ok, p, q);
    const mask_t<V> good = ok && orbit_kept(q, ap);
    const mask_t<V> lost = alive && !good;
    if (any(lost)) {
      mark_lost(lost, static_cast<int32_t>(i), alive, lost_element);
      if (!any(alive)) return;
    }
  }
}
}  // namespace

int track_elements(const Ring& ring, ParticleState& p, std::size_t first, std::size_t last, int64_t turn,
                   const TrackOptions& opt) {
  bool alive = true;
  int32_t where = -1;
  if (last > ring.elements.size() || first > last) throw InputError("track_elements: element range beyond the ring");
  track_range(ring, ring.prepared(first, last), p, alive, first, last, turn, opt, &where);
  return alive ? -1 : where;
}

void track_turn_lanes(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, int64_t turn,
                      const TrackOptions& opt, int32_t* lost_element) {
  track_range(ring, ring.prepared_unchecked(), p, alive, 0, ring.elements.size(), turn, opt, lost_element);
}

void track_lanes(const Ring& ring, ParticleStateT<Lanes>& p, LaneMask& alive, std::size_t first, std::size_t last,
                 int64_t turn, const TrackOptions& opt, int32_t* lost_element) {
  track_range(ring, ring.prepared_unchecked(), p, alive, first, last, turn, opt, lost_element);
}
}  // namespace sextant
