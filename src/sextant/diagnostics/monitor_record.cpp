#include "sextant/diagnostics/monitor_record.hpp"

#include "sextant/core/serialize.hpp"
#include "sextant/parallel/comm.hpp"

namespace sextant {

MonitorRecord::MonitorRecord(const Ring& ring) {
  for (std::size_t i = 0; i < ring.elements.size(); ++i)
    if (const auto* m = std::get_if<Monitor>(&ring.elements[i])) series.push_back({m->name, i, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}});
}

std::vector<std::size_t> MonitorRecord::elements() const {
  std::vector<std::size_t> e;
  for (const auto& s : series) e.push_back(s.element);
  return e;
}

void MonitorRecord::at_element(std::size_t element, TurnContext& ctx) {
  Particles& b = ctx.beam();
  if (ctx.comm() && ctx.comm()->size() > 1) {
    // Each rank holds its block here: gather what the means need (index order on every rank).
    for (auto* v : {&b.x, &b.px, &b.y, &b.py, &b.ptau, &b.sx, &b.sy, &b.ss}) ctx.comm()->allgather_blocks(*v);
    ctx.comm()->allgather_blocks(b.lost);
  }
  const Kinematics kin = ctx.ring().kinematics();
  double m[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::size_t n = 0;
  for (std::size_t i = ctx.first(); i < ctx.last(); ++i) {
    if (b.lost[i]) continue;
    // delta where the potential is zero: monitors sit in field-free places (checked by
    // the ring builder only for the polarimeter; a monitor inside a field would see the
    // total-energy offset converted as if outside).
    const double v[8] = {b.x[i], b.px[i], b.y[i], b.py[i], delta_from_ptau(kin, b.ptau[i]), b.sx[i], b.sy[i], b.ss[i]};
    for (int k = 0; k < 8; ++k) m[k] += v[k];
    ++n;
  }
  if (n > 0)
    for (double& v : m) v /= static_cast<double>(n);
  for (auto& s : series) {
    if (s.element != element) continue;
    s.turn.push_back(static_cast<double>(ctx.turn + 1));
    std::vector<double>* cols[8] = {&s.x, &s.px, &s.y, &s.py, &s.delta, &s.sx, &s.sy, &s.ss};
    for (int k = 0; k < 8; ++k) cols[k]->push_back(m[k]);
    s.alive.push_back(static_cast<double>(n));
  }
}

void MonitorRecord::transfer(Archive& a) {
  a.expect(series.size(), "the number of monitors");
  for (auto& s : series)
    for (auto* v : {&s.turn, &s.x, &s.px, &s.y, &s.py, &s.delta, &s.sx, &s.sy, &s.ss, &s.alive}) {
      a.vec(*v);
      if (a.reading() && v->size() != s.turn.size())
        throw InputError("checkpoint: monitor '" + s.name + "' has columns of different lengths");
    }
}
}  // namespace sextant
