#include "sextant/run/beam_run.hpp"

#include <algorithm>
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

namespace {
// One beam of a two-beam run (or the counter-rotating beam alone): its own observers
// (spin-rate fit, turn record, monitors) see only its particles, as a beam of their
// own, through a copy made when they are called. Their per-particle hook runs here,
// after the turn, on the particles that survived it (the same calls, in the same
// order per particle, as from the loop's workers).
class BeamView : public Observer {
 public:
  BeamView(Ring& ring, std::size_t first, std::size_t last, std::vector<Observer*> inner)
      : first_(first), inner_(std::move(inner)), ctx_(ring, sub_, nullptr) {
    sub_.resize(last - first);
    for (Observer* o : inner_) watched_.push_back(o->elements());
  }
  void start(TurnContext& ctx) override {
    sync(ctx);
    for (Observer* o : inner_) o->start(ctx_);
  }
  void turn(TurnContext& ctx) override {
    sync(ctx);
    for (std::size_t i = 0; i < sub_.size(); ++i)
      if (!sub_.lost[i])
        for (Observer* o : inner_) o->particle(i, ctx.turn, sub_);
    for (Observer* o : inner_) o->turn(ctx_);
  }
  std::vector<std::size_t> elements() const override {
    std::vector<std::size_t> e;
    for (const auto& w : watched_) e.insert(e.end(), w.begin(), w.end());
    return e;
  }
  void at_element(std::size_t element, TurnContext& ctx) override {
    sync(ctx);
    for (std::size_t k = 0; k < inner_.size(); ++k)
      if (std::find(watched_[k].begin(), watched_[k].end(), element) != watched_[k].end())
        inner_[k]->at_element(element, ctx_);
  }
  void finish(TurnContext& ctx) override {
    sync(ctx);
    for (Observer* o : inner_) o->finish(ctx_);
  }
  void transfer(Archive& a) override {
    for (Observer* o : inner_) o->transfer(a);
  }
  const Particles& beam() const { return sub_; }

