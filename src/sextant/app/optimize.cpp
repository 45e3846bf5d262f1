#include "sextant/app/optimize.hpp"

#include <chrono>
#include <sstream>

#include "sextant/app/summary_table.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"
#include "sextant/io/output.hpp"
#include "sextant/setup/build.hpp"

namespace sextant {
namespace {
std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" \t"));
  s.erase(s.find_last_not_of(" \t") + 1);
  return s;
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, sep);)
    if (!trim(item).empty()) out.push_back(trim(item));
  return out;
}

std::string shortest(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  for (int p = 1; p <= 17; ++p) {
    char c[40];
    std::snprintf(c, sizeof c, "%.*g", p, v);
    if (std::stod(c) == v) return c;
  }
  return b;
}

std::vector<OptimizedKnob> parse_knobs(const std::string& text, const Ring& ring) {
  std::vector<OptimizedKnob> out;
  for (const std::string& item : split(text, ',')) {
    OptimizedKnob k;
    const auto eq = item.find('=');
    k.name = trim(item.substr(0, eq));
    if (!ring.has_knob(k.name)) {
      std::string list;
      for (const auto& kn : ring.knobs()) list += (list.empty() ? "" : ", ") + kn.name;
      throw InputError("optimize --knobs: the ring has no knob '" + k.name + "' (knobs: " + list + ")");
    }
    std::string unit;
    for (const auto& kn : ring.knobs())
      if (kn.name == k.name) unit = kn.unit;
    if (eq == std::string::npos) {
      if (unit != "T/m^2")
        throw InputError("optimize --knobs: knob '" + k.name + "' (" + unit + ") needs its bounds: " + k.name +
                         "=LOWER:UPPER");
      const double v = ring.knob(k.name);
      k.lower = v - 0.01;
      k.upper = v + 0.01;
    } else {
      const std::string range = item.substr(eq + 1);
      const auto colon = range.find(':');
      const auto lo = colon == std::string::npos ? std::nullopt : parse_finite(trim(range.substr(0, colon)));
      const auto hi = colon == std::string::npos ? std::nullopt : parse_finite(trim(range.substr(colon + 1)));
      if (!lo || !hi || !(*lo < *hi))
        throw InputError("optimize --knobs: '" + item + "' is not KNOB=LOWER:UPPER with LOWER < UPPER");
      k.lower = *lo;
      k.upper = *hi;
    }
    out.push_back(k);
  }
  if (out.empty()) throw InputError("optimize --knobs: no knob given (e.g. --knobs sextupole.qf,sextupole.qd)");
  return out;
}

nlohmann::json prediction_json(const BeamSpinOptics& b) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& c : spin_optics_columns()) j[c.name] = json_cell(c, b);
  return j;
}
}  // namespace

