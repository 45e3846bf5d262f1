#include "sextant/optics/spin_optimize.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/optics/optics.hpp"

namespace sextant {

BeamSpinOptics beam_spin_optics(const Ring& ring, Frame frame, int order, const Particles* beam, double step,
                                bool track_average) {
  const Ring r = frame.counter_rotating ? ring.counter_rotating() : ring;
  BeamSpinOptics b;
  b.frame = frame;
  b.so = spin_optics(r, order, step);
  const OpticsResult o = compute_optics(r, false);
  const double omega_s = constants::two_pi * o.synchrotron_tune / r.revolution_period();
  b.beta0 = r.reference.beta0;
  b.beta_z = omega_s > 0.0 ? std::abs(b.so.slip) * constants::c / (b.beta0 * omega_s)
                           : std::numeric_limits<double>::quiet_NaN();
  if (track_average) track_synchrotron_average(r, b.so, o.synchrotron_tune);
  if (beam) {
    b.predicted = predict_in_plane_rates(b.so, *beam, 0, beam->size(), r.kinematics(), omega_s);
    b.predicted_particles = beam->size();
    if (track_average) check_omitted_orders(r, b.so, r.kinematics(), o.synchrotron_tune, b.predicted);
  }
  return b;
}

PredictedFigures predicted_figures(const PredictedRates& p) {
  PredictedFigures f;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (p.rate.empty()) return {nan, nan, nan, nan};
  const auto n = static_cast<double>(p.rate.size());
  for (double r : p.rate) f.mean += r;
  f.mean /= n;
  for (double r : p.rate) f.rms += (r - f.mean) * (r - f.mean);
  f.rms = std::sqrt(f.rms / n);
  f.sct = f.rms > 0 ? 1.0 / f.rms : std::numeric_limits<double>::infinity();
  // The error needs each rate's (rates without theirs, e.g. a part of a prediction: NaN).
  const bool omitted = !p.omitted.empty();
  if (p.error.size() != p.rate.size() || (omitted && p.omitted.size() != p.rate.size())) {
    f.sct_error = nan;
    return f;
  }
  double e2 = 0.0;
  for (std::size_t i = 0; i < p.rate.size(); ++i) {
    const double e = p.error[i] + (omitted ? p.omitted[i] : 0.0);
    e2 += e * e;
  }
  f.sct_error = f.sct * std::sqrt(e2 / n) / f.rms;
  return f;
}

const std::vector<SpinObjective>& spin_objectives() {
  static const std::vector<SpinObjective> v = {
      {"sct", "the predicted spin coherence time, maximised: the square of the rms spread of the beam's predicted "
              "averaged in-plane rates, minimised"},
      {"mean_rate", "the beam-mean predicted rate, zeroed (its square minimised): what the paper's loop drives to zero"},
      {"zero", "chosen spin-optics coefficients zeroed (zero:NAME,NAME,...: columns of the spin-optics table; the sum "
               "of the squares of each over its value at the start minimised)"},
  };
  return v;
}

namespace {
struct Problem {
  const Ring* ring;
  const std::vector<OptimizedBeam>* beams;
  const SpinOptimizeSettings* s;
  const std::function<void(const SpinOptimizeStep&)>* progress;
  SpinOptimizeResult* out;
  std::vector<std::vector<double>> scale;  // zero: per beam, each coefficient's value at the start (0: 1)
  std::string failure;  // an evaluation's error (the minimiser is stopped)
  nlopt_opt opt = nullptr;
};

std::string knob_text(const SpinOptimizeSettings& s, const double* x) {
  std::ostringstream t;
  t.precision(10);
  for (std::size_t i = 0; i < s.knobs.size(); ++i) t << (i ? ", " : "") << s.knobs[i].name << " = " << x[i];
  return t.str();
}

// One beam's part of the objective (beam `k` of the problem).
double objective_of(const Problem& p, std::size_t k, const BeamSpinOptics& b, const PredictedFigures& f) {
  if (p.s->objective == "mean_rate") return f.mean * f.mean;
  if (p.s->objective != "zero") return f.rms * f.rms;
  double sum = 0.0;
  for (std::size_t i = 0; i < p.s->zero.size(); ++i) {
    const double v = p.s->zero[i].value(b) / p.scale[k][i];
    sum += v * v;
  }
  return sum;
}

// Each beam's spin optics at knobs x; `check`: with the tracked checks (the optimum's).
std::vector<BeamSpinOptics> evaluate(const Problem& p, const double* x, bool check = false) {
  Ring r = *p.ring;
  for (std::size_t i = 0; i < p.s->knobs.size(); ++i) r.set_knob(p.s->knobs[i].name, x[i]);
  r.prepare();
  std::vector<BeamSpinOptics> out;
  for (const OptimizedBeam& b : *p.beams) out.push_back(beam_spin_optics(r, b.frame, p.s->order, b.beam, 1e-4, check));
  return out;
}

double nlopt_objective(unsigned n, const double* x, double*, void* data) {
  auto& p = *static_cast<Problem*>(data);
  SpinOptimizeStep step;
  step.knobs.assign(x, x + n);
  try {
    // BOBYQA starts at the start, already evaluated (the same numbers: the same call).
    const bool at_start = p.out->history.empty() && std::equal(x, x + n, p.out->start.begin());
    const std::vector<BeamSpinOptics> all = at_start ? p.out->start_optics : evaluate(p, x);
    for (std::size_t k = 0; k < all.size(); ++k) {
      const BeamSpinOptics& b = all[k];
      if (!b.predicted.not_predicted.empty()) throw InputError(b.predicted.not_predicted);
      step.beams.push_back(predicted_figures(b.predicted));
      step.objective += objective_of(p, k, b, step.beams.back());
    }
    if (!std::isfinite(step.objective)) throw InputError("the objective is not finite");
  } catch (const InputError& e) {
    p.failure = "at " + knob_text(*p.s, x) + ": " + e.what();
    nlopt_force_stop(p.opt);
    return std::numeric_limits<double>::quiet_NaN();
  }
  p.out->history.push_back(step);
  if (*p.progress) (*p.progress)(step);
  return step.objective;
}

const char* stop_reason(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS: return "success";
    case NLOPT_STOPVAL_REACHED: return "objective reached its stop value";
    case NLOPT_FTOL_REACHED: return "objective tolerance reached";
    case NLOPT_XTOL_REACHED: return "knob tolerance reached";
    case NLOPT_MAXEVAL_REACHED: return "evaluation limit reached";
    case NLOPT_MAXTIME_REACHED: return "time limit reached";
    case NLOPT_ROUNDOFF_LIMITED: return "limited by round-off";
    case NLOPT_FORCED_STOP: return "stopped";
    case NLOPT_OUT_OF_MEMORY: return "out of memory";
    case NLOPT_INVALID_ARGS: return "invalid arguments";
    default: return "failure";
  }
}
}  // namespace