 private:
  void sync(TurnContext& ctx) {
    sub_.copy_from(ctx.beam(), first_);
    ctx_.new_turn(ctx.turn, ctx.time);
    ctx_.total_turns = ctx.total_turns;
  }
  std::size_t first_;
  std::vector<Observer*> inner_;
  std::vector<std::vector<std::size_t>> watched_;  // each inner observer's elements (asked once)
  Particles sub_;
  TurnContext ctx_;
};

// One beam's per-particle results and beam figures from its fit and its particles
// [first, first + out.particles.size()) of `beam`.
void summarize_beam(RunResult& res, const Particles& beam, std::size_t first, const SpinRateFit& fit,
                    const Ring& ring) {
  res.fit_synchrotron_periods = fit.window_periods;
  std::vector<double> rates, vrates;
  double P[3] = {0, 0, 0};
  std::size_t alive = 0;
  for (std::size_t k = 0; k < res.particles.size(); ++k) {
    const std::size_t i = first + k;
    auto& pr = res.particles[k];
    pr.spin_rate = fit.rate[k];
    pr.spin_rate_error = fit.rate_error[k];
    pr.sx_rate = fit.sx_rate[k];
    pr.vertical_spin_rate = fit.vertical_rate[k];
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
}

// The counter-rotating beam tracked in its own frame (y down) into the lab frame (y
// and s_y up): y, py, s_y and everything fitted to them change sign.
void to_lab_frame(RunResult& r) {
  for (auto& p : r.particles) {
    p.y0 = 0.0 - p.y0;
    p.py0 = 0.0 - p.py0;
    p.sy = 0.0 - p.sy;
    p.vertical_spin_rate = 0.0 - p.vertical_spin_rate;
  }
  for (auto& m : r.turn_means) m.mean_sy = 0.0 - m.mean_sy;
  r.last_turn.mean_sy = 0.0 - r.last_turn.mean_sy;
  for (auto& m : r.monitors)
    for (auto* v : {&m.y, &m.py, &m.sy})
      for (double& x : *v) x = 0.0 - x;
  r.mean_y = 0.0 - r.mean_y;
  r.vertical_spin_rate_mean = 0.0 - r.vertical_spin_rate_mean;  // (the rms and |P| do not change)
}
}  // namespace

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
  // The beams: one (every particle round `ring`), or two (the second from second_first
  // on, round second_ring). Each beam's fit, record and monitors see that beam alone;
  // the counter-rotating beam's through a view (BeamView) that its results then turn
  // into the lab frame.
  const bool two = st.second_ring != nullptr;
  const bool views = two || st.counter_rotating;
  if (views && multi)
    throw InputError(
        "beam.direction: the counter-rotating beam (ccw, both) runs on one MPI rank (threads parallelise it)");
  if (two && (st.second_first == 0 || st.second_first >= n || st.second_ring->elements.size() != ring.elements.size()))
    throw InputError("two beams: the counter-rotating beam must be a non-empty tail of the beam, on a ring as long");
  const std::size_t split = two ? st.second_first : n;
  struct BeamObservers {
    Ring* ring;
    std::size_t first, last;
    bool counter;
    Particles part;  // the beam's injected particles (fit set-up), a copy
    std::unique_ptr<SpinRateFit> fit;
    std::unique_ptr<TurnRecord> record;
    std::unique_ptr<MonitorRecord> monitors;
    std::unique_ptr<BeamView> view;
  };
  std::vector<BeamObservers> beams;
  beams.push_back({&ring, 0, split, st.counter_rotating, {}, nullptr, nullptr, nullptr, nullptr});
  if (two) beams.push_back({st.second_ring, split, n, true, {}, nullptr, nullptr, nullptr, nullptr});
  for (auto& b : beams) {
    const std::size_t m = b.last - b.first;
    if (views) {
      b.part.resize(m);
      b.part.copy_from(beam, b.first);
    }
    b.fit = std::make_unique<SpinRateFit>(views ? b.part : beam, T0, st.fit_start, st.rate_fit, st.tau_drift_per_turn,
                                          constants::two_pi * st.synchrotron_frequency);
    b.record = std::make_unique<TurnRecord>(b.ring->kinematics(), st.record_stride, st.turns, st.fit_start);
    b.monitors = std::make_unique<MonitorRecord>(*b.ring);
  }
  CheckpointObserver checkpoint(st.checkpoint_interval, st.write_checkpoint, st.stop);
  ProgressObserver progress(st.progress, st.turns);
  std::vector<Observer*> observers;
  if (gather) observers.push_back(gather.get());
  for (auto& b : beams) {
    std::vector<Observer*> own = {b.fit.get(), b.record.get()};
    if (!b.monitors->empty()) own.push_back(b.monitors.get());
    if (views) {
      b.view = std::make_unique<BeamView>(*b.ring, b.first, b.last, own);
      observers.push_back(b.view.get());
    } else {
      for (Observer* o : own) observers.push_back(o);
    }
  }
  for (Observer* o : st.observers) observers.push_back(o);
  observers.push_back(&checkpoint);
  observers.push_back(&progress);

