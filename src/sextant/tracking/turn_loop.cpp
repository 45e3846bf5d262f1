#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>

#include "sextant/core/error.hpp"
#include "sextant/tracking/observer.hpp"
#include "sextant/tracking/pusher.hpp"

namespace sextant {

ThreadChooser::ThreadChooser(int threads, bool adaptive)
    : max_(std::max(1, threads)), adaptive_(adaptive && threads > 1), current_(max_) {}

int ThreadChooser::threads() const { return current_; }

int64_t ThreadChooser::epoch_turns() const {
  // About kEpochSeconds of tracking at the last measured speed (16 turns to start).
  const double spt = seconds_per_turn_[current_ == 1 ? 0 : 1];
  if (!(spt > 0.0)) return 16;
  return std::clamp<int64_t>(static_cast<int64_t>(kEpochSeconds / spt), 1, 1 << 20);
}

void ThreadChooser::measured(int threads, int64_t turns, double seconds) {
  const int k = threads == 1 ? 0 : 1;
  if (turns > 0) {
    seconds_per_turn_[k] = seconds / static_cast<double>(turns);
    turns_[k] += turns;
  }
  if (!adaptive_) return;
  ++epochs_;
  // Probe the other count after the first epoch and every kProbeEvery epochs (the load
  // changes); otherwise keep the faster one.
  const bool probe = seconds_per_turn_[1 - k] == 0.0 || epochs_ % kProbeEvery == 0;
  const int other = k == 0 ? max_ : 1;
  if (probe) {
    current_ = other;
    return;
  }
  current_ = seconds_per_turn_[0] <= seconds_per_turn_[1] ? 1 : max_;
}

std::string ThreadChooser::summary() const {
  if (!adaptive_) return std::to_string(max_);
  const int64_t total = turns_[0] + turns_[1];
  const double one = total > 0 ? static_cast<double>(turns_[0]) / static_cast<double>(total) : 0.0;
  char buf[96];
  std::snprintf(buf, sizeof buf, "adaptive 1 or %d (%.0f %% of turns on 1)", max_, 100.0 * one);
  return buf;
}

void TurnContext::new_turn(int64_t t, double time_s) {
  turn = t;
  time = time_s;
  have_means_ = false;
}

void TurnContext::compute_means() {
  double s[3] = {0, 0, 0};
  std::size_t alive = 0, seen = 0;
  const std::size_t n = last();
  // Index order over the particles of the range (the same bits for any thread or rank
  // count), each in the frame of the frame range that holds it.
  std::size_t next = std::min(first_, n);
  auto add = [&](std::size_t first, std::size_t last, Frame frame) {
    for (std::size_t i = first; i < last; ++i) {
      if (beam_.lost[i]) continue;
      ++alive;
      if (i < pol_first_ || i >= pol_last_) continue;
      s[0] += beam_.sx[i];
      s[1] += frame.vertical(beam_.sy[i]);
      s[2] += beam_.ss[i];
      ++seen;
    }
    next = last;
  };
  for (const FrameRange& r : frames_) {
    const std::size_t first = std::min(std::max(r.first, next), n), last = std::min(std::max(r.last, first), n);
    add(next, first, Frame::cw());
    add(first, last, r.frame);
  }
  add(next, n, Frame::cw());
  if (seen > 0)
    for (double& v : s) v /= static_cast<double>(seen);
  std::copy(s, s + 3, means_);
  alive_ = alive;
  have_means_ = true;
}

const double* TurnContext::mean_spin() {
  if (!have_means_) compute_means();
  return means_;
}

std::size_t TurnContext::alive() {
  if (!have_means_) compute_means();
  return alive_;
}

std::string TurnContext::snapshot() const { return snapshot_fn ? snapshot_fn() : std::string(); }

int64_t run_turns(std::span<const LoopBeam> beams, Particles& beam, const LoopSettings& st,
                  const std::vector<Observer*>& observers, TurnContext& ctx) {
  if (beams.empty()) throw InputError("turn loop: no beam");
  const std::size_t n = beam.size();
  const Ring& ring = *beams.front().ring;
  for (std::size_t k = 0; k < beams.size(); ++k) {
    const LoopBeam& b = beams[k];
    if (b.ring == nullptr || b.first != (k == 0 ? 0 : beams[k - 1].last) || b.last < b.first ||
        (k + 1 == beams.size() && b.last != n))
      throw InputError("turn loop: the beams must be consecutive ranges of the particles, from the first to the last");
    if (b.ring->elements.size() != ring.elements.size())
      throw InputError("turn loop: beam " + std::to_string(k) + "'s ring has a different number of elements");
  }
  const std::size_t lo = st.first, hi = st.last == 0 ? n : std::min(st.last, n);
  const TrackOptions opt{st.spin, st.rf, st.rf_noise};
  const double T0 = ring.revolution_period();
  // The turn is cut after each element some observer watches: segments [cut_k, cut_k+1).
  struct Watch {
    std::size_t element;
    Observer* observer;
  };
  std::vector<Watch> watch;
  for (Observer* o : observers)
    for (std::size_t e : o->elements()) {
      if (e >= ring.elements.size()) throw InputError("observer: element index beyond the ring");
      watch.push_back({e, o});
    }
  std::stable_sort(watch.begin(), watch.end(), [](const Watch& a, const Watch& b) { return a.element < b.element; });
  std::vector<std::size_t> cuts{0};
  for (const auto& w : watch)
    if (w.element + 1 > cuts.back()) cuts.push_back(w.element + 1);
  if (cuts.back() != ring.elements.size()) cuts.push_back(ring.elements.size());
  // The lane groups: kLanes consecutive particles of one beam (of this process's block).
  struct Group {
    std::size_t beam, first, end;
  };
  std::vector<Group> groups;
  for (std::size_t k = 0; k < beams.size(); ++k) {
    const std::size_t a = std::clamp(beams[k].first, lo, hi), e = std::clamp(beams[k].last, lo, hi);
    for (std::size_t i = a; i < e; i += kLanes) groups.push_back({k, i, e});
  }
  ElementPusher element_pusher;
  std::vector<Pusher*> pushers;
  for (const LoopBeam& b : beams) {
    b.ring->prepared();  // throws when the ring changed since prepare()
    pushers.push_back(b.pusher ? b.pusher : &element_pusher);
  }
  const std::vector<std::size_t> ends(cuts.begin() + 1, cuts.end());
  for (std::size_t k = 0; k < beams.size(); ++k) {
    pushers[k]->plan(*beams[k].ring, ends);
    pushers[k]->start(*beams[k].ring, beam, beams[k].first, beams[k].last, opt);
  }
  ctx.total_turns = st.turns;
  int64_t turns_done = st.start;
  bool stop_loop = false;
  std::exception_ptr failure;
  ThreadChooser chooser(st.threads, st.adaptive_threads);
  while (turns_done < st.turns && !stop_loop) {
    const int threads = chooser.threads();
    const int64_t epoch_end = chooser.adaptive() ? std::min(st.turns, turns_done + chooser.epoch_turns()) : st.turns;
    const int64_t epoch_start = turns_done;
    const auto t0 = std::chrono::steady_clock::now();
    // One lane group over one turn segment, the watchers between segments, and the end
    // of a turn: the same code on one thread (no OpenMP region: its two barriers a turn
    // cost a futex call each even alone) and on a team.
    auto track_group = [&](std::size_t first_el, std::size_t last_el, int64_t turn, std::size_t g) {
      const bool turn_end = last_el == ring.elements.size();
      // kLanes consecutive particles in SIMD lanes; each lane's result is that of
      // tracking the particle alone, so neither the grouping nor the thread matters.
      const std::size_t first = groups[g].first, end = groups[g].end;
      const std::size_t b = groups[g].beam;
      ParticleStateT<Lanes> p;
      LaneMask alive(false);
      int32_t where[kLanes];
      for (int l = 0; l < kLanes; ++l) {
        const std::size_t i = first + static_cast<std::size_t>(l);
        where[l] = -1;
        if (i >= end || beam.lost[i]) continue;
        alive[l] = true;
        set_lane(p, l, beam.get(i));
      }
      const LaneMask tracked = alive;
      pushers[b]->track(*beams[b].ring, p, alive, first_el, last_el, turn, opt, where);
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
        if (turn_end)
          for (Observer* o : observers) o->particle(i, turn + 1, beam);
      }
    };
    auto between_segments = [&](std::size_t last_el, int64_t turn) {
      if (failure) return;
      try {
        ctx.new_turn(turn, static_cast<double>(turn) * T0);
        for (const auto& w : watch)
          if (w.element + 1 == last_el) w.observer->at_element(w.element, ctx);
      } catch (...) {
        failure = std::current_exception();
      }
    };
    auto end_turn = [&](int64_t turn) {
      try {
        if (failure) std::rethrow_exception(failure);
        // Watchers of the last element see the beam before the turn's observers.
        ctx.new_turn(turn, static_cast<double>(turn) * T0);
        for (const auto& w : watch)
          if (w.element + 1 == ring.elements.size()) w.observer->at_element(w.element, ctx);
        ctx.new_turn(turn + 1, static_cast<double>(turn + 1) * T0);
        for (Observer* o : observers) o->turn(ctx);
        turns_done = turn + 1;
        // An observer that edited elements without prepare() (knobs re-prepare) would
        // leave stale constants for the next turn: never track them (each pusher
        // says what it would track stale; map mode checks less often, so such an
        // edit ends the run with this error a few turns later).
        for (std::size_t k = 0; k < beams.size(); ++k) {
          const std::string why = pushers[k]->stale(*beams[k].ring, turn + 1, turn + 1 == st.turns);
          if (!why.empty())
            throw InputError("ring: " + why + " (by an observer after turn " + std::to_string(turn + 1) +
                             "): call prepare()");
        }
        for (std::size_t k = 0; k < beams.size(); ++k)
          if (const std::string why = pushers[k]->refuse(); !why.empty())
            throw InputError(why + " (after turn " + std::to_string(turn + 1) + ")");
        // The pushers follow the knobs the observers set (map mode: the maps).
        for (std::size_t k = 0; k < beams.size(); ++k) pushers[k]->update(*beams[k].ring);
        if (ctx.alive() == 0 || ctx.stop_requested()) stop_loop = true;
      } catch (...) {
        // An exception must not leave the parallel region: end the loop, rethrow after.
        if (!failure) failure = std::current_exception();
        stop_loop = true;
      }
    };
    if (threads == 1) {
      const NumericsCounters before = numerics_counters;
      for (int64_t turn = epoch_start; turn < epoch_end && !stop_loop; ++turn) {
        for (std::size_t seg = 0; seg + 1 < cuts.size(); ++seg) {
          for (std::size_t g = 0; g < groups.size(); ++g) track_group(cuts[seg], cuts[seg + 1], turn, g);
          if (cuts[seg + 1] != ring.elements.size()) between_segments(cuts[seg + 1], turn);
        }
        end_turn(turn);
      }
      ctx.numerics += numerics_counters - before;
    } else {
#pragma omp parallel num_threads(threads)
      {
        const NumericsCounters before = numerics_counters;
        for (int64_t turn = epoch_start; turn < epoch_end; ++turn) {
          if (stop_loop) break;  // every thread reads it after the same barrier
          for (std::size_t seg = 0; seg + 1 < cuts.size(); ++seg) {
#pragma omp for schedule(static)
            for (std::size_t g = 0; g < groups.size(); ++g) track_group(cuts[seg], cuts[seg + 1], turn, g);
            if (cuts[seg + 1] != ring.elements.size()) {
#pragma omp single
              between_segments(cuts[seg + 1], turn);
            }
          }
#pragma omp single
          end_turn(turn);
        }
        const NumericsCounters mine = numerics_counters - before;
#pragma omp critical(sextant_numerics)
        ctx.numerics += mine;
      }
    }
    chooser.measured(threads, turns_done - epoch_start,
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  ctx.threads_used = chooser.summary();
  if (failure) std::rethrow_exception(failure);
  return turns_done;
}
}  // namespace sextant
