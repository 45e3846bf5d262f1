#pragma once
// The beam at injection, every `every` turns and at the end (output.openpmd: beam.h5).
// An observer; its snapshots travel in checkpoints, so a resumed run's file is whole.
#include <cstdint>
#include <utility>
#include <vector>

#include "sextant/core/particles.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {
/// One snapshot of the beam: after `turn` turns (0 = injection), at time `time` (s).
struct BeamSnapshot {
  int64_t turn = 0;
  double time = 0.0;
  Particles beam;
  std::vector<double> deltas;  // each particle's delta label (the run's), written when given
};

class BeamSnapshots : public Observer {
 public:
  /// `deltas`: each particle's delta label, kept with every snapshot.
  BeamSnapshots(int64_t every, std::vector<double> deltas) : every_(every), deltas_(std::move(deltas)) {}
  void start(TurnContext& ctx) override { take(ctx); }
  void turn(TurnContext& ctx) override {
    if (every_ > 0 && ctx.turn % every_ == 0) take(ctx);
  }
  void finish(TurnContext& ctx) override {
    if (snapshots_.empty() || snapshots_.back().turn != ctx.turn) take(ctx);
  }
  void transfer(Archive& a) override {
    uint64_t n = snapshots_.size();
    a.pod(n);
    a.check_count(n, 16, "beam snapshots");
    if (a.reading()) snapshots_.assign(n, {});
    for (auto& s : snapshots_) {
      a.pod(s.turn);
      a.pod(s.time);
      Particles& b = s.beam;
      for (auto* v : {&b.x, &b.px, &b.y, &b.py, &b.tau, &b.ptau, &b.sx, &b.sy, &b.ss}) a.vec(*v);
      a.vec(b.lost);
      a.vec(b.lost_turn);
      a.vec(b.lost_element);
      a.vec(s.deltas);
    }
  }
  const std::vector<BeamSnapshot>& snapshots() const { return snapshots_; }

 private:
  void take(TurnContext& ctx) { snapshots_.push_back({ctx.turn, ctx.time, ctx.beam(), deltas_}); }
  int64_t every_;
  std::vector<double> deltas_;
  std::vector<BeamSnapshot> snapshots_;
};
}  // namespace sextant
