#pragma once
// Knobs chosen from the spin optics, without tracking (docs/theory.md, "Knobs from the
// spin optics"): a beam's averaged in-plane rates predicted from the maps' coefficients
// (predict_in_plane_rates) are a smooth function of the ring's knobs (the sextupole
// families enter the field linearly), so a bounded derivative-free minimiser (NLopt's
// BOBYQA: Powell's quadratic models, M. J. D. Powell, "The BOBYQA algorithm for bound
// constrained optimization without derivatives", Cambridge NA2009/06) finds the knob
// values that maximise the predicted spin coherence time (objective sct: the rms spread
// of the rates, squared), zero the beam-mean rate (mean_rate: its square) or zero chosen
// coefficients of the spin optics (zero), in tens of evaluations of a third of a second.
#include <functional>
#include <string>
#include <vector>

#include "sextant/core/frame.hpp"
#include "sextant/core/particles.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/optics/spin_optics.hpp"

namespace sextant {

/// The spin optics of one beam of `ring` (the clockwise ring: the counter-clockwise beam
/// gets Ring::counter_rotating of it) and, when `beam` is given (in that beam's frame),
/// its particles' predicted rates: what optics --spin, Ring.predicted_sct and the
/// optimiser share (`step`: spin_optics' momentum step). track_average: the tracked
/// checks — the synchrotron average measured beside the formula
/// (track_synchrotron_average) and, with a beam, the orders its prediction omits
/// (check_omitted_orders); optics --spin, Ring.spin_optics and the optimiser's optimum
/// do, the optimiser's other evaluations do not.
BeamSpinOptics beam_spin_optics(const Ring& ring, Frame frame, int order, const Particles* beam, double step = 1e-4,
                                bool track_average = false);

/// The figures of a prediction the optimiser and its reports use.
struct PredictedFigures {
  double mean = 0, rms = 0, sct = 0;  // rad/s, rad/s, s (1 rad over rms; inf when rms = 0)
  /// The SCT's error (s): the rms over the beam of each rate's error (its coefficients'
  /// estimate, plus the omitted orders' where check_omitted_orders ran), over the rms
  /// spread, times the SCT (the rms of the errors bounds the change of the rms spread).
  double sct_error = 0;
};
PredictedFigures predicted_figures(const PredictedRates& p);

struct OptimizedKnob {
  std::string name;
  double lower = 0, upper = 0;  // the bounds (knob unit)
};
/// A coefficient of the spin optics the objective `zero` drives to zero (a column of
/// the spin-optics table, read by the caller's getter: the optics do not know the table).
struct ZeroedCoefficient {
  std::string name;
  std::function<double(const BeamSpinOptics&)> value;
};
struct SpinOptimizeSettings {
  std::vector<OptimizedKnob> knobs;
  std::string objective = "sct";  // sct | mean_rate | zero (spin_objectives())
  /// For `zero`: the coefficients; the objective is the sum over them of (value / value at
  /// the start)^2 (a start value of 0 counts as 1), dimensionless.
  std::vector<ZeroedCoefficient> zero;
  int order = 3;                  // of the maps the spin optics compare with
  int max_evaluations = 200;
  double knob_tolerance = 1e-6;   // relative to each knob's range: BOBYQA stops when a step moves every knob less
};
/// The objectives, with what each minimises.
struct SpinObjective {
  const char* name;
  const char* meaning;
};
const std::vector<SpinObjective>& spin_objectives();

struct SpinOptimizeStep {
  std::vector<double> knobs;
  double objective = 0;  // the minimised value, summed over the beams (rad^2/s^2; zero: dimensionless)
  std::vector<PredictedFigures> beams;  // each beam's, in the order the beams were given
  const PredictedFigures& figures() const { return beams.front(); }  // the first beam's
};
struct SpinOptimizeResult {
  std::vector<double> start, optimum;  // knob values
  /// Each beam's spin optics at the start and at the optimum (the optimum's with the
  /// tracked checks: check_omitted_orders), in the order the beams were given.
  std::vector<BeamSpinOptics> start_optics, optimum_optics;
  const BeamSpinOptics& at_start() const { return start_optics.front(); }
  const BeamSpinOptics& at_optimum() const { return optimum_optics.front(); }
  std::vector<SpinOptimizeStep> history;  // every evaluation, in order
  std::string stop;                       // why the minimiser stopped
  bool converged = false;                 // stopped by its tolerances (not the evaluation limit or a failure)
};

/// Minimises the objective over the knobs within their bounds, starting from the ring's
/// values (which must lie within them), for `beam` (the scenario's, in `frame`; its
/// coordinates at s = 0 stay as they are while the knobs move). The ring is not changed.
/// InputError when the rates cannot be predicted (no RF, no linear optics: the reason),
/// a knob is unknown, or an evaluation fails (the knob values and why).
SpinOptimizeResult optimize_spin(const Ring& ring, Frame frame, const Particles& beam, const SpinOptimizeSettings& s,
                                 const std::function<void(const SpinOptimizeStep&)>& progress = {});
/// A beam the optimiser predicts: its frame and its particles (in that frame).
struct OptimizedBeam {
  Frame frame;
  const Particles* beam;
};
/// The same over several beams (both of a two-beam ring): the objective is the sum of
/// each beam's (sct: the sum of the squares of their rms spreads; mean_rate: of their
/// means; zero: each beam's coefficients over their own start values).
SpinOptimizeResult optimize_spin(const Ring& ring, const std::vector<OptimizedBeam>& beams,
                                 const SpinOptimizeSettings& s,
                                 const std::function<void(const SpinOptimizeStep&)>& progress = {});
}  // namespace sextant
