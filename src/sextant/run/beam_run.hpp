#pragma once
#include <limits>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sextant/core/frame.hpp"
#include "sextant/core/particles.hpp"
#include "sextant/diagnostics/monitor_record.hpp"
#include "sextant/diagnostics/spin_rate_fit.hpp"
#include "sextant/diagnostics/turn_record.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/maps/ring_map.hpp"
#include "sextant/tracking/observer.hpp"

namespace sextant {

/// One beam of a run: particles [first, last) of the run's beam (last = 0: to the end),
/// round `ring` (null: the run's ring) and tracked in `frame`; its results (spin-rate
/// fit, turn record, monitors) are its own, turned into the lab frame. The rings of a
/// run's beams have as many elements each; a counter-rotating ring follows the run
/// ring's knobs (Ring::counter_rotating).
struct BeamSpec {
  std::string name = "cw";  // its key in summary.json beams, its run.h5 group, its particles.csv label
  Ring* ring = nullptr;
  std::size_t first = 0, last = 0;
  Frame frame;
};

struct RunSettings {
  int64_t turns = 0;
  double fit_start = 0.0;  // s: samples before this time are not fitted
  int threads = 0;         // 0 = OpenMP default
  RateFit rate_fit = RateFit::Linear;
  VerticalFit vertical_fit = VerticalFit::Slope;
  double tau_drift_per_turn = 0.0;   // motion of the RF bucket in tau per turn (RF frequency offset), m
  // Small-amplitude synchrotron frequency (Hz; 0 = none): the spin-rate errors then include
  // the bound on the bias an unmodelled synchrotron oscillation gives the fit (SpinRateFit).
  double synchrotron_frequency = 0.0;
  int64_t record_stride = 0;         // per-particle spin every this many turns (0 = none)
  // Observers of the run's own (control system, ramps, monitors, user code), called
  // after every turn in this order, after the built-in spin-rate fit and record and
  // before the checkpoint and progress observers; their state is in the checkpoints.
  std::vector<Observer*> observers;
  // Checkpoints: every checkpoint_interval s of wall time (0 = never) and when *stop
  // becomes non-zero (a signal), the full state after a turn is handed to
  // write_checkpoint; with *stop set the run then ends (RunResult::interrupted).
  double checkpoint_interval = 0.0;
  std::function<void(const std::string&)> write_checkpoint;
  const std::atomic<int>* stop = nullptr;
  const std::string* resume = nullptr;   // a checkpoint to continue from (same scenario)
  // What wrote a checkpoint (a hash of the scenario's physics and the ring as built): a
  // checkpoint whose fingerprint differs is refused on resume.
  uint64_t fingerprint = 0;
  const class Comm* comm = nullptr;      // MPI ranks: each tracks its block of particles
  std::function<void(double)> progress;  // fraction done, called from the main thread
  // The beams (BeamSpec): consecutive ranges of the particles, the first from 0, the
  // last to the end. Empty: one beam, "cw", of every particle round the run's ring.
  std::vector<BeamSpec> beams;
  // The particles the polarimeter (and so the control loop) averages: [first, last);
  // last = 0: every particle.
  std::size_t polarimeter_first = 0, polarimeter_last = 0;
  // Map mode (tracking.mode = map): the settings of each ring's maps; nullptr: element
  // by element.
  const MapSettings* map = nullptr;
  // The RF system's noise the cavities add (null: none); it must also be one of
  // `observers` (it advances its frequency noise's phase after every turn).
  const RfNoise* rf_noise = nullptr;
};

struct ParticleResult {
  double delta = 0, x0 = 0, px0 = 0, y0 = 0, py0 = 0;
  double spin_rate = 0;        // d(theta)/dt, theta = atan2(s_x, s_s) unwrapped, rad/s
  double spin_rate_error = 0;  // standard error of that fit
  double sx_rate = 0;          // d(s_x)/dt, least squares, 1/s
  double vertical_spin_rate = 0;  // the vertical spin rate (VerticalRateFit: ds_y/dt, or coupled), rad/s
  double vertical_spin_rate_error = 0;  // its error (the slope's: VerticalRateFit::slope_error), rad/s
  double sx = 0, sy = 0, ss = 1;
  bool lost = false;
  int64_t lost_turn = -1;
  std::string lost_element;
};

/// One beam's results. Every vertical quantity (y, py, s_y and the vertical spin rate)
/// is in the lab frame, y and s_y up, for every beam; x, s_x radially outward and s_s
/// along the beam's own motion (docs/theory.md, "Two beams").
struct BeamResult {
  std::string name = "cw";       // BeamSpec::name
  std::string direction = "cw";  // "cw" (the ring's own direction) or "ccw": Frame::direction
  // The beam-mean vertical position at the polarimeter averaged over every turn (the
  // vertical closed orbit there when the betatron motion averages out), m.
  double mean_y = std::numeric_limits<double>::quiet_NaN();
  std::vector<ParticleResult> particles;
  std::vector<TurnSample> turn_means;  // every turn_stride turns, turn 0 (injection) first
  int64_t turn_stride = 1;             // 1 up to kMaxTurnSamples turns (diagnostics/turn_record.hpp)
  TurnSample last_turn{0, 0, 0, 0};    // the beam means after the last turn
  double sx_drift = 0.0;               // d<s_x>/dt from every turn from fit_start (rad/s)
  ParticleRecord record;
  std::vector<MonitorSeries> monitors;  // one per Monitor element, per turn
  // Over the surviving particles with a fitted rate; NaN (null in summary.json) when
  // there is none (every particle lost, or fewer than 2 samples in the fit window).
  double spin_rate_mean = std::numeric_limits<double>::quiet_NaN();
  double spin_rate_rms = std::numeric_limits<double>::quiet_NaN();
  // The vertical spin rate over the same particles (rad/s, s_y up): mean and rms.
  double vertical_spin_rate_mean = std::numeric_limits<double>::quiet_NaN();
  double vertical_spin_rate_rms = std::numeric_limits<double>::quiet_NaN();
  double spin_coherence_time = 0;  // SCT = 1 rad / rms (inf if rms = 0)
  // The spin-rate fit window in synchrotron periods (NaN without RF or without a fit).
  double fit_synchrotron_periods = std::numeric_limits<double>::quiet_NaN();
  // Surviving particles whose coordinates or spin are not finite at the end (a numerical
  // failure: the run is not complete and the CLI exits 2).
  std::size_t nonfinite = 0;
  // The coupled vertical fit asked for: its particles not to be trusted
  // (SpinRateFit::vertical_fit_suspect).
  std::size_t vertical_fit_suspect = 0;
  double polarization = 0, inplane_polarization = 0;
  std::size_t lost = 0;
};

/// A run's results: the first beam's (the BeamResult this is, so that a one-beam run
/// reads as r.particles, r.spin_rate_mean, ...), every further beam's in `more_beams`,
/// and the run's totals.
struct RunResult : BeamResult {
  // The beams after the first, in the run's order (a two-beam run: the ccw beam).
  std::vector<BeamResult> more_beams;
  /// Every beam, the first first.
  std::vector<const BeamResult*> beams() const {
    std::vector<const BeamResult*> b{this};
    for (const BeamResult& m : more_beams) b.push_back(&m);
    return b;
  }
  int64_t turns = 0;
  double duration = 0, wall_seconds = 0;
  int threads = 1;
  double final_sextupole_strength = 0;
  NumericsCounters numerics;  // non-converged steps and fallbacks over the run (every rank)
  // Map mode: the maps' builds, their cost and their steppers' counters, summed over the
  // beams' rings. Unset in element mode.
  std::optional<MapStats> map;
  // The threads the turn loop ran on: the count, or how the adaptive choice went
  // ("adaptive 1 or 2 (30 % of turns on 1)", the default tracking.threads = 0).
  std::string threads_used;
  bool interrupted = false;   // stopped by a signal before the last turn
  int64_t resumed_from = -1;  // the checkpoint's turn when resumed
};

/// The two-beam figures (docs/theory.md, "Two beams"), from the first beam of each
/// direction; NaN unless the run stores a cw and a ccw beam. An EDM turns same-helicity
/// spins of the two beams vertically in opposite senses (in the lab frame), a radial
/// magnetic field and most systematic errors in the same sense:
/// edm_estimate = (cw - ccw)/2 and vertical_spin_rate_sum = (cw + ccw)/2 of the beams'
/// vertical spin rates (rad/s); vertical_orbit_separation = cw - ccw mean y at the
/// polarimeter (m).
struct TwoBeamFigures {
  const BeamResult* cw = nullptr;
  const BeamResult* ccw = nullptr;
  double edm_estimate = std::numeric_limits<double>::quiet_NaN();
  double vertical_spin_rate_sum = std::numeric_limits<double>::quiet_NaN();
  double vertical_orbit_separation = std::numeric_limits<double>::quiet_NaN();
};
TwoBeamFigures two_beam_figures(const RunResult& r);

/// Tracks the beam for settings.turns turns with the turn loop (tracking/observer.hpp)
/// and the standard observers: under MPI the beam gather, the spin-rate fit, the turn
/// record, then settings.observers (which may change the ring's knobs for the next
/// turn), then checkpoints and progress. Threads over particles; results do not depend
/// on the thread or rank count (each particle is independent, the beam sums are made in
/// a fixed order).
RunResult run_beam(Ring& ring, Particles& beam, const std::vector<double>& deltas, const RunSettings& settings);

/// The most threads a run takes (the schema's limit of tracking.threads).
inline constexpr int kMaxThreads = 4096;
/// The thread count a setting means: <= 0 is every OpenMP thread; 1 without OpenMP.
/// InputError above kMaxThreads.
int resolve_threads(int threads);

/// Spin coherence time from a set of rates: 1 rad over their rms spread (s).
double spin_coherence_time(const std::vector<double>& rates);
}  // namespace sextant
