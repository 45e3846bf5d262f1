#pragma once
// The per-turn record of a run: beam means at the polarimeter every turn and, every
// `stride` turns, each particle's s_x, s_s, x and delta (run.h5). An observer.
#include <cstdint>
#include <vector>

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

class TurnRecord : public Observer {
 public:
  /// stride = 0: no per-particle record.
  TurnRecord(const Kinematics& kin, int64_t stride, int64_t turns);
  void start(TurnContext& ctx) override { sample(ctx); }
  void turn(TurnContext& ctx) override { sample(ctx); }
  void transfer(Archive& a) override;

  std::vector<TurnSample> turn_means;  // every turn, turn 0 (injection) first
  ParticleRecord record;
  // The beam-mean y summed over the samples (the vertical orbit at the polarimeter).
  double sum_mean_y = 0.0;
  int64_t mean_y_samples = 0;

 private:
  void sample(TurnContext& ctx);
  Kinematics kin_;
};
}  // namespace sextant
