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
  if (rates.empty()) return std::numeric_limits<double>::quiet_NaN();  // no rate: undefined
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
  SpinRateFit fit(beam, T0, st.fit_start, st.rate_fit, st.tau_drift_per_turn,
                  constants::two_pi * st.synchrotron_frequency);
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
  // Layout: magic, fingerprint, payload size, payload checksum, then the payload (the
  // turn, the particle count, the whole state after that turn in one order for writing
  // and reading: the beam, every observer's state, the ring's strengths).
  static constexpr uint64_t kMagic = 0x33304B4354584553ull;  // "SEXTCK03"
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
    w.pod(ctx.turn);
    w.pod<uint64_t>(n);
    Archive a(w);
    transfer(a);
    ring.save_state(w);
    Writer h;
    h.pod(kMagic);
    h.pod(st.fingerprint);
    h.pod<uint64_t>(w.data().size());
    h.pod(fnv1a(w.data()));
    return h.data() + w.data();
  };
  int64_t start_turn = 0;
  if (st.resume) {
    Reader head(*st.resume);
    uint64_t magic = 0, fingerprint = 0, size = 0, sum = 0, nn = 0;
    head.pod(magic);
    if (magic != kMagic) throw InputError("checkpoint: not a sextant checkpoint (or from another version)");
    head.pod(fingerprint);
    head.pod(size);
    head.pod(sum);
    const std::string_view payload = std::string_view(*st.resume).substr(4 * sizeof(uint64_t));
    if (size != payload.size() || fnv1a(payload) != sum)
      throw InputError("checkpoint: corrupt (its checksum or size does not match its content)");
    if (fingerprint != st.fingerprint)
      throw InputError(
          "checkpoint: written by a different scenario or ring (its fingerprint differs from the run directory's "
          "scenario.yaml and ring): resume only with the files it was written with");
    Reader r(payload);
    r.pod(start_turn);
    r.pod(nn);
    if (nn != n || start_turn < 0 || start_turn > st.turns)
      throw InputError("checkpoint: the beam or the run length differs from the scenario's");
    Archive a(r);
    transfer(a);
    ring.load_state(r);
    if (!r.done()) throw InputError("checkpoint: trailing data");
    if (record.record.sx.size() != record.record.turns.size() * n)
      throw InputError("checkpoint: the per-particle record does not match the beam");
    // The beam must be a state the tracker could have written.
    const auto ne = static_cast<int32_t>(ring.elements.size());
    for (std::size_t i = 0; i < n; ++i) {
      const std::string who = "checkpoint: particle " + std::to_string(i) + ": ";
      if (beam.lost[i] > 1) throw InputError(who + "lost flag is neither 0 nor 1");
      if (beam.lost[i]) {
        if (beam.lost_element[i] < 0 || beam.lost_element[i] >= ne)
          throw InputError(who + "lost at element " + std::to_string(beam.lost_element[i]) + ", not one of the ring's " +
                           std::to_string(ne));
        if (beam.lost_turn[i] < 0 || beam.lost_turn[i] > start_turn)
          throw InputError(who + "lost at turn " + std::to_string(beam.lost_turn[i]) + ", outside 0.." +
                           std::to_string(start_turn));
        continue;
      }
      for (const auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau, &beam.sx, &beam.sy, &beam.ss})
        if (!std::isfinite((*v)[i])) throw InputError(who + "a coordinate or spin component is not finite");
      const double s2 = beam.sx[i] * beam.sx[i] + beam.sy[i] * beam.sy[i] + beam.ss[i] * beam.ss[i];
      if (std::abs(s2 - 1.0) > 1e-6) throw InputError(who + "the spin is not a unit vector");
    }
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
  res.fit_synchrotron_periods = fit.window_periods;
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.turns = turns_done;
  res.duration = static_cast<double>(turns_done) * T0;
  std::vector<double> rates, vrates;
  double P[3] = {0, 0, 0};
  std::size_t alive = 0;
  for (std::size_t i = 0; i < n; ++i) {
    auto& pr = res.particles[i];
    pr.spin_rate = fit_rate[i];
    pr.spin_rate_error = fit_error[i];
    pr.sx_rate = fit_sx[i];
    pr.vertical_spin_rate = fit.vertical_rate[i];
    pr.sx = beam.sx[i];
    pr.sy = beam.sy[i];
    pr.ss = beam.ss[i];
    if (beam.lost[i]) {
      pr.lost = true;
      pr.lost_turn = beam.lost_turn[i];
      const auto e = static_cast<std::size_t>(beam.lost_element[i]);
      pr.lost_element = e < ring.elements.size() ? element_name(ring.elements[e]) : "?";
      ++res.lost;
      continue;
    }
    bool finite = std::isfinite(pr.sx) && std::isfinite(pr.sy) && std::isfinite(pr.ss);
    for (const auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau})
      finite = finite && std::isfinite((*v)[i]);
    if (!finite) {
      ++res.nonfinite;
      continue;
    }
    ++alive;
    P[0] += pr.sx;
    P[1] += pr.sy;
    P[2] += pr.ss;
    if (std::isfinite(pr.spin_rate)) rates.push_back(pr.spin_rate);
    if (std::isfinite(pr.vertical_spin_rate)) vrates.push_back(pr.vertical_spin_rate);
  }
  if (alive > 0) {
    const double a = static_cast<double>(alive);
    res.polarization = std::sqrt(P[0] * P[0] + P[1] * P[1] + P[2] * P[2]) / a;
    res.inplane_polarization = std::sqrt(P[0] * P[0] + P[2] * P[2]) / a;
  }
  // Mean and rms over the particles with a fitted rate (left NaN when there is none).
  auto mean_rms = [](const std::vector<double>& x, double& mean, double& rms) {
    if (x.empty()) return;
    double m = 0;
    for (double r : x) m += r;
    m /= static_cast<double>(x.size());
    double v = 0;
    for (double r : x) v += (r - m) * (r - m);
    mean = m;
    rms = std::sqrt(v / static_cast<double>(x.size()));
  };
  mean_rms(rates, res.spin_rate_mean, res.spin_rate_rms);
  mean_rms(vrates, res.vertical_spin_rate_mean, res.vertical_spin_rate_rms);
  res.spin_coherence_time = spin_coherence_time(rates);
  res.final_sextupole_strength = ring.has_knob("sextupole.strength") ? ring.knob("sextupole.strength") : 0.0;
  return res;
}
}  // namespace sextant
