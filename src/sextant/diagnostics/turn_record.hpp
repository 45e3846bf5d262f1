#pragma once
// The per-turn record of a run: beam means at the polarimeter (every turn, or every
// turn_stride turns in a run longer than kMaxTurnSamples turns, so that the memory does
// not grow with the storage time) and, every `stride` turns, each particle's s_x, s_s, x
// and delta (run.h5). What the summary needs from every turn (the <s_x> drift fit, the
// last turn's means) is accumulated online. An observer.
#include <cstdint>
#include <vector>

#include "sextant/diagnostics/linear_fit.hpp"
#include "sextant/physics/kinematics.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

/// Beam means at the polarimeter after a turn.
struct TurnSample {
  double time, mean_sx, mean_sy, mean_ss;
};

/// Per-particle data every record_stride turns (row-major: record r, particle i).
struct ParticleRecord {
  int64_t stride = 0;
  std::vector<int64_t> turns;
  std::vector<double> sx, ss, x, delta;  // delta = dp/p0 where the potential is zero
};

/// Most beam-mean samples a run keeps (32 MiB; 4 s of storage on the paper's ring at
/// every turn).
inline constexpr int64_t kMaxTurnSamples = int64_t{1} << 20;
/// Turns per kept beam-mean sample for a run of `turns` turns: 1 up to kMaxTurnSamples
/// samples, else the smallest stride that keeps at most that many.
inline int64_t turn_stride_for(int64_t turns, int64_t most = kMaxTurnSamples) {
  return turns + 1 <= most ? 1 : turns / most + 1;
}

class TurnRecord : public Observer {
 public:
  /// stride = 0: no per-particle record. fit_start: the time (s) from which the <s_x>
  /// drift fit takes the turns.
  TurnRecord(const Kinematics& kin, int64_t stride, int64_t turns, double fit_start = 0.0);
  void start(TurnContext& ctx) override { sample(ctx); }
  void turn(TurnContext& ctx) override { sample(ctx); }
  void transfer(Archive& a) override;

  std::vector<TurnSample> turn_means;  // every turn_stride turns, turn 0 (injection) first
  int64_t turn_stride = 1;
  TurnSample last{0, 0, 0, 0};         // the last turn's
  OnlineLinearFit drift;               // <s_x> against time over every turn from fit_start
  ParticleRecord record;
  // The beam-mean y summed over the samples (the vertical orbit at the polarimeter).
  double sum_mean_y = 0.0;
  int64_t mean_y_samples = 0;

 private:
  void sample(TurnContext& ctx);
  Kinematics kin_;
  double fit_start_ = 0.0;
  int64_t turns_ = 0;
};
}  // namespace sextant
