#include "sextant/run/beam_run.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <tuple>

#include "sextant/core/error.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/io/checkpoint.hpp"
#include "sextant/parallel/beam_gather.hpp"
#include "sextant/parallel/comm.hpp"
#include "sextant/tracking/progress.hpp"
#ifdef _OPENMP
#include <omp.h>
#endif

namespace sextant {

double spin_coherence_time(const std::vector<double>& rates) {
  if (rates.size() < 2) return std::numeric_limits<double>::infinity();
  double m = 0;
  for (double r : rates) m += r;
  m /= static_cast<double>(rates.size());
  double v = 0;
  for (double r : rates) v += (r - m) * (r - m);
  const double rms = std::sqrt(v / static_cast<double>(rates.size()));
  return rms > 0 ? 1.0 / rms : std::numeric_limits<double>::infinity();
}

int resolve_threads(int threads) {
  // The schema's limit for tracking.threads; more would only exhaust the OpenMP runtime
  // (it crashed at 1e5 threads).
  if (threads > kMaxThreads)
    throw InputError("threads: " + std::to_string(threads) + " is more than " + std::to_string(kMaxThreads) +
                     " (0 = every core)");
#ifdef _OPENMP
  return threads <= 0 ? omp_get_max_threads() : threads;
#else
  (void)threads;
  return 1;
#endif
}

RunResult run_beam(Ring& ring, Particles& beam, const std::vector<double>& deltas, const RunSettings& st) {
  const std::size_t n = beam.size();
  RunResult res;
  res.turns = st.turns;
  const double T0 = ring.revolution_period();
  res.duration = static_cast<double>(st.turns) * T0;
  res.particles.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& pr = res.particles[i];
    pr.delta = deltas[i];
    pr.x0 = beam.x[i];
    pr.px0 = beam.px[i];
    pr.y0 = beam.y[i];
    pr.py0 = beam.py[i];
  }
  const int threads = resolve_threads(st.threads);
  res.threads = threads;
  const auto wall0 = std::chrono::steady_clock::now();
  const bool multi = st.comm && st.comm->size() > 1;

  // The observers, in the order they run after each turn.
  std::unique_ptr<BeamGather> gather;
  if (multi) gather = std::make_unique<BeamGather>(*st.comm, st.record_stride);
  SpinRateFit fit(beam, T0, st.fit_start, st.rate_fit, st.tau_drift_per_turn);
  TurnRecord record(ring.kinematics(), st.record_stride, st.turns);
  MonitorRecord monitors(ring);
  CheckpointObserver checkpoint(st.checkpoint_interval, st.write_checkpoint, st.stop);
  ProgressObserver progress(st.progress, st.turns);
  std::vector<Observer*> observers;
  if (gather) observers.push_back(gather.get());
  observers.push_back(&fit);
  observers.push_back(&record);
  if (!monitors.empty()) observers.push_back(&monitors);
  for (Observer* o : st.observers) observers.push_back(o);
  observers.push_back(&checkpoint);
  observers.push_back(&progress);

