#pragma once
// The turn loop's seams: everything a run measures, records, controls or writes is an
// Observer that the loop calls; the loop itself only tracks (lanes, threads, losses).
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "sextant/core/frame.hpp"
#include "sextant/core/particles.hpp"
#include "sextant/integrators/numerics.hpp"
#include "sextant/lattice/ring.hpp"

namespace sextant {

class Archive;
class Comm;

/// What observers see between turns. `beam` holds every particle when observers run
/// (under MPI the gather observer, which runs first, makes it so); `turn` is the number
/// of turns done (0 = injection) and `time` = turn * T_rev.
class TurnContext {
 public:
  TurnContext(Ring& ring, Particles& beam, const Comm* comm) : ring_(ring), beam_(beam), comm_(comm) {}
  Ring& ring() { return ring_; }
  const Ring& ring() const { return ring_; }
  Particles& beam() { return beam_; }
  const Comm* comm() const { return comm_; }
  int64_t turn = 0;
  double time = 0.0;
  int64_t total_turns = 0;
  /// The steppers' non-converged steps and fallbacks during this process's turns (all threads).
  NumericsCounters numerics;
  /// The threads the loop ran on ("2", or "adaptive 1 or 2 (...)": ThreadChooser).
  std::string threads_used;

  /// Beam means of (s_x, s_y, s_s) over the particles not lost that the polarimeter sees
  /// (set_polarimeter; all by default), summed in index order (the same bits for any
  /// thread or rank count); computed once per turn on first use. s_y in the lab frame
  /// (up): the counter-rotating beam's own s_y (its y points down) enters negated.
  const double* mean_spin();
  /// Particles not lost (after the gather), of every beam.
  std::size_t alive();
  /// The polarimeter averages particles [first, last) (every particle by default).
  void set_polarimeter(std::size_t first, std::size_t last) {
    pol_first_ = first;
    pol_last_ = last;
    have_means_ = false;
  }
  /// The frames the particles are tracked in: particles [first, last) of each range in
  /// theirs (Frame: a counter-rotating beam's s_y enters the means in the lab frame).
  /// Particles in no range are in the lab frame.
  struct FrameRange {
    std::size_t first = 0, last = 0;
    Frame frame;
  };
  void set_frames(std::vector<FrameRange> frames) {
    frames_ = std::move(frames);
    have_means_ = false;
  }
  /// The particles this context shows its observers: [first(), last()) of beam() (every
  /// particle by default; one beam's, in a run of several: BeamView). Observers of one
  /// beam loop over this range; mean_spin() and alive() count it alone.
  std::size_t first() const { return first_; }
  std::size_t last() const { return std::min(last_, beam_.size()); }
  void set_range(std::size_t first, std::size_t last) {
    first_ = first;
    last_ = last;
    have_means_ = false;
  }
  /// An observer asks the loop to end after this turn (a signal, a stop condition).
  void request_stop() { stop_ = true; }
  bool stop_requested() const { return stop_; }
  /// The full state after this turn as a checkpoint (set by the loop).
  std::string snapshot() const;

  // Loop internals (set by run_turns).
  void new_turn(int64_t t, double time_s);
  std::function<std::string()> snapshot_fn;

 private:
  void compute_means();
  Ring& ring_;
  Particles& beam_;
  const Comm* comm_;
  bool have_means_ = false, stop_ = false;
  std::size_t pol_first_ = 0, pol_last_ = static_cast<std::size_t>(-1);
  std::size_t first_ = 0, last_ = static_cast<std::size_t>(-1);
  std::vector<FrameRange> frames_;
  double means_[3] = {0, 0, 0};
  std::size_t alive_ = 0;
};

/// An observer of the turn loop. Every hook but `particle` runs on one thread with the
/// beam complete; `particle` runs inside the parallel loop, once for each particle that
/// survived the turn, and may touch only that particle's own state.
class Observer {
 public:
  virtual ~Observer() = default;
  /// Before the first turn (not on resume): the injected beam, turn 0.
  virtual void start(TurnContext&) {}
  /// Particle i after turn `turn` (i.e. turns done), from a worker thread.
  virtual void particle(std::size_t, int64_t, const Particles&) {}
  /// After every turn.
  virtual void turn(TurnContext&) {}
  /// Element indices after which the loop stops the beam to call `at_element` (a beam
  /// position monitor, a second polarimeter). Asked once, before the first turn.
  virtual std::vector<std::size_t> elements() const { return {}; }
  /// After element `element` of turn ctx.turn (0-based turn being tracked).
  virtual void at_element(std::size_t, TurnContext&) {}
  /// After the last turn (or the stop).
  virtual void finish(TurnContext&) {}
  /// Checkpoint state: one routine for write and read (Archive).
  virtual void transfer(Archive&) {}
};

class Pusher;
class RfNoise;

/// One beam of the turn loop: particles [first, last) of the loop's particle set go round
/// `ring` (every beam's ring has as many elements: observers' element indices hold for
/// all) by `pusher` (null: element by element). The beams are consecutive: the first
/// starts at particle 0, each next where the one before ends, the last at the set's end.
/// Lane groups never mix two beams.
struct LoopBeam {
  const Ring* ring = nullptr;
  std::size_t first = 0, last = 0;
  Pusher* pusher = nullptr;
};

struct LoopSettings {
  int64_t turns = 0;  // the run's length
  int64_t start = 0;  // first turn to track (a resume's checkpoint turn)
  int threads = 1;    // resolved thread count
  // Choose between `threads` and 1 by measurement as the run goes (ThreadChooser): for
  // a machine where other programs take cores, on which a barrier's spin waits for a
  // descheduled thread. The results do not depend on it (they do not depend on the
  // thread count).
  bool adaptive_threads = false;
  // The particles this process tracks, [first, last) (MPI: its rank's block); last = 0: all.
  std::size_t first = 0, last = 0;
  bool spin = true, rf = true;
  const RfNoise* rf_noise = nullptr;  // the RF system's noise (an observer of the loop too)
};

/// The turn loop's choice of thread count on a shared machine: the run is cut into
/// epochs of about kEpochSeconds; after the first epoch on `threads` threads, one runs
/// on 1, and from then on each runs on whichever was faster per turn in its last epoch,
/// the other probed again every kProbeEvery epochs. Not adaptive: `threads` always.
class ThreadChooser {
 public:
  static constexpr double kEpochSeconds = 0.05;
  static constexpr int64_t kProbeEvery = 20;
  ThreadChooser(int threads, bool adaptive);
  bool adaptive() const { return adaptive_; }
  int threads() const;
  int64_t epoch_turns() const;
  void measured(int threads, int64_t turns, double seconds);
  std::string summary() const;

 private:
  int max_;
  bool adaptive_;
  int current_;
  double seconds_per_turn_[2] = {0.0, 0.0};  // on 1 thread, on max_
  int64_t turns_[2] = {0, 0};
  int64_t epochs_ = 0;
};

/// The turn loop: tracks the particles (this rank's block of them, in SIMD lanes, over
/// threads), each beam of `beams` round its ring by its pusher, from settings.start to
/// settings.turns, calling the observers in their order. The revolution period is the
/// first beam's ring's. Ends early when every particle is lost or an observer asks for a
/// stop. Returns the number of turns done.
int64_t run_turns(std::span<const LoopBeam> beams, Particles& particles, const LoopSettings& settings,
                  const std::vector<Observer*>& observers, TurnContext& ctx);
}  // namespace sextant
