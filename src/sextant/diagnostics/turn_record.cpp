#include "sextant/diagnostics/turn_record.hpp"

#include "sextant/core/serialize.hpp"

namespace sextant {

TurnRecord::TurnRecord(const Kinematics& kin, int64_t stride, int64_t turns, double fit_start)
    : turn_stride(turn_stride_for(turns)), kin_(kin), fit_start_(fit_start), turns_(turns) {
  record.stride = stride;
  turn_means.reserve(static_cast<std::size_t>(turns / turn_stride) + 1);
}

void TurnRecord::sample(TurnContext& ctx) {
  const double* s = ctx.mean_spin();
  last = {ctx.time, s[0], s[1], s[2]};
  if (ctx.turn % turn_stride == 0) turn_means.push_back(last);
  if (ctx.time >= fit_start_) drift.add(ctx.time, s[0]);
  {
    const Particles& b = ctx.beam();
    double y = 0.0;
    std::size_t alive = 0;
    for (std::size_t i = ctx.first(); i < ctx.last(); ++i)
      if (!b.lost[i]) {
        y += b.y[i];
        ++alive;
      }
    if (alive > 0) {
      sum_mean_y += y / static_cast<double>(alive);
      ++mean_y_samples;
    }
  }
  if (record.stride > 0 && ctx.turn % record.stride == 0) {
    const Particles& beam = ctx.beam();
    if (record.turns.empty()) {
      // Every row the run will hold, at once: grown row by row, the copies of the
      // reallocations and their page faults cost the loop a tenth of its time.
      const std::size_t rows = static_cast<std::size_t>(turns_ / record.stride) + 2;
      record.turns.reserve(rows);
      for (auto* v : {&record.sx, &record.ss, &record.x, &record.delta}) v->reserve(rows * (ctx.last() - ctx.first()));
    }
    record.turns.push_back(ctx.turn);
    for (std::size_t i = ctx.first(); i < ctx.last(); ++i) {
      record.sx.push_back(beam.sx[i]);
      record.ss.push_back(beam.ss[i]);
      record.x.push_back(beam.x[i]);
      record.delta.push_back(delta_from_ptau(kin_, beam.ptau[i]));
    }
  }
}

void TurnRecord::transfer(Archive& a) {
  a.vec(turn_means);
  a.pod(last);
  a.pod(drift);
  a.pod(sum_mean_y);
  a.pod(mean_y_samples);
  a.vec(record.turns);
  for (auto* v : {&record.sx, &record.ss, &record.x, &record.delta}) a.vec(*v);
  if (a.reading()) {
    const std::size_t rows = record.turns.size(), cells = record.sx.size();
    bool ok = record.ss.size() == cells && record.x.size() == cells && record.delta.size() == cells;
    ok = ok && (rows == 0 ? cells == 0 : cells % rows == 0);
    if (!ok) throw InputError("checkpoint: the per-particle record is inconsistent (rows and columns)");
  }
}
}  // namespace sextant
