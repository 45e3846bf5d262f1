#pragma once
// Beam monitors: at every Monitor element the beam means of the orbit and the spin,
// every turn (run.h5 /monitors/NAME). An observer that stops the beam at its elements.
#include <string>
#include <vector>

#include "sextant/tracking/observer.hpp"

namespace sextant {

/// One monitor's record: per turn (turn 1 first), the means over the particles not lost.
struct MonitorSeries {
  std::string name;
  std::size_t element = 0;
  std::vector<double> turn, x, px, y, py, delta, sx, sy, ss;  // m, P/p0, dp/p0, spin
  std::vector<double> alive;                                  // particles counted
};

class MonitorRecord : public Observer {
 public:
  /// Every Monitor element of the ring.
  explicit MonitorRecord(const Ring& ring);
  bool empty() const { return series.empty(); }
  std::vector<std::size_t> elements() const override;
  void at_element(std::size_t element, TurnContext& ctx) override;
  void transfer(Archive& a) override;
  std::vector<MonitorSeries> series;
};
}  // namespace sextant