SpinOptimizeResult optimize_spin(const Ring& ring, Frame frame, const Particles& beam, const SpinOptimizeSettings& s,
                                 const std::function<void(const SpinOptimizeStep&)>& progress) {
  return optimize_spin(ring, {OptimizedBeam{frame, &beam}}, s, progress);
}

SpinOptimizeResult optimize_spin(const Ring& ring, const std::vector<OptimizedBeam>& beams,
                                 const SpinOptimizeSettings& s,
                                 const std::function<void(const SpinOptimizeStep&)>& progress) {
  if (beams.empty()) throw InputError("optimize: no beam given");
  bool known = false;
  for (const auto& o : spin_objectives()) known = known || s.objective == o.name;
  if (!known) throw InputError("optimize: objective '" + s.objective + "' (sct, mean_rate or zero:NAME,...)");
  if ((s.objective == "zero") != !s.zero.empty())
    throw InputError("optimize: the objective zero needs its coefficients (zero:NAME,...), and only it takes them");
  if (s.knobs.empty()) throw InputError("optimize: no knobs given");
  if (s.max_evaluations < 2) throw InputError("optimize: the evaluation limit must be at least 2");
  SpinOptimizeResult out;
  const std::size_t n = s.knobs.size();
  std::vector<double> lo(n), hi(n), step(n), xtol(n);
  for (std::size_t i = 0; i < n; ++i) {
    const OptimizedKnob& k = s.knobs[i];
    for (std::size_t j = 0; j < i; ++j)
      if (s.knobs[j].name == k.name) throw InputError("optimize: knob '" + k.name + "' is given twice");
    if (!ring.has_knob(k.name)) {
      std::string list;
      for (const auto& kn : ring.knobs()) list += (list.empty() ? "" : ", ") + kn.name;
      throw InputError("optimize: the ring has no knob '" + k.name + "' (knobs: " + list + ")");
    }
    if (!(std::isfinite(k.lower) && std::isfinite(k.upper) && k.lower < k.upper))
      throw InputError("optimize: knob '" + k.name + "' needs finite bounds, lower below upper");
    const double v = ring.knob(k.name);
    if (!(v >= k.lower && v <= k.upper)) {
      std::ostringstream t;
      t << "optimize: knob '" << k.name << "' starts at " << v << ", outside its bounds [" << k.lower << ", "
        << k.upper << "]";
      throw InputError(t.str());
    }
    out.start.push_back(v);
    lo[i] = k.lower;
    hi[i] = k.upper;
    // The first steps a tenth of the range, inside the bounds.
    step[i] = 0.1 * (k.upper - k.lower);
    xtol[i] = s.knob_tolerance * (k.upper - k.lower);
  }
  // The start first: a beam whose rates cannot be predicted is refused before the minimiser runs.
  Problem p{&ring, &beams, &s, &progress, &out, {}, {}};
  out.start_optics = evaluate(p, out.start.data());
  for (const BeamSpinOptics& b : out.start_optics) {
    if (!b.predicted.not_predicted.empty())
      throw InputError(std::string("optimize: the ") + b.frame.direction() +
                       " beam's rates cannot be predicted: " + b.predicted.not_predicted);
    p.scale.emplace_back();
    for (const ZeroedCoefficient& z : s.zero) {
      const double v = z.value(b);
      if (!std::isfinite(v)) throw InputError("optimize: the coefficient " + z.name + " is not finite at the start");
      p.scale.back().push_back(v != 0.0 ? std::abs(v) : 1.0);
    }
  }
  nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, static_cast<unsigned>(n));
  p.opt = opt;
  if (!opt) throw InputError("optimize: NLopt could not create its minimiser");
  nlopt_set_lower_bounds(opt, lo.data());
  nlopt_set_upper_bounds(opt, hi.data());
  nlopt_set_initial_step(opt, step.data());
  nlopt_set_xtol_abs(opt, xtol.data());
  nlopt_set_maxeval(opt, s.max_evaluations);
  nlopt_set_min_objective(opt, nlopt_objective, &p);
  std::vector<double> x = out.start;
  double f = 0;
  const nlopt_result r = nlopt_optimize(opt, x.data(), &f);
  nlopt_destroy(opt);
  if (!p.failure.empty()) throw InputError("optimize: the spin optics failed " + p.failure);
  if (r < 0 && r != NLOPT_ROUNDOFF_LIMITED) throw InputError(std::string("optimize: NLopt: ") + stop_reason(r));
  out.stop = stop_reason(r);
  out.converged = r == NLOPT_SUCCESS || r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED;
  out.optimum = x;
  out.optimum_optics = evaluate(p, x.data(), true);
  return out;
}
}  // namespace sextant
