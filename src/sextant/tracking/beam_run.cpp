#include "sextant/tracking/beam_run.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <tuple>

#include "sextant/control/control_system.hpp"
#include "sextant/core/constants.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/diagnostics/linear_fit.hpp"
#include "sextant/parallel/comm.hpp"
#include "sextant/tracking/tracker.hpp"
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
  std::vector<OnlineRegression2> angle_fit(n);
  std::vector<OnlineLinearFit> sx_fit(n);
  const bool sync_fit = st.rate_fit == RateFit::Synchrotron;
  std::vector<double> angle(n), tau0(n);
  for (std::size_t i = 0; i < n; ++i) {
    angle[i] = std::atan2(beam.sx[i], beam.ss[i]);
    tau0[i] = beam.tau[i];
  }
  const TrackOptions opt{true, true};
  const int threads = resolve_threads(st.threads);
  res.threads = threads;
  const auto wall0 = std::chrono::steady_clock::now();
  const Kinematics kin = ring.kinematics();
  bool all_lost = false;
  int64_t turns_done = 0;  // turns tracked so far (a resume starts from its checkpoint's)
  auto observe = [&](std::size_t i, int64_t turn) {
    const double t = static_cast<double>(turn) * T0 - (beam.tau[i] - tau0[i]) / constants::c;
    const double th = std::atan2(beam.sx[i], beam.ss[i]);
    // Unwrap: the in-plane angle changes by far less than pi per turn.
    double d = th - std::remainder(angle[i], constants::two_pi);
    d = std::remainder(d, constants::two_pi);
    angle[i] += d;
    if (t >= st.fit_start) {
      const double z = beam.tau[i] - tau0[i] - static_cast<double>(turn) * st.tau_drift_per_turn;
      angle_fit[i].add(t, sync_fit ? z : 0.0, angle[i]);
      sx_fit[i].add(t, beam.sx[i]);
    }
  };
  const bool multi = st.comm && st.comm->size() > 1;
  std::size_t lo = 0, hi = n;
  if (multi) std::tie(lo, hi) = st.comm->block(n);
  auto beam_sample = [&](int64_t turn) {
    if (multi && turn > 0) {
      // Every rank gets every particle's spin (and what the record needs), so the sums
      // below run over all particles in index order on every rank: the same bits as
      // one rank, and the same control-system inputs everywhere.
      for (auto* v : {&beam.sx, &beam.sy, &beam.ss}) st.comm->allgather_blocks(*v);
      st.comm->allgather_blocks(beam.lost);
      if (st.record_stride > 0 && turn % st.record_stride == 0)
        for (auto* v : {&beam.x, &beam.ptau}) st.comm->allgather_blocks(*v);
    }
    double s[3] = {0, 0, 0};
    std::size_t alive = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (beam.lost[i]) continue;
      s[0] += beam.sx[i];
      s[1] += beam.sy[i];
      s[2] += beam.ss[i];
      ++alive;
    }
    const double t = static_cast<double>(turn) * T0;
    if (alive > 0)
      for (double& v : s) v /= static_cast<double>(alive);
    res.turn_means.push_back({t, s[0], s[1], s[2]});
    if (st.record_stride > 0 && turn % st.record_stride == 0) {
      auto& r = res.record;
      r.turns.push_back(turn);
      for (std::size_t i = 0; i < n; ++i) {
        r.sx.push_back(beam.sx[i]);
        r.ss.push_back(beam.ss[i]);
        r.x.push_back(beam.x[i]);
        r.delta.push_back(delta_from_ptau(kin, beam.ptau[i]));
      }
    }
    if (turn > 0 && st.control && alive > 0) st.control->on_turn(turn, t, s, ring);
    if (alive == 0) all_lost = true;
  };
  res.record.stride = st.record_stride;
  res.turn_means.reserve(static_cast<std::size_t>(st.turns) + 1);
  static constexpr uint64_t kMagic = 0x31304B4354584553ull;  // "SEXTCK01"
  // The per-particle and per-turn state, in one order for writing and reading.
  auto transfer = [&](auto& io) {
    for (auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau, &beam.sx, &beam.sy, &beam.ss})
      io.vec(*v);
    io.vec(beam.lost);
    io.vec(beam.lost_turn);
    io.vec(beam.lost_element);
    io.vec(angle);
    io.vec(tau0);
    io.vec(angle_fit);
    io.vec(sx_fit);
    io.vec(res.turn_means);
    io.vec(res.record.turns);
    for (auto* v : {&res.record.sx, &res.record.ss, &res.record.x, &res.record.delta}) io.vec(*v);
  };
  auto save = [&](int64_t turn) {
    Writer w;
    w.pod(kMagic);
    w.pod(turn);
    w.pod<uint64_t>(n);
    transfer(w);
    w.pod<uint8_t>(st.control ? 1 : 0);
    if (st.control) st.control->save(w);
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
    transfer(r);
    uint8_t has_control = 0;
    r.pod(has_control);
    if ((has_control != 0) != (st.control != nullptr)) throw InputError("checkpoint: control system mismatch");
    if (st.control) st.control->load(r);
    ring.load_state(r);
    if (!r.done()) throw InputError("checkpoint: trailing data");
    res.resumed_from = start_turn;
    turns_done = start_turn;
  } else {
    for (std::size_t i = 0; i < n; ++i) observe(i, 0);
    beam_sample(0);
  }
  bool stop_loop = false;
  const std::size_t groups = (hi - lo + kLanes - 1) / kLanes;
  auto last_checkpoint = std::chrono::steady_clock::now();
  const int64_t progress_every = std::max<int64_t>(1, st.turns / 200);
