#pragma once
#include <atomic>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "sextant/control/control_system.hpp"
#include "sextant/diagnostics/beam_snapshots.hpp"
#include "sextant/diagnostics/polyfit.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/run/beam_run.hpp"
#include "sextant/run/result_tables.hpp"
#include "sextant/tracking/gas_scattering.hpp"
#include "sextant/tracking/rf_noise.hpp"
#include "sextant/tracking/ibs_kicks.hpp"
#include "sextant/tracking/pacer.hpp"

namespace sextant {

/// Derived numbers of a run, shared by summary.json, scans and Python.
/// The lowest map order accepted where a vertical spin rate is the result (an EDM, or
/// both beams): map_settings refuses a lower one.
inline constexpr int64_t kMinVerticalMapOrder = 3;

struct RunSummary {
  Poly2 rate_vs_delta;         // spin_rate = c0 + c1 delta + c2 delta^2 over the particles (rad/s)
  double sx_drift = 0;         // d<s_x>/dt over the fit window, from the per-turn beam mean (rad/s)
  double final_mean_sx = 0;    // beam <s_x> over the last controller period
  double fit_start_time = 0;   // s
  std::string rate_fit;        // "linear" or "synchrotron"
  double loop_rate_slope = 0;  // d(rate)/dk_s of the sign check (rad/s per T/m^2), 0 if not run
  // control.scheme = response_matrix: the loop's response matrix as control.response.matrix
  // takes it ("R00 R01; R10 R11", rad/s per knob unit; empty otherwise).
  std::string response_matrix;
  // control.response.measure = lock_in, two cycles or more: each response's standard error
  // from the cycles' spread, in the same layout.
  std::string response_matrix_error;
};

/// Everything a run produced.
struct RunOutcome {
  Scenario scenario;
  Ring ring;  // the ring of the first beam (beam.direction = ccw: the counter-rotating ring)
  RunResult result;
  std::unique_ptr<ControlSystem> control;
  RunSummary summary;
  std::vector<std::string> warnings;
  std::unique_ptr<BeamSnapshots> snapshots;  // output.openpmd: the beam at chosen turns
  // beam.direction = both: the counter-clockwise beam's ring (Ring::counter_rotating of
  // `ring`, following its knobs during the run).
  std::unique_ptr<Ring> counter_ring;
  std::string polarimeter_beam = "cw";  // the beam the polarimeter read: cw, ccw or mean
  std::unique_ptr<Pacer> pacer;         // tracking.pace (and the loop's timing: real_time_factor)
  std::unique_ptr<GasScattering> gas;   // ring.gas: the residual gas's kicks (null: none)
  std::unique_ptr<RfNoise> rf_noise;    // ring.rf.noise: the RF system's noise (null: none)
  RfNoiseGrowth rf_noise_growth;        // its predicted growth of synchrotron oscillations (per turn)
  std::unique_ptr<IbsKicks> ibs;        // ring.ibs: intrabeam scattering's kicks (null: none)
};

struct RunOptions {
  int threads = -1;  // -1: tracking.threads
  bool record = true;
  std::function<void(double)> progress;
  std::function<void(const std::string&)> warn;  // warnings as they arise (also kept in RunOutcome)
  // Checkpoints: with checkpoint_dir set, DIR/scenario.yaml and DIR/checkpoint.bin are
  // written (atomically) every output.checkpoint_interval s of wall time and when *stop
  // becomes non-zero; `resume` is the content of a checkpoint.bin to continue from.
  std::string checkpoint_dir;
  const std::atomic<int>* stop = nullptr;
  const std::string* resume = nullptr;
  const class Comm* comm = nullptr;  // MPI: the beam's particles are split over its ranks
  // A controller in place of the built-in PIDs (control.pid.enabled and the families
  // stay as the scenario says; called once per controller period on rank 0).
  Controller controller;
  // Observers of the caller's own, after the control system (e.g. Python callbacks).
  std::vector<Observer*> observers;
  // Knob values set on the built ring before anything else (a response test run's
  // stepped family).
  std::vector<std::pair<std::string, double>> knobs;
};

/// A signal (SIGINT, SIGTERM) arrived before the tracking began (nothing to resume), or
/// during a scan (`during_scan`: the points not done were not run).
struct Interrupted : SignalStop {
  Interrupted(int sig, const std::string& stage, bool during_scan = false)
      : SignalStop(sig, "interrupted by signal " + std::to_string(sig) + " while " + stage +
                            (during_scan ? " (a scan is not resumed: run it again)"
                                         : " (before any tracking: nothing to resume)")) {}
};

/// What a checkpoint records of the run that wrote it: a hash of the scenario's
/// physics keys, of the ring as built and of the ramp file's content.
uint64_t run_fingerprint(const Scenario& sc, const Ring& ring);

/// Number of turns for tracking.duration.
int64_t turns_for(const Scenario& sc, const Ring& ring);

/// What the run of `sc` would need (both beams' particles when beam.direction = both),
/// refused with InputError beyond its limits (check_resources): what run and check do
/// before the beam is built.
struct ResourceEstimate checked_run_resources(const Scenario& sc, const Ring& ring, int threads);

/// The beam the polarimeter reads, control.polarimeter.beam with auto resolved (cw, ccw
/// or mean); InputError when beam.direction does not store it.
std::string polarimeter_beam(const Scenario& sc);

/// control.pid.check_sign: d(rate)/dk_s of the polarimeter's beam for the first loop's
/// knob (knob_rate_slope at delta = +-sigma) and, when the gains give positive feedback,
/// the warning (empty otherwise). `ring` is the first beam's, `counter` the ccw beam's of
/// a two-beam run (else null). What run prints and check prints.
struct LoopSign {
  double slope = 0;
  std::string warning;
};
LoopSign check_loop_sign(const Scenario& sc, const Ring& ring, const Ring* counter, const std::string& pol,
                         const class ControlSystem& control);

/// Builds the ring, beam and control loops of a scenario, checks the loop sign, tracks,
/// and summarises.
RunOutcome run_scenario(const Scenario& sc, const RunOptions& opt = {});
/// The maps' settings of a run in map mode (tracking.mode = map): order and nodes from
/// tracking.map.*, and as map parameters every knob the run moves: the loops' knobs
/// (a box of tracking.map.knob_width about their start), the stray vertical field (the
/// box it is drawn in) and the ramped knobs (the range they sweep).
MapSettings map_settings(const Scenario& sc, const class ControlSystem& control, const class KnobRamp* ramp);
/// The maps' own settings (tracking.map.order, knob_nodes) without map knobs: the ring
/// as it is (sextant bench).
MapSettings map_settings(const Scenario& sc);

/// The scenario of the pilot bunch (beam.pilot.*): the beam's keys with its particles,
/// its factors on the emittances and the momentum spread, and its own seed.
Scenario pilot_scenario(const Scenario& sc);
/// control.response.test_time's default: two synchrotron periods (1000 turns without RF).
double response_test_time(const Ring& ring);
/// The response matrix of control.scheme = response_matrix: control.response.matrix, or
/// measured by test runs of the scenario (every loop off, control.response.test_time
/// long), family f's knob at its start +-control.response.step: each signal's <s_x>
/// (the beam's, the pilot bunch's) averaged over each controller period with the
/// polarimeter's noise, its slope fitted by least squares; R[b][f] the central
/// difference of signal b's slopes (rad/s per knob unit).
std::vector<std::vector<double>> response_matrix(const Scenario& sc, const Ring& ring, const class ControlSystem& control,
                                                 const RunOptions& opt);

/// In-plane spin rate of a particle on its closed orbit at delta, RF off: the one-turn
/// angle advance over its own revolution time (rad/s).
double closed_orbit_rate(const Ring& ring, double delta);

/// Slope d(rate)/dk of the even (second-order) part of the spin rate of closed-orbit
/// particles at +-delta, RF off, by a central difference in the knob (+-dk): the sign of
/// the sextupoles' effect that the loop acts on (rad/s per knob unit).
double knob_rate_slope(const Ring& ring, const std::string& knob, double delta, double dk);

/// In-plane spin rate of a particle launched on its closed orbit at delta (tau = 0) and
/// tracked with RF for `turns` (a whole synchrotron period: the synchrotron-averaged rate).
double synchrotron_averaged_rate(const Ring& ring, double delta, int64_t turns);
/// The same slope as knob_rate_slope for synchrotron-averaged rates (one synchrotron
/// period, 1/Q_s turns rounded, at +-delta): what a loop acts on when the ring has RF.
double averaged_knob_rate_slope(const Ring& ring, const std::string& knob, double delta, double dk);

struct ScanRow {
  std::string text;  // the value as given
  double value = 0;
  double spin_rate_mean = 0, spin_rate_rms = 0, slope = 0, curvature = 0, sct = 0;
  double final_sextupole_strength = 0, polarization = 0, sx_drift = 0, wall_seconds = 0;
  std::size_t lost = 0;
};
/// A scan's rows as a declared table (run/result_tables.hpp): scan.csv (its first column
/// named after the scanned key), the MPI reduction of the rows and sextant.Scan.
const std::vector<Column<ScanRow>>& scan_columns();
struct ScanResult {
  std::string key;
  std::vector<ScanRow> rows;
  Poly2 fit;                 // spin_rate_mean = c0 + c1 value (linear), over the points with a rate
  std::size_t fitted_points = 0;
  double zero_crossing = 0;  // -c0/c1 (NaN if c1 = 0)
  double wall_seconds = 0;
  int threads = 1;
};

/// "v1,v2,..." or "start:stop:count" (count >= 2 values, both ends included).
std::vector<std::string> parse_scan_values(const std::string& text);

/// Runs one point per value (key set to it; several comma-separated keys all take the
/// value, for sweeps at a fixed ratio such as control.pid.kp,control.pid.kd); with MPI
/// ranks, point i runs on rank i mod size and every rank gets all rows, points in parallel over `threads` (each
/// point single-threaded, so the result does not depend on the thread count), writing
/// each point's run directory under out_dir/points/NNN_value when out_dir is not empty.
/// *stop non-zero (a signal): the running points end after their current turn, no further
/// point starts, and Interrupted is thrown once every thread has left its point.
/// The scenarios of a scan's points, each validated and its ring built (InputError
/// naming the point otherwise): what run_scan checks before it runs any.
std::vector<Scenario> scan_points(const Scenario& base, const std::string& key, const std::vector<std::string>& values);

ScanResult run_scan(const Scenario& base, const std::string& key, const std::vector<std::string>& values,
                    const std::string& out_dir, int threads, const std::function<void(double)>& progress = {},
                    const class Comm* comm = nullptr, const std::atomic<int>* stop = nullptr);
}  // namespace sextant