OptimizeOutcome optimize_scenario(const Scenario& sc, const OptimizeRequest& req,
                                  const std::function<void(const SpinOptimizeStep&)>& progress,
                                  const std::function<void(const std::string&)>& warn) {
  OptimizeOutcome out;
  const Settings& s = sc.settings();
  const Ring ring = build_ring(sc);
  // The stored beams: each is predicted, and the objective sums over them.
  if (s.beam.direction != "ccw") out.frames.push_back(Frame::cw());
  if (s.beam.direction != "cw") out.frames.push_back(Frame::ccw());
  out.settings.knobs = parse_knobs(req.knobs, ring);
  out.settings.objective = req.objective;
  // zero:NAME,...: the spin-optics table's columns, read through the table's own getters
  // (the vertical rates in the lab frame of the beam, as the table gives them).
  if (req.objective.rfind("zero:", 0) == 0) {
    out.settings.objective = "zero";
    for (const std::string& item : split(req.objective.substr(5), ',')) {
      const std::string name = trim(item);
      const Column<BeamSpinOptics>* col = nullptr;
      for (const auto& c : spin_optics_columns())
        if (name == c.name && c.kind == ColumnKind::Real && c.value) col = &c;
      if (!col) {
        std::string list;
        for (const auto& c : spin_optics_columns())
          if (c.kind == ColumnKind::Real && c.value) list += (list.empty() ? "" : ", ") + std::string(c.name);
        throw InputError("optimize --objective zero: '" + name + "' is not a column of the spin optics (" + list + ")");
      }
      for (const auto& z : out.settings.zero)
        if (z.name == name) throw InputError("optimize --objective zero: '" + name + "' is given twice");
      const auto get = col->value;
      out.settings.zero.push_back({name, [get](const BeamSpinOptics& b) { return get(b, 0); }});
    }
  }
  out.settings.order = static_cast<int>(s.tracking.map.order);
  out.settings.max_evaluations = req.max_evaluations;
  std::vector<Particles> beams;
  for (const Frame f : out.frames) {
    std::vector<double> deltas;
    beams.push_back(build_beam(sc, f.counter_rotating ? ring.counter_rotating() : ring, deltas, f, warn));
  }
  std::vector<OptimizedBeam> optimized;
  for (std::size_t k = 0; k < beams.size(); ++k) optimized.push_back({out.frames[k], &beams[k]});
  const auto t0 = std::chrono::steady_clock::now();
  out.result = optimize_spin(ring, optimized, out.settings, progress);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // ring.knobs at the optimum: the scenario's own settings of other knobs kept.
  std::string knobs;
  for (const std::string& item : split(s.ring.knobs, ',')) {
    const std::string name = trim(item.substr(0, item.find('=')));
    bool optimized = false;
    for (const auto& k : out.settings.knobs) optimized = optimized || k.name == name;
    if (!optimized) knobs += (knobs.empty() ? "" : ",") + item;
  }
  for (std::size_t i = 0; i < out.settings.knobs.size(); ++i)
    knobs += (knobs.empty() ? "" : ",") + out.settings.knobs[i].name + "=" + shortest(out.result.optimum[i]);
  out.ring_knobs = knobs;
  for (std::size_t i = 0; i < out.settings.knobs.size(); ++i) {
    const auto& k = out.settings.knobs[i];
    const double v = out.result.optimum[i], margin = OptimizeOutcome::kAtBound * (k.upper - k.lower);
    const bool low = v <= k.lower + margin, high = v >= k.upper - margin;
    if (!low && !high) continue;
    out.at_bound.push_back(k.name);
    if (!warn) continue;
    std::ostringstream w;
    w.precision(6);
    w << "the optimum of " << k.name << " (" << v << ") is at the " << (low ? "lower" : "upper") << " bound of its range ("
      << (low ? k.lower : k.upper) << "): the minimiser stopped there, and the best setting may lie beyond it; widen "
      << "the range (--knobs " << k.name << "=LOWER:UPPER) to see";
    warn(w.str());
  }
  out.prediction_in_domain = true;
  for (const BeamSpinOptics& b : out.result.optimum_optics) {
    const PredictedFigures at = predicted_figures(b.predicted);
    if (at.sct_error <= kConfirmTolerance * at.sct) continue;
    out.prediction_in_domain = false;
    if (!warn) continue;
    std::ostringstream w;
    w.precision(3);
    w << "the " << b.frame.direction() << " beam's predicted SCT at the optimum (" << at.sct
      << " s) carries an error estimate of " << at.sct_error << " s, above " << kConfirmTolerance * 100
      << " % of it: the orders the expansion leaves out (measured by tracked check particles at the beam's largest "
         "amplitudes) set the spread there, outside the prediction's domain";
    if (!b.predicted.not_checked.empty()) w << " (omitted orders not checked: " << b.predicted.not_checked << ")";
    warn(w.str());
  }
  const double duration = req.confirm_duration < 0 ? s.tracking.duration : req.confirm_duration;
  if (duration > 0) {
    Scenario c = sc;
    c.set_field(&c.settings().ring.knobs, knobs, "optimize");
    c.set_field(&c.settings().control.pid.enabled, "false", "optimize");
    c.set_field(&c.settings().control.pid2.enabled, "false", "optimize");
    c.set_field(&c.settings().tracking.duration, shortest(duration), "optimize");
    c.set_field(&c.settings().output.hdf5, "false", "optimize");
    RunOptions opt;
    opt.record = false;
    opt.warn = warn;
    const auto t1 = std::chrono::steady_clock::now();
    out.confirm = std::make_unique<RunOutcome>(run_scenario(c, opt));
    out.confirm_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    out.confirm_scenario = c;
    // The run's beams in the order of out.frames (cw first when both are stored).
    const std::vector<const BeamResult*> tracked = out.confirm->result.beams();
    out.confirmed = true;
    std::ostringstream v;
    v.precision(4);
    for (std::size_t k = 0; k < out.frames.size() && k < tracked.size(); ++k) {
      const double predicted = predicted_figures(out.result.optimum_optics[k].predicted).sct;
      const BeamResult& r = *tracked[k];
      const double ratio = r.spin_coherence_time / predicted;
      out.sct_ratios.push_back(ratio);
      const bool ok = std::abs(ratio - 1.0) <= kConfirmTolerance;
      out.confirmed = out.confirmed && ok;
      if (out.frames.size() > 1) v << (k ? "; " : "") << out.frames[k].direction() << ": ";
      if (ok) {
        v << "the tracked SCT is " << ratio << " times the predicted one (within " << kConfirmTolerance * 100 << " %)";
      } else {
        v << "the tracked SCT (" << r.spin_coherence_time << " s) is " << ratio << " times the predicted one ("
          << predicted << " s), outside " << kConfirmTolerance * 100
          << " %: the optimum is not confirmed. Where the minimiser cancels the terms the prediction has, what is "
             "left is set by the terms it leaves out (higher orders in delta_hat and the actions, their cross terms) "
             "or is below what a tracked run of "
          << r.fit_synchrotron_periods
          << " synchrotron periods resolves; docs/theory.md, \"Knobs from the spin optics\"";
      }
    }
    out.verdict = v.str();
    if (!out.confirmed && warn) warn(out.verdict);
  } else {
    out.verdict = "not confirmed by tracking (no confirming run)";
  }
  return out;
}

