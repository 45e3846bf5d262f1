#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sextant/core/particles.hpp"
#include "sextant/lattice/ring.hpp"

namespace sextant {

class ControlSystem;

/// How each particle's spin rate is fitted (SPEC 1.8, docs/theory.md "Spin rates").
enum class RateFit {
  Linear,      // theta(t) = a + w t
  Synchrotron  // theta(t) = a + w t + c (tau(t) - tau(0) - n d_tau): the first-order
               // synchrotron oscillation of theta follows tau about the bucket centre (which
               // moves by d_tau per turn with an RF frequency offset), so w is the
               // synchrotron-averaged rate
};

struct RunSettings {
  int64_t turns = 0;
  double fit_start = 0.0;  // s: samples before this time are not fitted
  int threads = 0;         // 0 = OpenMP default
  RateFit rate_fit = RateFit::Linear;
  double tau_drift_per_turn = 0.0;   // motion of the RF bucket in tau per turn (RF frequency offset), m
  int64_t record_stride = 0;         // per-particle spin every this many turns (0 = none)
  ControlSystem* control = nullptr;  // polarimeter and feedback, driven every turn
  // Checkpoints: every checkpoint_interval s of wall time (0 = never) and when *stop
  // becomes non-zero (a signal), the full state after a turn is handed to
  // write_checkpoint; with *stop set the run then ends (RunResult::interrupted).
  double checkpoint_interval = 0.0;
  std::function<void(const std::string&)> write_checkpoint;
  const std::atomic<int>* stop = nullptr;
  const std::string* resume = nullptr;   // a checkpoint to continue from (same scenario)
  const class Comm* comm = nullptr;      // MPI ranks: each tracks its block of particles
  std::function<void(double)> progress;  // fraction done, called from the main thread
};

struct ParticleResult {
  double delta = 0, x0 = 0, px0 = 0, y0 = 0, py0 = 0;
  double spin_rate = 0;        // d(theta)/dt, theta = atan2(s_x, s_s) unwrapped, rad/s
  double spin_rate_error = 0;  // standard error of that fit
  double sx_rate = 0;          // d(s_x)/dt, least squares, 1/s
  double sx = 0, sy = 0, ss = 1;
  bool lost = false;
  int64_t lost_turn = -1;
  std::string lost_element;
};

/// Beam means at the polarimeter after a turn.
struct TurnSample {
  double time, mean_sx, mean_sy, mean_ss;
};

/// Per-particle data every record_stride turns (row-major: record r, particle i).
struct ParticleRecord {
  int64_t stride = 0;
  std::vector<int64_t> turns;
  std::vector<double> sx, ss, x, delta;  // delta = dp/p0 where the potential is zero
};

struct RunResult {
  std::vector<ParticleResult> particles;
  std::vector<TurnSample> turn_means;  // every turn, turn 0 (injection) first
  ParticleRecord record;
  int64_t turns = 0;
  double duration = 0, wall_seconds = 0;
  int threads = 1;
  double spin_rate_mean = 0, spin_rate_rms = 0, spin_coherence_time = 0;  // SCT = 1 rad / rms (inf if rms = 0)
  double polarization = 0, inplane_polarization = 0;
  double final_sextupole_strength = 0;
  std::size_t lost = 0;
  bool interrupted = false;   // stopped by a signal before the last turn
  int64_t resumed_from = -1;  // the checkpoint's turn when resumed
};

/// Tracks the beam for settings.turns turns, observing every particle at the
/// polarimeter (s = 0) after every turn at the particle's own arrival time
/// t = n T0 - tau/c. Threads over particles; results do not depend on the thread count
/// (each particle is independent, the beam sums are made in a fixed order). After every
/// turn the control system (if any) gets the beam means and may change the ring's knobs
/// for the next turn.
RunResult run_beam(Ring& ring, Particles& beam, const std::vector<double>& deltas, const RunSettings& settings);

/// The thread count a setting means: <= 0 is every OpenMP thread; 1 without OpenMP.
int resolve_threads(int threads);

/// Spin coherence time from a set of rates: 1 rad over their rms spread (s).
double spin_coherence_time(const std::vector<double>& rates);
}  // namespace sextant
