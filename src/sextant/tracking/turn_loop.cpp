#include <algorithm>
#include <exception>
#include <string>

#include "sextant/core/error.hpp"
#include "sextant/tracking/observer.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {

void TurnContext::new_turn(int64_t t, double time_s) {
  turn = t;
  time = time_s;
  have_means_ = false;
}

void TurnContext::compute_means() {
  double s[3] = {0, 0, 0};
  std::size_t alive = 0, seen = 0;
  const std::size_t n = beam_.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (beam_.lost[i]) continue;
    ++alive;
    if (i < pol_first_ || i >= pol_last_) continue;
    s[0] += beam_.sx[i];
    s[1] += i >= mirror_from_ ? -beam_.sy[i] : beam_.sy[i];
    s[2] += beam_.ss[i];
    ++seen;
  }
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

int64_t run_turns(Ring& ring, Particles& beam, const LoopSettings& st, const std::vector<Observer*>& observers,
                  TurnContext& ctx) {
  const std::size_t n = beam.size();
  const std::size_t lo = st.first, hi = st.last == 0 ? n : std::min(st.last, n);
  const TrackOptions opt{st.spin, st.rf};
  const double T0 = ring.revolution_period();
  // The turn is cut after each element some observer watches: segments [cut_k, cut_k+1).
  std::vector<std::pair<std::size_t, Observer*>> watch;
  for (Observer* o : observers)
    for (std::size_t e : o->elements()) {
      if (e >= ring.elements.size()) throw InputError("observer: element index beyond the ring");
      watch.emplace_back(e, o);
    }
  std::stable_sort(watch.begin(), watch.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::size_t> cuts{0};
  for (const auto& w : watch)
    if (w.first + 1 > cuts.back()) cuts.push_back(w.first + 1);
  if (cuts.back() != ring.elements.size()) cuts.push_back(ring.elements.size());
  // Lane groups never mix the two beams: [lo, split) round `ring`, [split, hi) round the second.
  const Ring* second = st.second_ring;
  if (second && second->elements.size() != ring.elements.size())
    throw InputError("turn loop: the second beam's ring has a different number of elements");
  const std::size_t split = second ? std::clamp(st.second_first, lo, hi) : hi;
  const std::size_t groups_a = (split - lo + kLanes - 1) / kLanes;
  const std::size_t groups = groups_a + (hi - split + kLanes - 1) / kLanes;
  ring.prepared();  // throws when the ring changed since prepare()
  if (second) second->prepared();
  ctx.total_turns = st.turns;
  int64_t turns_done = st.start;
  bool stop_loop = false;
  std::exception_ptr failure;
#pragma omp parallel num_threads(st.threads)
  {
    const NumericsCounters before = numerics_counters;
    for (int64_t turn = st.start; turn < st.turns; ++turn) {
      if (stop_loop) break;  // every thread reads it after the same barrier
      for (std::size_t seg = 0; seg + 1 < cuts.size(); ++seg) {
        const std::size_t first_el = cuts[seg], last_el = cuts[seg + 1];
        const bool turn_end = last_el == ring.elements.size();
#pragma omp for schedule(static)
        for (std::size_t g = 0; g < groups; ++g) {
          // kLanes consecutive particles in SIMD lanes; each lane's result is that of
          // tracking the particle alone, so neither the grouping nor the thread matters.
          const bool b = g >= groups_a;
          const std::size_t first = b ? split + (g - groups_a) * kLanes : lo + g * kLanes;
          const std::size_t end = b ? hi : split;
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
          track_lanes(b ? *second : ring, p, alive, first_el, last_el, turn, opt, where);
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
        }
        if (!turn_end) {
#pragma omp single
          if (!failure) {
            try {
              ctx.new_turn(turn, static_cast<double>(turn) * T0);
              for (const auto& w : watch)
                if (w.first + 1 == last_el) w.second->at_element(w.first, ctx);
            } catch (...) {
              failure = std::current_exception();
            }
          }
        }
      }
#pragma omp single
      {
        try {
          if (failure) std::rethrow_exception(failure);
          // Watchers of the last element see the beam before the turn's observers.
          ctx.new_turn(turn, static_cast<double>(turn) * T0);
          for (const auto& w : watch)
            if (w.first + 1 == ring.elements.size()) w.second->at_element(w.first, ctx);
          ctx.new_turn(turn + 1, static_cast<double>(turn + 1) * T0);
          for (Observer* o : observers) o->turn(ctx);
          turns_done = turn + 1;
          // An observer that edited elements without prepare() (knobs re-prepare) would
          // leave stale constants for the next turn: never track them.
          std::string why = ring.stale(0, ring.elements.size());
          if (why.empty() && second) why = second->stale(0, second->elements.size());
          if (!why.empty())
            throw InputError("ring: " + why + " (by an observer after turn " + std::to_string(turn + 1) +
                             "): call prepare()");
          if (ctx.alive() == 0 || ctx.stop_requested()) stop_loop = true;
        } catch (...) {
          // An exception must not leave the parallel region: end the loop, rethrow after.
          if (!failure) failure = std::current_exception();
          stop_loop = true;
        }
      }
    }
    const NumericsCounters mine = numerics_counters - before;
#pragma omp critical(sextant_numerics)
    ctx.numerics += mine;
  }
  if (failure) std::rethrow_exception(failure);
  return turns_done;
}
}  // namespace sextant