nlohmann::json OptimizeOutcome::to_json() const {
  nlohmann::json j;
  j["objective"] = settings.objective;
  if (!settings.zero.empty()) {
    nlohmann::json names = nlohmann::json::array();
    for (const auto& z : settings.zero) names.push_back(z.name);
    j["zeroed"] = names;  // the objective zero's coefficients
  }
  j["beam"] = frames.size() > 1 ? "both" : frames.front().direction();
  j["minimiser"] = "NLopt LN_BOBYQA";
  j["stop"] = result.stop;
  j["converged"] = result.converged;
  j["evaluations"] = result.history.size();
  j["seconds"] = seconds;
  j["ring_knobs"] = ring_knobs;
  j["sct_ratio"] = number_or_null(sct_ratio());
  j["confirmed"] = confirmed;
  j["prediction_in_domain"] = prediction_in_domain;
  j["at_bound"] = at_bound;
  j["verdict"] = verdict;
  nlohmann::json ks = nlohmann::json::array();
  for (std::size_t i = 0; i < settings.knobs.size(); ++i)
    ks.push_back({{"name", settings.knobs[i].name},
                  {"lower", settings.knobs[i].lower},
                  {"upper", settings.knobs[i].upper},
                  {"start", result.start[i]},
                  {"optimum", result.optimum[i]}});
  j["knobs"] = ks;
  // The first beam's spin optics (cw when both are stored), and every beam's by name.
  j["start"] = prediction_json(result.at_start());
  j["optimum"] = prediction_json(result.at_optimum());
  nlohmann::json per = nlohmann::json::object();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    nlohmann::json& b = per[frames[k].direction()];
    b["start"] = prediction_json(result.start_optics[k]);
    b["optimum"] = prediction_json(result.optimum_optics[k]);
    b["sct_ratio"] = k < sct_ratios.size() ? number_or_null(sct_ratios[k]) : nlohmann::json(nullptr);
  }
  j["beams"] = per;
  auto figures_json = [](const PredictedFigures& f) {
    return nlohmann::json{{"predicted_spin_rate_mean", number_or_null(f.mean)},
                          {"predicted_spin_rate_rms", number_or_null(f.rms)},
                          {"predicted_spin_coherence_time", number_or_null(f.sct)}};
  };
  nlohmann::json h = nlohmann::json::array();
  for (const auto& st : result.history) {
    nlohmann::json e = figures_json(st.figures());
    e["knobs"] = st.knobs;
    e["objective"] = number_or_null(st.objective);
    if (frames.size() > 1) {  // each beam's, beside the first's
      nlohmann::json b = nlohmann::json::object();
      for (std::size_t k = 0; k < frames.size(); ++k) b[frames[k].direction()] = figures_json(st.beams[k]);
      e["beams"] = b;
    }
    h.push_back(e);
  }
  j["history"] = h;
  if (confirm) {
    nlohmann::json c = nlohmann::json::object();
    for (const auto& col : summary_columns())
      if (!col.present || col.present(*confirm)) c[col.name] = json_cell(col, *confirm);
    c["seconds"] = confirm_seconds;
    c["warnings"] = confirm->warnings;
    j["confirm"] = c;
  } else {
    j["confirm"] = nullptr;
  }
  return j;
}
}  // namespace sextant