#pragma omp parallel num_threads(threads)
  {
    for (int64_t turn = start_turn; turn < st.turns; ++turn) {
      if (all_lost || stop_loop) break;  // every thread reads them after the same barrier
#pragma omp for schedule(static)
      for (std::size_t g = 0; g < groups; ++g) {
        // kLanes consecutive particles in SIMD lanes; each lane's result is that of
        // tracking the particle alone, so neither the grouping nor the thread matters.
        const std::size_t first = lo + g * kLanes;
        ParticleStateT<Lanes> p;
        LaneMask alive(false);
        int32_t where[kLanes];
        for (int l = 0; l < kLanes; ++l) {
          const std::size_t i = first + static_cast<std::size_t>(l);
          where[l] = -1;
          if (i >= hi || beam.lost[i]) continue;
          alive[l] = true;
          set_lane(p, l, beam.get(i));
        }
        const LaneMask tracked = alive;
        track_turn_lanes(ring, p, alive, turn, opt, where);
        for (int l = 0; l < kLanes; ++l) {
          if (!tracked[l]) continue;
          const std::size_t i = first + static_cast<std::size_t>(l);
          beam.set(i, lane(p, l));
          if (!alive[l]) {
            beam.lost[i] = 1;
            beam.lost_turn[i] = turn;
            beam.lost_element[i] = where[l];
            continue;
          }
          observe(i, turn + 1);
        }
      }
#pragma omp single
      {
        beam_sample(turn + 1);
        turns_done = turn + 1;
        const bool signalled = st.stop && st.stop->load() != 0;
        if (st.write_checkpoint && turn + 1 < st.turns) {
          const auto now = std::chrono::steady_clock::now();
          if (signalled || (st.checkpoint_interval > 0 &&
                            std::chrono::duration<double>(now - last_checkpoint).count() >= st.checkpoint_interval)) {
            st.write_checkpoint(save(turn + 1));
            // The interval counts tracking time: from the end of this write, so that a
            // write slower than the interval cannot starve the tracking.
            last_checkpoint = std::chrono::steady_clock::now();
          }
        }
        if (signalled && turn + 1 < st.turns) {
          stop_loop = true;
          res.interrupted = true;
        }
        if (st.progress && (turn + 1) % progress_every == 0)
          st.progress(static_cast<double>(turn + 1) / static_cast<double>(st.turns));
      }
    }
  }
  std::vector<double> fit_rate(n), fit_error(n), fit_sx(n);
  for (std::size_t i = 0; i < n; ++i) {
    fit_rate[i] = angle_fit[i].slope_t();
    fit_error[i] = angle_fit[i].slope_t_error();
    fit_sx[i] = sx_fit[i].slope();
  }
  if (multi) {
    for (auto* v : {&beam.x, &beam.px, &beam.y, &beam.py, &beam.tau, &beam.ptau, &beam.sx, &beam.sy, &beam.ss,
                    &fit_rate, &fit_error, &fit_sx})
      st.comm->allgather_blocks(*v);
    st.comm->allgather_blocks(beam.lost);
    st.comm->allgather_blocks(beam.lost_turn);
    st.comm->allgather_blocks(beam.lost_element);
  }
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
