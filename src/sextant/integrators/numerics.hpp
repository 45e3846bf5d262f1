#pragma once
// Numerical honesty: the steppers count, per lane (so per particle, whatever the lane
// width or thread), every step whose stage iteration did not converge and every step
// that fell back from the simplified-Newton matrix to plain fixed-point iteration. The
// counters are per thread; the turn loop sums them over threads (and run_beam over
// ranks) into summary.json.
#include <cstdint>

namespace sextant {
struct NumericsCounters {
  // Steps that ended at the iteration limit with the correction above round-off.
  uint64_t nonconverged_steps = 0;
  // Steps whose iteration stopped improving while the correction was still far above
  // round-off (more than kStallTolerance times the size of the terms in the slopes).
  uint64_t stalled_steps = 0;
  // Steps integrated without the element's Newton matrix although it has one (a stale
  // cache: the element's steps or stages changed since prepare; or no Jacobian could be
  // formed on the design orbit).
  uint64_t newton_fallbacks = 0;
  NumericsCounters& operator+=(const NumericsCounters& o) {
    nonconverged_steps += o.nonconverged_steps;
    stalled_steps += o.stalled_steps;
    newton_fallbacks += o.newton_fallbacks;
    return *this;
  }
  NumericsCounters operator-(const NumericsCounters& o) const {
    return {nonconverged_steps - o.nonconverged_steps, stalled_steps - o.stalled_steps,
            newton_fallbacks - o.newton_fallbacks};
  }
  uint64_t total() const { return nonconverged_steps + stalled_steps + newton_fallbacks; }
};
/// Relative size of a correction below which a stalled iteration counts as converged.
/// Round-off in the stage slopes is a few ulp (2.2e-16) of the largest term in them: in
/// a bend the centripetal and electric terms, of size h = 1/R, cancel to the small slope
/// of an off-axis particle, so the floor is ~1e-16 h, not 1e-16 times the slope (on the
/// paper's ring, stalls end at corrections of 1e-17 to 5e-17 1/m with h = 0.019 1/m
/// and slopes of 1e-7 to 2e-5). The threshold is 1e-12 of (slopes + |h|): a margin of
/// about 400 over that floor, and an iteration that stopped at 1e-12 is still flagged.
constexpr double kStallTolerance = 1e-12;

/// This thread's counters (the steppers add to them).
inline thread_local NumericsCounters numerics_counters;
}  // namespace sextant
