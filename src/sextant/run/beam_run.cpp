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
#include "sextant/maps/ring_map.hpp"
#include "sextant/optics/optics.hpp"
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
  if (threads > 0) return threads;
  // 0: OpenMP's count (every core, or OMP_NUM_THREADS), under the same limit.
  const int n = omp_get_max_threads();
  if (n > kMaxThreads)
    throw InputError("threads: OpenMP asks for " + std::to_string(n) + " (OMP_NUM_THREADS), more than " +
                     std::to_string(kMaxThreads) + ": set OMP_NUM_THREADS or tracking.threads lower");
  return n;
#else
  (void)threads;
  return 1;
#endif
}

namespace {
// One beam of a run of several (or the counter-rotating beam alone): its own observers
// (spin-rate fit, turn record, monitors) see only its particles, [first, last) of the
// loop's beam, through a context of their own over that range (no copy): the range's
// means in the beam's own frame, turned into the lab frame with the results. Their
// per-particle hook is called for the range's particles only.
class BeamView : public Observer {
 public:
  BeamView(Ring& ring, Particles& beam, std::size_t first, std::size_t last, std::vector<Observer*> inner)
      : first_(first), last_(last), inner_(std::move(inner)), ctx_(ring, beam, nullptr) {
    ctx_.set_range(first, last);
    ctx_.set_polarimeter(first, last);
    for (Observer* o : inner_) watched_.push_back(o->elements());
  }
  void start(TurnContext& ctx) override {
    sync(ctx);
    for (Observer* o : inner_) o->start(ctx_);
  }
  void particle(std::size_t i, int64_t turn, const Particles& beam) override {
    if (i < first_ || i >= last_) return;
    for (Observer* o : inner_) o->particle(i, turn, beam);
  }
  void turn(TurnContext& ctx) override {
    sync(ctx);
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

 private:
  void sync(TurnContext& ctx) {
    ctx_.new_turn(ctx.turn, ctx.time);
    ctx_.total_turns = ctx.total_turns;
  }
  std::size_t first_, last_;
  std::vector<Observer*> inner_;
  std::vector<std::vector<std::size_t>> watched_;  // each inner observer's elements (asked once)
  TurnContext ctx_;
};

// One beam's per-particle results and beam figures from its fit and its particles
// [first, first + out.particles.size()) of `beam`.
void summarize_beam(BeamResult& res, const Particles& beam, std::size_t first, const SpinRateFit& fit,
                    const Ring& ring) {
  res.fit_synchrotron_periods = fit.window_periods;
  res.vertical_fit_suspect = fit.vertical_fit_suspect;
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
    pr.vertical_spin_rate_error = fit.vertical_rate_error[k];
    pr.sx = beam.sx[i];
    pr.sy = beam.sy[i];
    pr.ss = beam.ss[i];
    if (beam.lost[i]) {
      pr.lost = true;
      pr.lost_turn = beam.lost_turn[i];
      const auto e = static_cast<std::size_t>(beam.lost_element[i]);
      pr.lost_element = beam.lost_element[i] == kLostToGas ? "residual gas"
                        : e < ring.elements.size()         ? element_name(ring.elements[e])
                                                           : "?";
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

// A beam tracked in its own frame into the lab frame (Frame::vertical): y, py, s_y and
// everything fitted to them. (The rms and |P| do not change.)
void to_lab_frame(BeamResult& r, Frame f) {
  if (!f.counter_rotating) return;
  for (auto& p : r.particles)
    for (double* v : {&p.y0, &p.py0, &p.sy, &p.vertical_spin_rate}) *v = f.vertical(*v);
  for (auto& m : r.turn_means) m.mean_sy = f.vertical(m.mean_sy);
  r.last_turn.mean_sy = f.vertical(r.last_turn.mean_sy);
  for (auto& m : r.monitors)
    for (auto* v : {&m.y, &m.py, &m.sy})
      for (double& x : *v) x = f.vertical(x);
  r.mean_y = f.vertical(r.mean_y);
  r.vertical_spin_rate_mean = f.vertical(r.vertical_spin_rate_mean);
}

// One beam of the run: its spec, its own observers (spin-rate fit, turn record,
// monitors), seen through a view when the run has more than one beam or a
// counter-rotating one, and its maps in map mode.
struct BeamRun {
  BeamSpec spec;
  std::unique_ptr<SpinRateFit> fit;
  std::unique_ptr<TurnRecord> record;
  std::unique_ptr<MonitorRecord> monitors;
  std::unique_ptr<BeamView> view;
  std::unique_ptr<RingMap> map;
  std::vector<double> centres;  // the map's knob box, in the checkpoint
  MapCounts before;             // a resumed run: the maps' counts before its checkpoint
};

// The counts of `b`'s maps over the whole run: those before a checkpoint it resumed from
// and its own (the build at the resume included). A resumed run counted only its part.
MapStats run_map_stats(const BeamRun& b) {
  MapStats s = b.map->stats();
  s.counts() += b.before;
  return s;
}

// The run's beams from its settings: the default one beam, or the list checked.
std::vector<BeamSpec> resolve_beams(Ring& ring, std::size_t n, const RunSettings& st) {
  std::vector<BeamSpec> specs = st.beams;
  if (specs.empty()) specs.push_back(BeamSpec{"cw", &ring, 0, n, Frame::cw()});
  for (std::size_t k = 0; k < specs.size(); ++k) {
    BeamSpec& b = specs[k];
    if (!b.ring) b.ring = &ring;
    if (b.last == 0) b.last = n;
    if (b.first != (k == 0 ? 0 : specs[k - 1].last) || b.last <= b.first || b.last > n ||
        (k + 1 == specs.size() && b.last != n))
      throw InputError(
          "beams: each beam is a non-empty range of the particles, the first from 0, each next where "
          "the one before ends, the last to the end");
    if (b.ring->elements.size() != ring.elements.size())
      throw InputError("beams: beam '" + b.name + "' goes round a ring with a different number of elements");
    for (std::size_t j = 0; j < k; ++j)
      if (specs[j].name == b.name) throw InputError("beams: two beams named '" + b.name + "'");
  }
  return specs;
}

// The ring's maps, their aperture guard fed by the linear optics (compute_optics at
// each build).
std::unique_ptr<RingMap> make_map(MapSettings ms) {
  ms.linear_optics = map_linear_optics;
  return std::make_unique<RingMap>(ms);
}

// Layout: magic, fingerprint, payload size, payload checksum, then the payload (the
// turn, the particle count, the whole state after that turn in one order for writing
// and reading: the maps' knob boxes, the beam, every observer's state, the rings'
// strengths).
constexpr uint64_t kCheckpointMagic = 0x38304B4354584553ull;  // "SEXTCK08"

void transfer_state(Archive& a, std::vector<BeamRun>& beams, Particles& beam, TurnContext& ctx,
                    const std::vector<Observer*>& observers) {
  const std::size_t n = beam.size();
  for (BeamRun& b : beams)
    if (b.map) {
      if (!a.reading()) b.centres = b.map->centres();
      a.vec(b.centres);
      MapCounts c = a.reading() ? MapCounts{} : run_map_stats(b).counts();
      a.pod(c);
      if (a.reading()) b.before = c;
    }
  for (auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau, &beam.sx, &beam.sy, &beam.ss}) a.vec(*v);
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
}

// The rings whose strengths a checkpoint holds: each beam's, once, in the beams' order.
std::vector<Ring*> beam_rings(const std::vector<BeamRun>& beams) {
  std::vector<Ring*> rings;
  for (const BeamRun& b : beams)
    if (std::find(rings.begin(), rings.end(), b.spec.ring) == rings.end()) rings.push_back(b.spec.ring);
  return rings;
}

std::string write_snapshot(std::vector<BeamRun>& beams, Particles& beam, TurnContext& ctx,
                           const std::vector<Observer*>& observers, uint64_t fingerprint) {
  Writer w;
  w.pod(ctx.turn);
  w.pod<uint64_t>(beam.size());
  Archive a(w);
  transfer_state(a, beams, beam, ctx, observers);
  for (Ring* r : beam_rings(beams)) r->save_state(w);
  Writer h;
  h.pod(kCheckpointMagic);
  h.pod(fingerprint);
  h.pod<uint64_t>(w.data().size());
  h.pod(fnv1a(w.data()));
  return h.data() + w.data();
}

// The beam read from a checkpoint must be a state the tracker could have written.
void check_resumed_beam(const Particles& beam, const Ring& ring, int64_t start_turn) {
  const auto ne = static_cast<int32_t>(ring.elements.size());
  for (std::size_t i = 0; i < beam.size(); ++i) {
    const std::string who = "checkpoint: particle " + std::to_string(i) + ": ";
    if (beam.lost[i] > 1) throw InputError(who + "lost flag is neither 0 nor 1");
    if (beam.lost[i]) {
      if ((beam.lost_element[i] < 0 && beam.lost_element[i] != kLostToGas) || beam.lost_element[i] >= ne)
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
}

// Reads checkpoint `blob` into the run's state; returns its turn. The maps are rebuilt in
// the knob boxes the interrupted run had (so the same bits).
int64_t read_snapshot(const std::string& blob, std::vector<BeamRun>& beams, Particles& beam, TurnContext& ctx,
                      const std::vector<Observer*>& observers, const RunSettings& st) {
  Reader head(blob);
  uint64_t magic = 0, fingerprint = 0, size = 0, sum = 0, nn = 0;
  head.pod(magic);
  if (magic != kCheckpointMagic) throw InputError("checkpoint: not a sextant checkpoint (or from another version)");
  head.pod(fingerprint);
  head.pod(size);
  head.pod(sum);
  const std::string_view payload = std::string_view(blob).substr(4 * sizeof(uint64_t));
  if (size != payload.size() || fnv1a(payload) != sum)
    throw InputError("checkpoint: corrupt (its checksum or size does not match its content)");
  if (fingerprint != st.fingerprint)
    throw InputError(
        "checkpoint: written by a different scenario or ring (its fingerprint differs from the run directory's "
        "scenario.yaml and ring): resume only with the files it was written with");
  Reader r(payload);
  int64_t start_turn = 0;
  r.pod(start_turn);
  r.pod(nn);
  if (nn != beam.size() || start_turn < 0 || start_turn > st.turns)
    throw InputError("checkpoint: the beam or the run length differs from the scenario's");
  Archive a(r);
  transfer_state(a, beams, beam, ctx, observers);
  for (Ring* ring : beam_rings(beams)) ring->load_state(r);
  if (!r.done()) throw InputError("checkpoint: trailing data");
  for (const BeamRun& b : beams)
    if (b.record->record.sx.size() != b.record->record.turns.size() * (b.spec.last - b.spec.first))
      throw InputError("checkpoint: the per-particle record does not match the beam");
  check_resumed_beam(beam, *beams.front().spec.ring, start_turn);
  for (BeamRun& b : beams)
    if (b.map) {
      MapSettings ms = b.map->settings();
      if (b.centres.size() != ms.knobs.size())
        throw InputError("checkpoint: its map knob boxes do not match the scenario's");
      ms.knob_centre = b.centres;
      b.map = make_map(ms);
    }
  return start_turn;
}

// Each beam's results from its own observers and particles; the maps' statistics summed.
void collect_results(RunResult& res, std::vector<BeamRun>& beams, const Particles& beam,
                     std::vector<ParticleResult> injected) {
  res.more_beams.resize(beams.size() - 1);
  for (std::size_t k = 0; k < beams.size(); ++k) {
    BeamRun& b = beams[k];
    BeamResult& out = k == 0 ? static_cast<BeamResult&>(res) : res.more_beams[k - 1];
    out.name = b.spec.name;
    out.direction = b.spec.frame.direction();
    out.particles.assign(injected.begin() + static_cast<std::ptrdiff_t>(b.spec.first),
                         injected.begin() + static_cast<std::ptrdiff_t>(b.spec.last));
    out.turn_means = std::move(b.record->turn_means);
    out.turn_stride = b.record->turn_stride;
    out.last_turn = b.record->last;
    // NaN (null in summary.json) without two samples in the fit window, as the rates:
    // a 0 would read as a frozen spin.
    out.sx_drift = b.record->drift.n >= 2 && b.record->drift.ctt > 0 ? b.record->drift.slope()
                                                                     : std::numeric_limits<double>::quiet_NaN();
    out.record = std::move(b.record->record);
    out.monitors = std::move(b.monitors->series);
    if (b.record->mean_y_samples > 0) out.mean_y = b.record->sum_mean_y / static_cast<double>(b.record->mean_y_samples);
    summarize_beam(out, beam, b.spec.first, *b.fit, *b.spec.ring);
    to_lab_frame(out, b.spec.frame);
    if (b.map) {
      const MapStats o = run_map_stats(b);
      if (!res.map) {
        res.map = o;
        continue;
      }
      res.map->counts() += o.counts();
      // The beams' shadow checks: the worst errors, the smaller box.
      MapDomain& d = res.map->domain;
      d.shadows += o.domain.shadows;
      d.spin_rate_error = std::max(d.spin_rate_error, o.domain.spin_rate_error);
      d.vertical_rate_error = std::max(d.vertical_rate_error, o.domain.vertical_rate_error);
      d.orbit_error = std::max(d.orbit_error, o.domain.orbit_error);
      d.passed = d.passed && o.domain.passed;
      d.amplitude_x = std::min(d.amplitude_x, o.domain.amplitude_x);
      d.amplitude_y = std::min(d.amplitude_y, o.domain.amplitude_y);
      d.ptau = std::min(d.ptau, o.domain.ptau);
    }
  }
}
}  // namespace

TwoBeamFigures two_beam_figures(const RunResult& r) {
  TwoBeamFigures f;
  for (const BeamResult* b : r.beams()) {
    const BeamResult*& first = b->direction == "ccw" ? f.ccw : f.cw;
    if (!first) first = b;
  }
  if (f.cw && f.ccw) {
    f.edm_estimate = 0.5 * (f.cw->vertical_spin_rate_mean - f.ccw->vertical_spin_rate_mean);
    f.vertical_spin_rate_sum = 0.5 * (f.cw->vertical_spin_rate_mean + f.ccw->vertical_spin_rate_mean);
    f.vertical_orbit_separation = f.cw->mean_y - f.ccw->mean_y;
  }
  return f;
}

RunResult run_beam(Ring& ring, Particles& beam, const std::vector<double>& deltas, const RunSettings& st) {
  const std::size_t n = beam.size();
  RunResult res;
  const double T0 = ring.revolution_period();
  std::vector<ParticleResult> injected(n);
  for (std::size_t i = 0; i < n; ++i) {
    ParticleResult& p = injected[i];
    p.delta = deltas[i];
    p.x0 = beam.x[i];
    p.px0 = beam.px[i];
    p.y0 = beam.y[i];
    p.py0 = beam.py[i];
  }
  const int threads = resolve_threads(st.threads);
  res.threads = threads;
  const auto wall0 = std::chrono::steady_clock::now();
  const bool multi = st.comm && st.comm->size() > 1;

  // The beams. Each beam's fit, record and monitors see that beam alone: through a view
  // (BeamView) when the run has several beams or a counter-rotating one, whose results
  // are then turned into the lab frame.
  std::vector<BeamRun> beams;
  for (const BeamSpec& spec : resolve_beams(ring, n, st)) beams.emplace_back().spec = spec;
  const bool views = beams.size() > 1 || beams.front().spec.frame.counter_rotating;
  if (views && multi)
    throw InputError(
        "a run of several beams or a counter-rotating one (beam.direction ccw or both, beam.pilot.particles) runs on "
        "one MPI rank (threads parallelise it)");
  std::unique_ptr<BeamGather> gather;
  if (multi) gather = std::make_unique<BeamGather>(*st.comm, st.record_stride);
  std::vector<Observer*> observers;
  if (gather) observers.push_back(gather.get());
  for (BeamRun& b : beams) {
    Ring& r = *b.spec.ring;
    b.fit = std::make_unique<SpinRateFit>(beam, b.spec.first, b.spec.last, T0, st.fit_start, st.rate_fit,
                                          st.tau_drift_per_turn, constants::two_pi * st.synchrotron_frequency,
                                          st.vertical_fit);
    b.record = std::make_unique<TurnRecord>(r.kinematics(), st.record_stride, st.turns, st.fit_start);
    b.monitors = std::make_unique<MonitorRecord>(r);
    if (st.map) b.map = make_map(*st.map);
    std::vector<Observer*> own = {b.fit.get(), b.record.get()};
    if (!b.monitors->empty()) own.push_back(b.monitors.get());
    if (views) {
      b.view = std::make_unique<BeamView>(r, beam, b.spec.first, b.spec.last, own);
      own = {b.view.get()};
    }
    observers.insert(observers.end(), own.begin(), own.end());
  }
  CheckpointObserver checkpoint(st.checkpoint_interval, st.write_checkpoint, st.stop);
  ProgressObserver progress(st.progress, st.turns);
  for (Observer* o : st.observers) observers.push_back(o);
  observers.push_back(&checkpoint);
  observers.push_back(&progress);

  TurnContext ctx(ring, beam, st.comm);
  ctx.total_turns = st.turns;
  std::vector<TurnContext::FrameRange> frames;
  for (const BeamRun& b : beams) frames.push_back({b.spec.first, b.spec.last, b.spec.frame});
  ctx.set_frames(frames);
  if (st.polarimeter_last != 0) {
    const std::size_t pl = std::min(st.polarimeter_last, n);
    ctx.set_polarimeter(std::min(st.polarimeter_first, pl), pl);
  }
  ctx.snapshot_fn = [&]() { return write_snapshot(beams, beam, ctx, observers, st.fingerprint); };
  int64_t start_turn = 0;
  if (st.resume) {
    start_turn = read_snapshot(*st.resume, beams, beam, ctx, observers, st);
    res.resumed_from = start_turn;
  } else {
    ctx.new_turn(0, 0.0);
    for (Observer* o : observers) o->start(ctx);
  }
  LoopSettings loop;
  loop.turns = st.turns;
  loop.start = start_turn;
  loop.threads = threads;
  loop.rf_noise = st.rf_noise;
  loop.adaptive_threads = st.threads <= 0;  // the default: all cores, or 1 where that is faster
  if (multi) std::tie(loop.first, loop.last) = st.comm->block(n);
  std::vector<LoopBeam> loop_beams;
  for (BeamRun& b : beams) loop_beams.push_back({b.spec.ring, b.spec.first, b.spec.last, b.map.get()});
  ctx.new_turn(start_turn, static_cast<double>(start_turn) * T0);
  const int64_t turns_done = ctx.alive() == 0 ? start_turn : run_turns(loop_beams, beam, loop, observers, ctx);
  for (Observer* o : observers) o->finish(ctx);
  res.interrupted = checkpoint.interrupted;
  res.numerics = ctx.numerics;
  res.threads_used = ctx.threads_used.empty() ? std::to_string(threads) : ctx.threads_used;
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
  collect_results(res, beams, beam, std::move(injected));
  return res;
}
}  // namespace sextant
