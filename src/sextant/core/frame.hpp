#pragma once
// A beam's own frame against the lab frame (docs/theory.md, "Two beams"). Every beam is
// tracked in its own frame: x radially outward, s along its own motion, y = s x x. The
// clockwise beam's frame is the lab's (y up); the counter-clockwise beam goes round the
// ring's mirror image (Ring::counter_rotating, a rotation by pi about the radial axis),
// so its y and s_y point down. One rule turns a vertical quantity (y, p_y, s_y, a
// vertical spin rate, a vertical closed orbit) between the two, the same both ways; the
// beam builder, the polarimeter's means, the results, the monitors and `sextant optics`
// all use it.
namespace sextant {
struct Frame {
  bool counter_rotating = false;
  static constexpr Frame cw() { return Frame{false}; }
  static constexpr Frame ccw() { return Frame{true}; }
  /// "cw" or "ccw": the beam's direction as summary.json, particles.csv and run.h5 name it.
  constexpr const char* direction() const { return counter_rotating ? "ccw" : "cw"; }
  /// A vertical quantity from the beam's frame into the lab's, or back: 0.0 - v in the
  /// counter-rotating frame (0.0 - v, not -v: a zero stays +0).
  constexpr double vertical(double v) const { return counter_rotating ? 0.0 - v : v; }
  /// A vertical deviation from `centre` (a closed orbit's y or p_y) turned the same way:
  /// centre - (v - centre) in the counter-rotating frame.
  constexpr double vertical_about(double v, double centre) const {
    return counter_rotating ? centre - (v - centre) : v;
  }
};
}  // namespace sextant
