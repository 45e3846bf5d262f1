#pragma once
// sextant optimize and sextant.optimize: knobs of a scenario's ring chosen from the spin
// optics (optics/spin_optimize.hpp), then confirmed by a tracked run of the scenario at
// the optimum with the loops off.
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "sextant/app/runner.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/optics/spin_optimize.hpp"

namespace sextant {

struct OptimizeRequest {
  /// "KNOB[=LOWER:UPPER],...": the knobs and their bounds; a knob in T/m^2 (the sextupole
  /// families) without bounds gets its start +- 0.01 T/m^2, any other knob needs them.
  std::string knobs;
  std::string objective = "sct";
  int max_evaluations = 200;
  /// The confirming run's tracking.duration (s): < 0 the scenario's own, 0 none.
  double confirm_duration = -1;
};

/// Tracked and predicted SCT at the optimum agree when they are within this fraction.
inline constexpr double kConfirmTolerance = 0.1;

struct OptimizeOutcome {
  SpinOptimizeSettings settings;
  SpinOptimizeResult result;
  std::vector<Frame> frames;  // the beams optimised together (beam.direction both: cw, ccw)
  double seconds = 0;          // wall time of the minimisation
  std::string ring_knobs;      // the scenario's ring.knobs that sets the optimum
  Scenario confirm_scenario;   // the confirming run's scenario (when it ran)
  std::unique_ptr<RunOutcome> confirm;
  double confirm_seconds = 0;
  /// The check of the prediction: tracked SCT over predicted SCT at the optimum, per beam
  /// (sct_ratio: the first beam's; NaN without a confirming run), and whether every
  /// beam's agree within kConfirmTolerance.
  std::vector<double> sct_ratios;
  double sct_ratio() const {
    return sct_ratios.empty() ? std::numeric_limits<double>::quiet_NaN() : sct_ratios.front();
  }
  bool confirmed = false;
  std::string verdict;  // what the comparison says, in words (a warning when they disagree)
  /// The prediction's own check, without the confirming run: its SCT error at the optimum
  /// (the coefficients' and the omitted orders', predicted_spin_coherence_time_error)
  /// within kConfirmTolerance of the SCT. Where it is not, the optimum lies where the
  /// terms the expansion leaves out set the spread (a warning says so).
  bool prediction_in_domain = false;
  /// The knobs whose optimum lies at a bound of their range (within kAtBound of the
  /// range): the minimiser stopped there, and the best setting may lie beyond it (a
  /// warning says so; widen the range to see).
  std::vector<std::string> at_bound;
  static constexpr double kAtBound = 1e-3;
  /// Everything above as the JSON optimize --json prints and Python returns.
  nlohmann::json to_json() const;
};

/// Parses the request against the scenario's ring, minimises, and tracks the optimum for
/// `confirm_duration` (PID loops off: the knobs stay where the minimiser left them;
/// output.hdf5 off, nothing written). `progress` sees each evaluation; `warn` the
/// confirming run's warnings.
OptimizeOutcome optimize_scenario(const Scenario& sc, const OptimizeRequest& req,
                                  const std::function<void(const SpinOptimizeStep&)>& progress = {},
                                  const std::function<void(const std::string&)>& warn = {});
}  // namespace sextant
