#pragma once
// The RF system's noise in the turn loop (physics/rf_noise.hpp): the turn's phase offset
// and relative voltage error, which the cavities add (TrackContext). Phase and amplitude
// noise are pure functions of the turn; the frequency noise enters as the sum of df/f over
// the turns before (each cavity's phase moves by 2 pi h times it), a running sum this
// observer advances after every turn and keeps in the checkpoints, so a resumed run has
// the same bits.
#include <cstdint>

#include "sextant/physics/rf_noise.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

struct RfNoiseTurn {
  double phase = 0;          // rad, added to every cavity's phase
  double amplitude = 0;      // every cavity's voltage times (1 + amplitude)
  double frequency_sum = 0;  // sum of df/f over the turns before: a cavity's phase moves by 2 pi h times it
};

class RfNoise : public Observer {
 public:
  explicit RfNoise(const RfNoiseSettings& s) : s_(s), now_(compute(0)) {}
  const RfNoiseSettings& settings() const { return s_; }
  /// The noise of turn `turn` (0-based, the turn being tracked). With frequency noise,
  /// `turn` must not precede the turn this observer has advanced to (std::logic_error).
  /// Thread-safe: it only reads (the turn advanced to: computed once, by advance).
  RfNoiseTurn at(int64_t turn) const;
  /// The sum of the frequency noise's df/f over the turns before turn `turn`.
  double frequency_sum(int64_t turn) const;
  void turn(TurnContext& ctx) override { advance(ctx.turn); }
  void transfer(Archive& a) override;
  /// Advances the running sum to the start of turn `turn` (from one thread, between turns).
  void advance(int64_t turn);

 private:
  double frequency(int64_t turn) const;  // df/f of turn `turn`
  RfNoiseTurn compute(int64_t turn) const;
  RfNoiseSettings s_;
  int64_t turn_ = 0;     // the running sum is at the start of this turn
  double sum_ = 0.0;     // sum_{n < turn_} df/f_n
  RfNoiseTurn now_;      // compute(turn_)
};
}  // namespace sextant