  TurnContext ctx(ring, beam, st.comm);
  ctx.total_turns = st.turns;
  static constexpr uint64_t kMagic = 0x32304B4354584553ull;  // "SEXTCK02"
  // The whole state after a turn, in one order for writing and reading: the beam, every
  // observer's state, the ring's strengths.
  auto transfer = [&](Archive& a) {
    for (auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau, &beam.sx, &beam.sy, &beam.ss})
      a.vec(*v);
    a.vec(beam.lost);
    a.vec(beam.lost_turn);
    a.vec(beam.lost_element);
    if (a.reading()) {
      for (const auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau, &beam.sx, &beam.sy, &beam.ss})
        if (v->size() != n) throw InputError("checkpoint: the beam differs from the scenario's");
      if (beam.lost.size() != n || beam.lost_turn.size() != n || beam.lost_element.size() != n)
        throw InputError("checkpoint: the beam differs from the scenario's");
    }
    a.pod(ctx.numerics);
    a.expect(observers.size(), "the set of observers (control, monitors, ramps)");
    for (Observer* o : observers) o->transfer(a);
  };
  ctx.snapshot_fn = [&]() {
    Writer w;
    w.pod(kMagic);
    w.pod(ctx.turn);
    w.pod<uint64_t>(n);
    Archive a(w);
    transfer(a);
    ring.save_state(w);
    return w.data();
  };
  int64_t start_turn = 0;
  if (st.resume) {
    Reader r(*st.resume);
    uint64_t magic = 0, nn = 0;
    r.pod(magic);
    if (magic != kMagic) throw InputError("not a sextant checkpoint (or from another version)");
    r.pod(start_turn);
    r.pod(nn);
    if (nn != n || start_turn < 0 || start_turn > st.turns)
      throw InputError("checkpoint: the beam or the run length differs from the scenario's");
    Archive a(r);
    transfer(a);
    ring.load_state(r);
    if (!r.done()) throw InputError("checkpoint: trailing data");
    res.resumed_from = start_turn;
  } else {
    ctx.new_turn(0, 0.0);
    for (Observer* o : observers) o->start(ctx);
  }
  LoopSettings loop;
  loop.turns = st.turns;
  loop.start = start_turn;
  loop.threads = threads;
  if (multi) std::tie(loop.first, loop.last) = st.comm->block(n);
  ctx.new_turn(start_turn, static_cast<double>(start_turn) * T0);
  const int64_t turns_done = ctx.alive() == 0 ? start_turn : run_turns(ring, beam, loop, observers, ctx);
  for (Observer* o : observers) o->finish(ctx);
  res.interrupted = checkpoint.interrupted;
  res.numerics = ctx.numerics;
  if (multi) {
    std::vector<double> c = {static_cast<double>(res.numerics.nonconverged_steps),
                             static_cast<double>(res.numerics.stalled_steps),
                             static_cast<double>(res.numerics.newton_fallbacks)};
    st.comm->allreduce_sum(c);
    res.numerics = {static_cast<uint64_t>(c[0]), static_cast<uint64_t>(c[1]), static_cast<uint64_t>(c[2])};
  }
  res.turn_means = std::move(record.turn_means);
  res.record = std::move(record.record);
  res.monitors = std::move(monitors.series);
  const std::vector<double>&fit_rate = fit.rate, &fit_error = fit.rate_error, &fit_sx = fit.sx_rate;
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.turns = turns_done;
  res.duration = static_cast<double>(turns_done) * T0;
  std::vector<double> rates;
  double P[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    auto& pr = res.particles[i];
    pr.spin_rate = fit_rate[i];
    pr.spin_rate_error = fit_error[i];
    pr.sx_rate = fit_sx[i];
    pr.sx = beam.sx[i];
    pr.sy = beam.sy[i];
    pr.ss = beam.ss[i];
    if (beam.lost[i]) {
      pr.lost = true;
      pr.lost_turn = beam.lost_turn[i];
      pr.lost_element = element_name(ring.elements[static_cast<std::size_t>(beam.lost_element[i])]);
      ++res.lost;
      continue;
    }
    rates.push_back(pr.spin_rate);
    P[0] += pr.sx;
    P[1] += pr.sy;
    P[2] += pr.ss;
  }
  if (!rates.empty()) {
    double m = 0;
    for (double r : rates) m += r;
    m /= static_cast<double>(rates.size());
    double v = 0;
    for (double r : rates) v += (r - m) * (r - m);
    res.spin_rate_mean = m;
    res.spin_rate_rms = std::sqrt(v / static_cast<double>(rates.size()));
    const double a = static_cast<double>(rates.size());
    res.polarization = std::sqrt(P[0] * P[0] + P[1] * P[1] + P[2] * P[2]) / a;
    res.inplane_polarization = std::sqrt(P[0] * P[0] + P[2] * P[2]) / a;
  }
  res.spin_coherence_time = spin_coherence_time(rates);
  res.final_sextupole_strength = ring.has_knob("sextupole.strength") ? ring.knob("sextupole.strength") : 0.0;
  return res;
}
}  // namespace sextant
