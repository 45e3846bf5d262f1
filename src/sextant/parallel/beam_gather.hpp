#pragma once
// MPI: each rank tracks its block of particles; this observer, first in the list, makes
// the beam complete on every rank after each turn (what the observers after it read:
// spin and losses every turn, x and ptau on the record's turns) and at the end (all).
#include <cstdint>

#include "sextant/parallel/comm.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {
class BeamGather : public Observer {
 public:
  /// record_stride: also gather x and ptau every this many turns (0 = never).
  BeamGather(const Comm& comm, int64_t record_stride) : comm_(comm), stride_(record_stride) {}
  void turn(TurnContext& ctx) override {
    Particles& b = ctx.beam();
    // Every rank gets every particle's spin, so the sums that follow run over all
    // particles in index order on every rank: the same bits as one rank, and the same
    // control-system inputs everywhere.
    for (auto* v : {&b.sx, &b.sy, &b.ss}) comm_.allgather_blocks(*v);
    comm_.allgather_blocks(b.lost);
    if (stride_ > 0 && ctx.turn % stride_ == 0)
      for (auto* v : {&b.x, &b.ptau}) comm_.allgather_blocks(*v);
  }
  void finish(TurnContext& ctx) override {
    Particles& b = ctx.beam();
    for (auto* v : {&b.x, &b.px, &b.y, &b.py, &b.tau, &b.ptau, &b.sx, &b.sy, &b.ss}) comm_.allgather_blocks(*v);
    comm_.allgather_blocks(b.lost);
    comm_.allgather_blocks(b.lost_turn);
    comm_.allgather_blocks(b.lost_element);
  }

 private:
  const Comm& comm_;
  int64_t stride_;
};
}  // namespace sextant