  TurnContext ctx(ring, beam, st.comm);
  ctx.total_turns = st.turns;
  if (views || st.polarimeter_last != 0) {
    const std::size_t pl = st.polarimeter_last == 0 ? n : std::min(st.polarimeter_last, n);
    ctx.set_polarimeter(std::min(st.polarimeter_first, pl), pl, st.counter_rotating ? 0 : split);
  }
  // Layout: magic, fingerprint, payload size, payload checksum, then the payload (the
  // turn, the particle count, the whole state after that turn in one order for writing
  // and reading: the beam, every observer's state, the ring's strengths).
  static constexpr uint64_t kMagic = 0x35304B4354584553ull;  // "SEXTCK05"
  // Map mode: each ring's maps, planned by the turn loop; their knob boxes are part of
  // the state (a resume rebuilds the maps in the same boxes, so the same bits).
  std::unique_ptr<RingMap> map1, map2;
  std::vector<double> centres1, centres2;
  if (st.map) {
    map1 = std::make_unique<RingMap>(*st.map);
    if (two) map2 = std::make_unique<RingMap>(*st.map);
  }
  auto transfer = [&](Archive& a) {
    if (map1) {
      if (!a.reading()) {
        centres1 = map1->centres();
        if (map2) centres2 = map2->centres();
      }
      a.vec(centres1);
      if (map2) a.vec(centres2);
    }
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
    if (two) st.second_ring->save_state(w);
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
    if (two) st.second_ring->load_state(r);
    if (!r.done()) throw InputError("checkpoint: trailing data");
    for (const auto& b : beams)
      if (b.record->record.sx.size() != b.record->record.turns.size() * (b.last - b.first))
        throw InputError("checkpoint: the per-particle record does not match the beam");
    // The beam must be a state the tracker could have written.
    const auto ne = static_cast<int32_t>(ring.elements.size());
    for (std::size_t i = 0; i < n; ++i) {
      const std::string who = "checkpoint: particle " + std::to_string(i) + ": ";
      if (beam.lost[i] > 1) throw InputError(who + "lost flag is neither 0 nor 1");
      if (beam.lost[i]) {
        if (beam.lost_element[i] < 0 || beam.lost_element[i] >= ne)
          throw InputError(who + "lost at element " + std::to_string(beam.lost_element[i]) +
                           ", not one of the ring's " + std::to_string(ne));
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
  if (st.resume && map1) {
    // The boxes the interrupted run had.
    auto resumed = [&](std::unique_ptr<RingMap>& m, const std::vector<double>& c) {
      MapSettings ms = m->settings();
      if (c.size() != ms.knobs.size()) throw InputError("checkpoint: its map knob boxes do not match the scenario's");
      ms.knob_centre = c;
      m = std::make_unique<RingMap>(ms);
    };
    resumed(map1, centres1);
    if (map2) resumed(map2, centres2);
  }
  LoopSettings loop;
  loop.map = map1.get();
  loop.second_map = map2.get();
  loop.turns = st.turns;
  loop.start = start_turn;
  loop.threads = threads;
  loop.adaptive_threads = st.threads <= 0;  // the default: all cores, or 1 where that is faster
  if (multi) std::tie(loop.first, loop.last) = st.comm->block(n);
  if (two) {
    loop.second_ring = st.second_ring;
    loop.second_first = split;
  }
  ctx.new_turn(start_turn, static_cast<double>(start_turn) * T0);
  const int64_t turns_done = ctx.alive() == 0 ? start_turn : run_turns(ring, beam, loop, observers, ctx);
  for (Observer* o : observers) o->finish(ctx);
  res.interrupted = checkpoint.interrupted;
  res.numerics = ctx.numerics;
  res.threads_used = ctx.threads_used.empty() ? std::to_string(threads) : ctx.threads_used;
  if (map1) {
    MapStats ms = map1->stats();
    if (map2) {
      const MapStats& o = map2->stats();
      ms.builds += o.builds;
      ms.rebuilds_knob += o.rebuilds_knob;
      ms.rebuilds_ring += o.rebuilds_ring;
      ms.build_seconds += o.build_seconds;
      ms.numerics += o.numerics;
    }
    res.map = ms;
  }
  if (multi) {
    std::vector<double> c = {static_cast<double>(res.numerics.nonconverged_steps),
                             static_cast<double>(res.numerics.stalled_steps),
                             static_cast<double>(res.numerics.newton_fallbacks)};
    st.comm->allreduce_sum(c);
    res.numerics = {static_cast<uint64_t>(c[0]), static_cast<uint64_t>(c[1]), static_cast<uint64_t>(c[2])};
  }
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.turns = turns_done;
  res.duration = static_cast<double>(turns_done) * T0;
  res.final_sextupole_strength = ring.has_knob("sextupole.strength") ? ring.knob("sextupole.strength") : 0.0;
  // Each beam's results from its own observers and particles.
  const std::vector<ParticleResult> injected = std::move(res.particles);
  for (std::size_t k = 0; k < beams.size(); ++k) {
    BeamObservers& b = beams[k];
    RunResult* out = &res;
    if (k > 0) {
      res.second = std::make_shared<RunResult>();
      out = res.second.get();
      out->turns = res.turns;
      out->duration = res.duration;
      out->wall_seconds = res.wall_seconds;
      out->threads = res.threads;
      out->interrupted = res.interrupted;
      out->numerics = res.numerics;
      out->threads_used = res.threads_used;
      out->resumed_from = res.resumed_from;
      out->final_sextupole_strength = res.final_sextupole_strength;
    }
    out->direction = b.counter ? "ccw" : "cw";
    out->particles.assign(injected.begin() + static_cast<std::ptrdiff_t>(b.first),
                          injected.begin() + static_cast<std::ptrdiff_t>(b.last));
    out->turn_means = std::move(b.record->turn_means);
    out->turn_stride = b.record->turn_stride;
    out->last_turn = b.record->last;
    out->sx_drift = b.record->drift.slope();
    out->record = std::move(b.record->record);
    out->monitors = std::move(b.monitors->series);
    if (b.record->mean_y_samples > 0)
      out->mean_y = b.record->sum_mean_y / static_cast<double>(b.record->mean_y_samples);
    summarize_beam(*out, beam, b.first, *b.fit, *b.ring);
    if (b.counter) to_lab_frame(*out);
  }
  return res;
}
}  // namespace sextant