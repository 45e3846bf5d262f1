#include "sextant/app/runner.hpp"

#include <algorithm>
#include <fstream>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>

#include "sextant/app/resources.hpp"
#include "sextant/app/run_directory.hpp"
#include "sextant/app/run_outputs.hpp"
#include "sextant/control/knob_ramp.hpp"
#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/core/yaml_document.hpp"
#include "sextant/diagnostics/linear_fit.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/io/output.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/parallel/comm.hpp"
#include "sextant/tracking/tracker.hpp"

namespace sextant {

int64_t turns_for(const Scenario& sc, const Ring& ring) {
  const Settings& s = sc.settings();
  return std::max<int64_t>(1, std::llround(std::ceil(s.tracking.duration * ring.revolution_frequency() - 1e-9)));
}

namespace {
// In-plane spin rate of a particle launched on its closed orbit at delta (tau = 0) and
// tracked `turns` turns (with RF or not): the spin angle gathered element by element over
// the particle's own time.
double tracked_spin_rate(const Ring& ring, double delta, int64_t turns, bool rf) {
  ParticleState p = to_state(closed_orbit(ring, delta));
  const double tau0 = p.tau;
  double total = 0.0;
  const TrackOptions opt{true, rf};
  for (int64_t t = 0; t < turns; ++t)
    for (std::size_t i = 0; i < ring.elements.size(); ++i) {
      const double before = std::atan2(p.sx, p.ss);
      if (track_elements(ring, p, i, i + 1, t, opt) >= 0)
        throw InputError("the spin rate at delta = " + std::to_string(delta) + ": the particle is lost");
      total += std::remainder(std::atan2(p.sx, p.ss) - before, constants::two_pi);
    }
  const double time = static_cast<double>(turns) * ring.revolution_period() - (p.tau - tau0) / constants::c;
  return total / time;
}

// d/dk of the even part of rate(ring, +-delta), by a central difference (+-dk).
template <class Rate>
double even_rate_slope(const Ring& ring0, const std::string& knob, double delta, double dk, Rate rate) {
  Ring ring = ring0;
  const double k0 = ring.knob(knob);
  auto even = [&](double k) {
    ring.set_knob(knob, k);
    return 0.5 * (rate(ring, delta) + rate(ring, -delta));
  };
  return (even(k0 + dk) - even(k0 - dk)) / (2.0 * dk);
}
}  // namespace

double closed_orbit_rate(const Ring& ring, double delta) { return tracked_spin_rate(ring, delta, 1, false); }

double knob_rate_slope(const Ring& ring, const std::string& knob, double delta, double dk) {
  return even_rate_slope(ring, knob, delta, dk, closed_orbit_rate);
}

double synchrotron_averaged_rate(const Ring& ring, double delta, int64_t turns) {
  // Over whole synchrotron periods the particle goes round its ellipse: the averaged rate.
  return tracked_spin_rate(ring, delta, turns, true);
}

double averaged_knob_rate_slope(const Ring& ring, const std::string& knob, double delta, double dk) {
  const int64_t turns = std::max<int64_t>(1, std::llround(1.0 / synchrotron_mode(ring).tune));
  return even_rate_slope(ring, knob, delta, dk, [turns](const Ring& r, double d) {
    return synchrotron_averaged_rate(r, d, turns);
  });
}

namespace {
std::string exact(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
}  // namespace

Scenario pilot_scenario(const Scenario& sc) {
  const Settings& s = sc.settings();
  Scenario p = sc;
  const std::string origin = "beam.pilot";
  const auto& pl = s.beam.pilot;
  p.set(sc.key_of(&s.beam.particles), std::to_string(pl.particles), origin);
  p.set(sc.key_of(&s.beam.pilot.particles), "0", origin);
  auto scale = [&](const double& key, double factor) {
    if (key != 0.0) p.set(sc.key_of(&key), exact(key * factor), origin);
  };
  scale(s.beam.transverse.emittance_x, pl.emittance_x_factor);
  scale(s.beam.transverse.normalized_emittance_x, pl.emittance_x_factor);
  scale(s.beam.transverse.emittance_y, pl.emittance_y_factor);
  scale(s.beam.transverse.normalized_emittance_y, pl.emittance_y_factor);
  scale(s.beam.momentum.sigma, pl.momentum_spread_factor);
  // Its own draws (a transverse disk, a random momentum distribution, a bunch).
  p.set(sc.key_of(&s.beam.seed), std::to_string(s.beam.seed ^ 0x5A17), origin);
  return p;
}

double response_test_time(const Ring& ring) {
  const double T0 = ring.revolution_period();
  return ring.active_rf() ? 2.0 / synchrotron_mode(ring).tune * T0 : 1000.0 * T0;
}

std::vector<std::vector<double>> response_matrix(const Scenario& sc, const Ring& ring, const ControlSystem& control,
                                                 const RunOptions& opt) {
  const Settings& s = sc.settings();
  const auto& fams = control.families();
  const std::size_t n = fams.size();
  if (!s.control.response.matrix.empty()) {
    NumberRows rows = parse_rows(s.control.response.matrix);
    if (!rows.bad.empty())
      throw InputError(sc.where(&s.control.response.matrix) + ": '" + rows.bad + "' is not a number");
    const std::vector<std::vector<double>>& r = rows.rows;
    if (r.size() != n)
      throw InputError(sc.where(&s.control.response.matrix) + ": " + std::to_string(r.size()) + " row(s) for " +
                       std::to_string(n) + " signals");
    for (const auto& v : r)
      if (v.size() != n)
        throw InputError(sc.where(&s.control.response.matrix) + ": each row needs " + std::to_string(n) +
                         " responses (one per family)");
    return r;
  }
  // The test runs: every loop off, the polarimeter as the scenario has it.
  double test = s.control.response.test_time;
  if (test == 0.0) test = response_test_time(ring);
  Scenario t = sc;
  const std::string origin = "control.response (test run)";
  for (const bool* b : {&s.control.pid.enabled, &s.control.pid2.enabled, &s.control.pid.check_sign,
                        &s.output.hdf5, &s.output.figures, &s.output.openpmd})
    t.set(sc.key_of(b), "false", origin);
  t.set(sc.key_of(&s.control.scheme), "one_signal", origin);
  // Element tracking: a few synchrotron periods cost less than the maps' set-up.
  t.set(sc.key_of(&s.tracking.mode), "element", origin);
  t.set(sc.key_of(&s.tracking.duration), exact(test), origin);
  RunOptions o;
  o.threads = opt.threads;
  o.record = false;
  o.stop = opt.stop;
  const PolarimeterSettings& pol = control.polarimeter();
  std::mt19937_64 rng(pol.seed ^ 0x7E57E57E57E57E57ull);
  std::normal_distribution<double> g(0.0, pol.noise > 0 ? pol.noise : 1.0);
  // Slope of each signal: the period means of <s_x> plus noise, fitted against time.
  auto slopes = [&](const std::string& knob, double value) {
    o.knobs = {{knob, value}};
    const RunOutcome r = run_scenario(t, o);
    std::vector<double> out;
    for (const BeamResult* b : r.result.beams()) {
      const auto& tm = b->turn_means;
      if (b->turn_stride != 1 || tm.size() < 3)
        throw InputError("control.response: the test run recorded too few turns to fit (lengthen control.response.test_time)");
      const auto per = static_cast<std::size_t>(pol.turns_per_period);
      OnlineLinearFit fit;
      for (std::size_t k = 1; k + per <= tm.size(); k += per) {
        double y = 0, time = 0;
        for (std::size_t j = k; j < k + per; ++j) {
          y += tm[j].mean_sx;
          time += tm[j].time;
        }
        y /= static_cast<double>(per);
        if (pol.noise > 0) y += g(rng);
        fit.add(time / static_cast<double>(per), y);
      }
      if (fit.n < 3) throw InputError("control.response: the test run spans fewer than 3 controller periods (lengthen control.response.test_time)");
      out.push_back(fit.slope());
    }
    return out;
  };
  std::vector<std::vector<double>> R(n, std::vector<double>(n, 0.0));
  const double dk = s.control.response.step;
  for (std::size_t f = 0; f < n; ++f) {
    const double k0 = ring.knob(fams[f].knob);
    const auto up = slopes(fams[f].knob, k0 + dk), down = slopes(fams[f].knob, k0 - dk);
    if (up.size() != n) throw InputError("control.response: the test run has " + std::to_string(up.size()) + " signals for " + std::to_string(n) + " families");
    for (std::size_t b = 0; b < n; ++b) R[b][f] = (up[b] - down[b]) / (2.0 * dk);
  }
  return R;
}

uint64_t run_fingerprint(const Scenario& sc, const Ring& ring) {
  // The scenario's physics (every key but outputs, threads, the memory limit and the
  // names of files, whose contents enter through the ring and the ramp), then the ring.
  std::string text;
  const std::string& threads_key = sc.key_of(&sc.settings().tracking.threads);
  const std::string& memory_key = sc.key_of(&sc.settings().tracking.memory_limit);
  for (const auto& k : scenario_schema()) {
    if (k.key.rfind("output.", 0) == 0 || k.key == threads_key || k.key == memory_key) continue;
    const auto& files = file_keys();
    if (std::find(files.begin(), files.end(), k.key) != files.end()) continue;
    std::string v = sc.str(k.key);
    if (k.type == KeySpec::Real) {  // by value: "0.05" and "0.050000000000000003" are one number
      char b[40];
      std::snprintf(b, sizeof b, "%.17g", sc.real(k.key));
      v = b;
    }
    text += k.key + "=" + v + "\n";
  }
  // The ring by value (+0.0 makes -0.0 and 0.0 one value: a knob set to 0 writes -0.0
  // through a factor of -1, where a ring file wrote 0).
  std::vector<double> v = {ring.vertical_field, ring.radial_field};
  for (const auto& e : ring.elements) param_values(e, v);
  for (const auto& k : ring.knobs()) v.push_back(k.value);
  Writer w;
  for (double& x : v) x += 0.0;
  w.vec(v);
  // The knobs' bindings: a PALS Controller's factor changed from -2 to -4 in inputs/
  // resumed (at k_s = 0 the elements read the same).
  for (const auto& k : ring.knobs()) {
    w.str(k.name);
    for (const auto& b : k.bindings) {
      w.pod<uint64_t>(b.element);
      w.str(b.param);
      w.pod(b.factor);
    }
  }
  // The content of every file the scenario names, not its name: the ring file, the ramps,
  // the beam file (an edited beam file resumed, its new initial conditions in particles.csv
  // beside the old particles' results).
  uint64_t files = fnv1a(text);
  for (const auto& key : file_keys()) {
    const std::string& name = sc.str(key);
    if (name.empty()) continue;
    std::ifstream in(sc.resolve(name), std::ios::binary);
    if (!in) {  // a file the run does not read (a lattice_file beside another preset), or reads and refuses itself
      files = fnv1a("unreadable " + key, files);
      continue;
    }
    std::string chunk(1 << 20, '\0');
    while (in) {
      in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
      files = fnv1a(std::string_view(chunk.data(), static_cast<std::size_t>(in.gcount())), files);
    }
    files = fnv1a(key, files);
  }
  return fnv1a(w.data(), files);
}

namespace {
// Map mode's shadows where a growing beam's extremes are expected to be at the run's end:
// the injected beam's largest action in each plane (about each particle's closed orbit)
// and largest |delta|, plus the three-sigma tail of the growth the residual gas (<J> by
// turns beta(0) kick^2 / 2) and intrabeam scattering's heating (its bunch model's
// prediction) add by diffusion. One shadow per plane that grows, and one with all of
// them; none when nothing grows. (The RF noise's growth of the synchrotron amplitude is
// not included.)
std::vector<ParticleState> grown_beam_shadows(const Ring& ring, const Particles& beam,
                                              const GasScattering* gas, const IbsKicks* ibs, int64_t turns) {
  if (!gas && !ibs) return {};
  const TwissPoint t = compute_optics(ring, true).twiss.front();
  const double beta0 = ring.reference.beta0;
  double jx = 0, jy = 0, dmax = 0;  // the injected extremes
  for (std::size_t i = 0; i < beam.size(); ++i) {
    if (beam.lost[i]) continue;
    const double d = beam.ptau[i] / beta0;
    const BetatronActions j = betatron_actions(t, beam.x[i], beam.px[i], beam.y[i], beam.py[i], d);
    jx = std::max(jx, j.x);
    jy = std::max(jy, j.y);
    dmax = std::max(dmax, std::abs(d));
  }
  // The growth of <J> (and of sigma_delta^2) over the run: the gas's, and intrabeam
  // scattering's by its bunch model (heating only).
  double dex = 0, dey = 0, dsd2 = 0;
  const double n = static_cast<double>(turns);
  if (gas) {
    dex += n * t.beta_x * gas->settings().kick_x * gas->settings().kick_x / 2;
    dey += n * t.beta_y * gas->settings().kick_y * gas->settings().kick_y / 2;
  }
  if (ibs) {
    const IbsBeam& now = ibs->bunch();
    const IbsBeam end = ibs->predict(turns);
    dex += std::max(0.0, end.emittance_x - now.emittance_x);
    dey += std::max(0.0, end.emittance_y - now.emittance_y);
    dsd2 += std::max(0.0, end.sigma_delta * end.sigma_delta - now.sigma_delta * now.sigma_delta);
  }
  // Both grow by diffusion (random kicks): the extreme particle's J by the growth's
  // three-sigma tail, 4.5 times its mean; |delta| by three sigma of its growth.
  const double jxe = jx + 4.5 * dex, jye = jy + 4.5 * dey, de = std::sqrt(dmax * dmax + 9 * dsd2);
  const bool grow_x = dex > 0, grow_y = dey > 0, grow_d = dsd2 > 0;
  auto at = [&](double j_x, double j_y, double d) {
    ParticleState p;
    const double ax = std::sqrt(2 * j_x * t.beta_x), ay = std::sqrt(2 * j_y * t.beta_y);
    p.x = t.x_co + ax + t.dx * d;
    p.px = t.px_co - t.alpha_x * ax / t.beta_x + t.dpx * d;
    p.y = t.y_co + ay;
    p.py = t.py_co - t.alpha_y * ay / t.beta_y;
    p.ptau = beta0 * d;
    return p;
  };
  std::vector<ParticleState> out;
  if (grow_x) out.push_back(at(jxe, 0, 0));
  if (grow_y) out.push_back(at(0, jye, 0));
  if (grow_d) out.push_back(at(0, 0, de));
  if (out.size() > 1) out.push_back(at(jxe, jye, de));
  return out;
}

// A signal during set-up ends the run before any tracking (nothing to resume).
void check_stop(const RunOptions& opt, const char* stage) {
  if (opt.stop && opt.stop->load() != 0) throw Interrupted(opt.stop->load(), stage);
}
}  // namespace

const std::vector<Column<ScanRow>>& scan_columns() {
  using R = ScanRow;
  using K = ColumnKind;
  // Each row: name, unit, meaning, kind, getter, (no text), (not per family), setter.
#define SEXTANT_SCAN_COLUMN(NAME, UNIT, MEANING, KIND, GET, SET) \
  {NAME, UNIT, MEANING, KIND, [](const R& r, std::size_t) -> double { return GET; }, nullptr, false, \
   [](R& r, double v) { SET; }}
  static const std::vector<Column<R>> c = {
      SEXTANT_SCAN_COLUMN("value", "", "the scanned key's value (scan.csv names this column after the key)", K::Real,
                          r.value, r.value = v),
      SEXTANT_SCAN_COLUMN("spin_rate_mean", "rad/s", "mean in-plane spin rate", K::Real, r.spin_rate_mean,
                          r.spin_rate_mean = v),
      SEXTANT_SCAN_COLUMN("spin_rate_rms", "rad/s", "rms of the in-plane spin rates", K::Real, r.spin_rate_rms,
                          r.spin_rate_rms = v),
      SEXTANT_SCAN_COLUMN("slope", "rad/s", "d(rate)/d(delta) of the quadratic fit of rate vs delta", K::Real, r.slope,
                          r.slope = v),
      SEXTANT_SCAN_COLUMN("curvature", "rad/s", "d2(rate)/d(delta)2 / 2 of that fit", K::Real, r.curvature,
                          r.curvature = v),
      SEXTANT_SCAN_COLUMN("spin_coherence_time", "s", "1 rad over spin_rate_rms; -1 when infinite", K::Real,
                          std::isinf(r.sct) ? -1.0 : r.sct, r.sct = v < 0.0 ? std::numeric_limits<double>::infinity() : v),
      SEXTANT_SCAN_COLUMN("final_sextupole_strength", "T/m^2", "k_s at the end", K::Real, r.final_sextupole_strength,
                          r.final_sextupole_strength = v),
      SEXTANT_SCAN_COLUMN("polarization", "1", "|<s>| at the end", K::Real, r.polarization, r.polarization = v),
      SEXTANT_SCAN_COLUMN("sx_drift", "rad/s", "d<s_x>/dt over the fit window", K::Real, r.sx_drift, r.sx_drift = v),
      SEXTANT_SCAN_COLUMN("lost", "1", "particles lost", K::Integer, static_cast<double>(r.lost),
                          r.lost = static_cast<std::size_t>(v)),
      SEXTANT_SCAN_COLUMN("wall_seconds", "s", "the point's wall time", K::Real, r.wall_seconds, r.wall_seconds = v),
  };
#undef SEXTANT_SCAN_COLUMN
  return c;
}

MapSettings map_settings(const Scenario& sc) {
  const Settings& s = sc.settings();
  // Order 2 misses the sextupoles' second-order terms: its vertical-rate error, measured
  // against element tracking with 10 um quadrupole offsets over 0.1 s (2.3e-8 rad/s,
  // docs/performance.md, "Order against accuracy and cost"), is 20 times the EDM signal
  // of 1e-29 e cm. Refused where a vertical rate is the result: an EDM, or both beams.
  const bool vertical_work = s.species.edm != 0.0 || s.species.edm_eta != 0.0 || s.beam.direction == "both";
  if (s.tracking.mode == "map" && s.tracking.map.order <= kMinVerticalMapOrder - 1 && vertical_work)
    throw InputError(sc.where(&s.tracking.map.order) + ": tracking.map.order = " +
                     std::to_string(s.tracking.map.order) + " with " +
                     (s.beam.direction == "both" ? std::string("beam.direction = both") : std::string("an EDM")) +
                     ": below order " + std::to_string(kMinVerticalMapOrder) +
                     " the maps' vertical-rate error exceeds the EDM signal (2.3e-8 rad/s at order 2 against "
                     "1.15e-9 for 1e-29 e cm, docs/performance.md); use "
                     "order 3 or more, or tracking.mode = element");
  MapSettings m;
  m.tolerance = s.tracking.map.tolerance;
  m.stop_outside = s.tracking.map.outside == "stop";
  m.order = static_cast<int>(sc.settings().tracking.map.order);
  m.symplectic = s.tracking.map.form == "symplectic";
  m.knob_nodes = static_cast<int>(sc.settings().tracking.map.knob_nodes);
  return m;
}

MapSettings map_settings(const Scenario& sc, const ControlSystem& control, const KnobRamp* ramp) {
  const Settings& s = sc.settings();
  MapSettings m = map_settings(sc);
  auto add = [&](const std::string& knob, double width, double centre) {
    if (std::find(m.knobs.begin(), m.knobs.end(), knob) != m.knobs.end()) return;
    m.knobs.push_back(knob);
    m.knob_width.push_back(width);
    m.knob_centre.push_back(centre);
  };
  // The loops' knobs (and a rippling one of an open loop): a box about the value at the
  // start; the stray field: the box it is drawn in; a ramp: the range it sweeps.
  for (const auto& f : control.families())
    if (f.enabled || f.actuator.ripple_amplitude != 0.0) add(f.knob, s.tracking.map.knob_width, std::nan(""));
  const double spread = s.ring.imperfections.vertical_field_spread;
  if (spread > 0.0)
    add("imperfections.vertical_field", 0.5 * spread * (1.0 + 1e-9), s.ring.imperfections.vertical_field + 0.5 * spread);
  if (ramp)
    for (const auto& [knob, f] : ramp->ramps()) {
      const auto [lo, hi] = std::minmax_element(f.v.begin(), f.v.end());
      if (*hi > *lo) add(knob, 0.5 * (*hi - *lo) * (1.0 + 1e-9), 0.5 * (*lo + *hi));
    }
  return m;
}

ResourceEstimate checked_run_resources(const Scenario& sc, const Ring& ring, int threads) {
  Scenario beams = sc;  // two beams: twice the particles
  if (sc.settings().beam.direction == "both")
    beams.set_field(&beams.settings().beam.particles, std::to_string(2 * sc.settings().beam.particles),
                    "beam.direction = both");
  const ResourceEstimate est = estimate_resources(beams, ring, turns_for(sc, ring), resolve_threads(threads));
  check_resources(est, sc);
  return est;
}

std::string polarimeter_beam(const Scenario& sc) {
  const Settings& s = sc.settings();
  const auto& direction = s.beam.direction;
  auto pol = s.control.polarimeter.beam;  // "auto" resolved to the beam stored
  if (pol == "auto") pol.set(direction == "ccw" ? "ccw" : "cw");
  if ((pol == "cw" && direction == "ccw") || (pol == "ccw" && direction == "cw") ||
      (pol == "mean" && direction != "both"))
    throw InputError(sc.where(&s.control.polarimeter.beam) + ": the polarimeter reads the " + pol.str() +
                     " beam, but beam.direction = " + direction.str() + " stores " +
                     (direction == "both" ? std::string("both") : "only the " + direction.str() + " beam"));
  return pol.str();
}

LoopSign check_loop_sign(const Scenario& sc, const Ring& ring, const Ring* counter, const std::string& pol,
                         const ControlSystem& control) {
  const Settings& s = sc.settings();
  // With e = -<s_x>, k_s = K e + ..., so d<s_x>/dt = S (k_s - k_opt) = -S K <s_x> + ...:
  // negative feedback needs S K > 0 for K = K_P and K_D, S = d(rate)/dk_s.
  const auto& f = control.families().front();
  const double sigma = s.beam.particles == 1 ? s.beam.momentum.delta : s.beam.momentum.sigma;
  // The slope for the beam the polarimeter reads (the mean of both for "mean").
  const double dl = sigma != 0.0 ? sigma : 1e-4;
  LoopSign out;
  // With RF the loop acts on synchrotron-averaged rates, whose response to the knob is
  // not the closed orbits' even part: below transition (pedm800) the two have opposite
  // signs (docs/theory.md, Control). Without RF, the closed orbits'.
  const bool rf = ring.active_rf() != nullptr;
  const auto slope = [&](const Ring& r) {
    if (!rf) return knob_rate_slope(r, f.knob, dl, 1e-3);
    try {
      return averaged_knob_rate_slope(r, f.knob, dl, 1e-3);
    } catch (const InputError&) {  // the particle at +-sigma leaves the bucket: no averaged rate
      return knob_rate_slope(r, f.knob, dl, 1e-3);
    }
  };
  out.slope = pol == "ccw" && counter    ? slope(*counter)
              : pol == "mean" && counter ? 0.5 * (slope(ring) + slope(*counter))
                                         : slope(ring);
  const double S = out.slope;
  if (S * f.pid.kp < 0 || S * f.pid.kd < 0) {
    std::ostringstream w;
    w << "control.pid: the gains give positive feedback: d(rate)/dk_s = " << S << " rad/s per T/m^2 at delta = +-"
      << sigma << (rf ? " (synchrotron-averaged)" : " (closed orbits, no RF)") << ", so K_P and K_D need the sign of " << (S > 0 ? "+" : "-")
      << "1 for <s_x> to be driven to zero (K_P = " << f.pid.kp << ", K_D = " << f.pid.kd << ")";
    out.warning = w.str();
  }
  return out;
}

RunOutcome run_scenario(const Scenario& sc, const RunOptions& opt) {
  const Settings& s = sc.settings();
  RunOutcome out{sc, build_ring(sc), {}, nullptr, {}, {}, nullptr, nullptr, "cw"};
  Ring& ring = out.ring;
  for (const auto& [knob, value] : opt.knobs) ring.set_knob(knob, value);
  // The beams: cw round the ring as built; ccw round its counter-rotating image
  // (Ring::counter_rotating), alone or beside the cw beam, following its knobs.
  const auto& direction = s.beam.direction;
  if (direction == "ccw") ring = ring.counter_rotating();
  if (direction == "both") {
    out.counter_ring = std::make_unique<Ring>(ring.counter_rotating());
    ring.share_knobs(*out.counter_ring);
  }
  const std::string pol = polarimeter_beam(sc);
  out.polarimeter_beam = pol;
  auto warn = [&](const std::string& w) {
    out.warnings.push_back(w);
    if (opt.warn) opt.warn(w);
  };
  check_stop(opt, "building the ring");
  const int64_t turns = turns_for(sc, ring);
  {
    const ResourceEstimate est =
        checked_run_resources(sc, ring, opt.threads >= 0 ? opt.threads : static_cast<int>(s.tracking.threads));
    // A run of 1e6 s of storage started without a word.
    if (est.seconds > kLongRunSeconds && !opt.resume) {
      char h[32];
      std::snprintf(h, sizeof h, "%.2g", est.seconds / 3600.0);
      warn(std::string("this run is estimated to take about ") + h + " h of wall time (" + est.describe() +
           "); Ctrl-C keeps a checkpoint to resume from");
    }
  }
  uint64_t fingerprint = run_fingerprint(sc, ring);
  std::vector<double> deltas;
  Particles beam = build_beam(sc, ring, deltas, direction == "ccw" ? Frame::ccw() : Frame::cw(), warn);
  const std::size_t first_beam = beam.size();
  if (out.counter_ring) {
    fingerprint = fnv1a(std::to_string(run_fingerprint(sc, *out.counter_ring)), fingerprint);
    std::vector<double> d2;
    const Particles b2 = build_beam(sc, *out.counter_ring, d2, Frame::ccw());
    beam.append(b2);
    deltas.insert(deltas.end(), d2.begin(), d2.end());
  }
  // A pilot bunch: the same builder with the pilot's factors, its own draws, tracked as
  // a beam of its own (the polarimeter's loop reads it apart).
  const std::size_t main_last = beam.size();
  if (s.beam.pilot.particles > 0) {
    if (out.counter_ring)
      throw InputError(sc.where(&s.beam.pilot.particles) + ": a pilot bunch is tracked beside one beam (beam.direction cw or ccw)");
    if (!s.beam.file.empty())
      throw InputError(sc.where(&s.beam.pilot.particles) + ": a pilot bunch is built from the beam's keys, not beside a beam file");
    std::vector<double> dp;
    const Particles pb = build_beam(pilot_scenario(sc), ring, dp, direction == "ccw" ? Frame::ccw() : Frame::cw());
    beam.append(pb);
    deltas.insert(deltas.end(), dp.begin(), dp.end());
  }
  check_stop(opt, "building the beam");
  out.control = build_control(sc, ring);
  if (s.control.scheme == "response_matrix") {
    if (s.beam.pilot.particles == 0)
      throw InputError(sc.where(&s.control.scheme) + " needs a second signal: a pilot bunch (beam.pilot.particles)");
    SignalSettings sg;
    sg.bunches = {{main_last, beam.size()}};
    out.control->check_signals(sg.bunches.size());
    if (s.control.response.matrix.empty() && s.control.response.test_time > 0.0 && ring.active_rf()) {
      // The loop acts on synchrotron-averaged rates: a response fitted over less than a
      // synchrotron period holds the oscillation's phase, not the average.
      const double ts = ring.revolution_period() / synchrotron_mode(ring).tune;
      if (s.control.response.test_time < ts) {
        char b[120];
        std::snprintf(b, sizeof b, " = %.3g s is shorter than a synchrotron period (%.3g s)", s.control.response.test_time, ts);
        warn(sc.where(&s.control.response.test_time) + b +
             ": the measured responses are not synchrotron-averaged and the matrix can be far from the one the loop "
             "sees (0: two synchrotron periods)");
      }
    }
    if (s.control.response.measure == "lock_in" && s.control.response.matrix.empty()) {
      // The dither's shortest half period: the test time in whole controller periods.
      const double tau = out.control->period();
      double half = s.control.response.test_time;
      if (half == 0.0) half = response_test_time(ring);
      sg.lock_in.half_period = std::max<int64_t>(2, static_cast<int64_t>(std::ceil(half / tau - 1e-9)));
      sg.lock_in.cycles = s.control.response.cycles;
      sg.lock_in.amplitude = s.control.response.step;
      out.control->set_signals(sg, ring);
      if (out.control->lock_in_periods() * out.control->polarimeter().turns_per_period >= turns)
        throw InputError(sc.where(&s.control.response.measure) + ": the dither lasts " +
                         std::to_string(out.control->lock_in_periods()) + " controller periods (" +
                         exact(static_cast<double>(out.control->lock_in_periods()) * tau) +
                         " s), the whole run or more: lengthen tracking.duration or shorten control.response.test_time "
                         "or .cycles");
    } else {
      sg.response = response_matrix(sc, ring, *out.control, opt);
      out.control->set_signals(sg, ring);
      for (const std::string& w : response_warnings(*out.control)) warn(w);
    }
  }
  check_stop(opt, "measuring the response matrix");
  out.control->limit_samples(turns / std::max<int64_t>(1, out.control->polarimeter().turns_per_period));
  const bool pid = out.control->active();
  if (pid && !opt.controller && s.control.pid.check_sign && s.control.scheme == "one_signal") {
    const LoopSign ls = check_loop_sign(sc, ring, out.counter_ring.get(), pol, *out.control);
    out.summary.loop_rate_slope = ls.slope;
    if (!ls.warning.empty()) warn(ls.warning);
    const std::string w = adaptive_loop_warning(out.control->polarimeter(), out.control->period(), s.control.pid.kp,
                                                ls.slope, s.tracking.duration);
    if (!w.empty()) warn(w);
  }
  check_stop(opt, "checking the loop sign");
  RunSettings st;
  st.turns = turns;
  st.fingerprint = fingerprint;
  double fs = s.tracking.fit_start;
  if (fs < 0) fs = pid ? 0.5 : 0.0;
  st.fit_start = fs * static_cast<double>(st.turns) * ring.revolution_period();
  st.threads = opt.threads >= 0 ? opt.threads : static_cast<int>(s.tracking.threads);
  const auto& rf = s.tracking.rate_fit;
  st.rate_fit = rf == "synchrotron" || (rf == "auto" && ring.active_rf()) ? RateFit::Synchrotron : RateFit::Linear;
  st.vertical_fit = s.tracking.vertical_rate_fit == "coupled" ? VerticalFit::Coupled : VerticalFit::Slope;
  st.tau_drift_per_turn = ring.rf_bucket_drift_per_turn();
  if (ring.active_rf()) {
    // The synchrotron frequency bounds the bias of a fit over few synchrotron periods
    // (SpinRateFit); a ring whose optics cannot be computed runs without that bound, said.
    try {
      st.synchrotron_frequency = compute_optics(ring, false).synchrotron_tune * ring.revolution_frequency();
    } catch (const InputError& e) {
      warn(std::string("spin-rate errors without the synchrotron-oscillation bias bound: ") + e.what());
    }
  }
  int64_t stride = s.output.record_stride;
  if (stride == 0) stride = std::max<int64_t>(1, (st.turns + 19999) / 20000);  // auto: at most 20000 records
  st.record_stride = opt.record && s.output.hdf5 ? stride : 0;
  if (opt.controller) out.control->set_controller(opt.controller, opt.comm);
  // The pacer first: a controller period is published when its time on the clock has come.
  // (As fast as possible it only times the loop: summary.json real_time_factor.)
  out.pacer = std::make_unique<Pacer>(pace_factor(s.tracking.pace, sc.where(&s.tracking.pace)),
                                      out.control->polarimeter().turns_per_period, ring.revolution_period());
  st.observers.push_back(out.pacer.get());
  st.observers.push_back(out.control.get());
  StochasticEffects fx = build_stochastic(sc, ring);
  out.gas = std::move(fx.gas);
  out.ibs = std::move(fx.ibs);
  out.rf_noise = std::move(fx.rf_noise);
  if (out.gas) st.observers.push_back(out.gas.get());
  if (out.ibs) st.observers.push_back(out.ibs.get());
  if (out.rf_noise) {
    st.observers.push_back(out.rf_noise.get());
    st.rf_noise = out.rf_noise.get();
    const double qs = st.synchrotron_frequency / ring.revolution_frequency();
    if (qs > 0) out.rf_noise_growth = rf_noise_growth(out.rf_noise->settings(), qs, ring.active_rf()->harmonic);
  }
  std::unique_ptr<KnobRamp> ramp = build_ramp(sc, ring, *out.control);
  if (ramp) st.observers.push_back(ramp.get());
  if (s.output.openpmd) {
    const int64_t every = s.output.openpmd_every;
    const double count = (every > 0 ? static_cast<double>(st.turns / every) : 0.0) + 2.0;
    check_held_record(count, beam.size(), 90.0, sc.where(&s.output.openpmd_every), "beam snapshots (beam.h5)",
                      "snapshot less often");
    out.snapshots = std::make_unique<BeamSnapshots>(every, deltas);
    st.observers.push_back(out.snapshots.get());
  }
  for (Observer* o : opt.observers) st.observers.push_back(o);
  MapSettings map;
  if (s.tracking.mode == "map") {
    map = map_settings(sc, *out.control, ramp.get());
    map.extra_shadows = grown_beam_shadows(ring, beam, out.gas.get(), out.ibs.get(), st.turns);
    st.map = &map;
  }
  if (direction == "ccw") st.beams = {BeamSpec{"ccw", &ring, 0, beam.size(), Frame::ccw()}};
  if (main_last < beam.size()) {
    const Frame fr = direction == "ccw" ? Frame::ccw() : Frame::cw();
    st.beams = {BeamSpec{std::string(direction), &ring, 0, main_last, fr},
                BeamSpec{"pilot", &ring, main_last, beam.size(), fr}};
    st.polarimeter_last = main_last;  // the beam's signal is the beam's alone
  }
  if (out.counter_ring) {
    st.beams = {BeamSpec{"cw", &ring, 0, first_beam, Frame::cw()},
                BeamSpec{"ccw", out.counter_ring.get(), first_beam, beam.size(), Frame::ccw()}};
    if (pol == "cw") st.polarimeter_last = first_beam;
    if (pol == "ccw") {
      st.polarimeter_first = first_beam;
      st.polarimeter_last = beam.size();
    }
  }
  if (s.output.openpmd && direction != "cw")
    throw InputError(sc.where(&s.output.openpmd) +
                     ": beam.h5 holds one beam in its own frame; it is written for "
                     "beam.direction = cw");
  st.progress = opt.progress;
  st.stop = opt.stop;
  st.resume = opt.resume;
  st.comm = opt.comm;
  const bool multi = opt.comm && opt.comm->size() > 1;
  if (multi && opt.resume) throw InputError("--resume runs on one rank (checkpoints are written by single-rank runs)");
  if (!opt.checkpoint_dir.empty() && !multi) {
    st.checkpoint_interval = s.output.checkpoint_interval;
    const std::string dir = opt.checkpoint_dir;
    // The caller has saved DIR/scenario.yaml (RunDirectory, save_run_scenario). A
    // checkpoint that cannot be written ends the run (OutputError, exit 2): the previous
    // checkpoint, written atomically, stays and resumes.
    st.write_checkpoint = [dir](const std::string& blob) {
      try {
        write_file_atomic(dir + "/checkpoint.bin", blob);
      } catch (const OutputError& e) {
        throw OutputError(std::string("checkpoint not written, the run stops: ") + e.what() +
                          " (the previous checkpoint, if any, resumes with --resume)");
      }
    };
  }
  out.result = run_beam(ring, beam, deltas, st);
  RunResult& r = out.result;
  if (!out.control->families().empty()) r.final_sextupole_strength = out.control->applied(0);
  // The response-matrix loop's matrix (given, from the test runs, or measured by the lock-in).
  for (const std::string& w : out.control->response_notes()) warn(w);
  // (As control.response.matrix takes it: rows by ';', numbers by spaces.)
  auto matrix_text = [](const std::vector<std::vector<double>>& m) {
    std::string t;
    for (std::size_t b = 0; b < m.size(); ++b)
      for (std::size_t f = 0; f < m[b].size(); ++f) t += (f ? " " : b ? "; " : "") + exact(m[b][f]);
    return t;
  };
  out.summary.response_matrix = matrix_text(out.control->signals().response);
  out.summary.response_matrix_error = matrix_text(out.control->response_error());
  if (r.numerics.total() > 0)
    warn("integrator: " + std::to_string(r.numerics.nonconverged_steps) + " step(s) did not converge, " +
         std::to_string(r.numerics.stalled_steps) + " stalled above round-off, " +
         std::to_string(r.numerics.newton_fallbacks) +
         " ran without their Newton matrix (summary.json numerics): refine integrator.*_steps");
  std::size_t lost = 0, nonfinite = 0;  // over every beam
  for (const BeamResult* b : r.beams()) {
    lost += b->lost;
    nonfinite += b->nonfinite;
  }
  if (lost > 0) warn(std::to_string(lost) + " particle(s) lost: see particles.csv (lost_turn, lost_element)");
  if (out.control && out.control->empty_periods() > 0)
    warn("the counting polarimeter counted no up or down events in " + std::to_string(out.control->empty_periods()) +
         " of " + std::to_string(out.control->periods()) +
         " periods: the loop held its last measurement (raise beam.intensity, control.polarimeter.efficiency or "
         "control.pid.period)");
  if (r.map && r.map->outside_domain > 0) {
    std::ostringstream w;
    w.precision(3);
    const MapDomain& d = r.map->domain;
    w << "map mode (tracking.map.outside = warn): "
      << (d.passed ? "" : "the shadow check failed (summary.json map.domain: spin rates off by up to ")
      << (d.passed ? "" : std::to_string(std::max(d.spin_rate_error, d.vertical_rate_error)) + " rad/s); ")
      << r.map->outside_domain - (d.passed ? 0 : 1)
      << " particle pass(es) through a map started outside the box the shadows covered (|x| <= " << d.amplitude_x
      << " m, |y| <= " << d.amplitude_y << " m, |ptau| <= " << d.ptau
      << "): those results are extrapolated; use tracking.mode = element";
    warn(w.str());
  }
  for (const BeamResult* b : r.beams())
    if (b->vertical_fit_suspect > 0)
      warn("tracking.vertical_rate_fit = coupled: for " + std::to_string(b->vertical_fit_suspect) + " of " +
           std::to_string(b->particles.size()) + " particle(s) of beam " + b->name +
           " the coupled rate departs from the slope of s_y by more than 2 %: the c s_x term is not small there and "
           "over a short window b and c are hard to tell apart (docs/theory.md, \"The vertical spin rate\"); "
           "compare with the slope (the default), or lengthen the window past the in-plane oscillation's settling");
  if (nonfinite > 0)
    warn(std::to_string(nonfinite) +
         " particle(s) ended with a coordinate or spin that is not finite (a value outside what the integrator "
         "resolves, e.g. species.edm_eta): the run is not complete");

  if (r.fit_synchrotron_periods < 10.0) {
    std::ostringstream w;
    w.precision(3);
    w << "tracking: the spin-rate fit spans " << r.fit_synchrotron_periods
      << " synchrotron periods (< 10): a fit this short is biased by what the model leaves of the synchrotron "
         "oscillation; spin_rate_error includes a bound on that bias (docs/theory.md, Diagnostics), lengthen "
         "tracking.duration for a tighter rate";
    warn(w.str());
  }
  RunSummary& sum = out.summary;
  sum.fit_start_time = st.fit_start;
  sum.rate_fit = st.rate_fit == RateFit::Synchrotron ? "synchrotron" : "linear";
  std::vector<double> d, w;
  for (const auto& p : r.particles)
    if (!p.lost) {
      d.push_back(p.delta);
      w.push_back(p.spin_rate);
    }
  sum.rate_vs_delta = polyfit(d, w, 2);
  sum.sx_drift = r.sx_drift;  // from every turn, online (TurnRecord)
  sum.final_mean_sx = out.control->periods() == 0 ? r.last_turn.mean_sx : out.control->last_sample().mean_sx;
  return out;
}

std::vector<std::string> parse_scan_values(const std::string& text) {
  std::vector<std::string> v;
  auto number = [&](const std::string& t) {
    const auto x = parse_finite(t);
    if (!x) throw InputError("--values: '" + t + "' is not a number (expected v1,v2,... or start:stop:count)");
    return *x;
  };
  if (text.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    if (parts.size() != 3) throw InputError("--values: a range is start:stop:count, got '" + text + "'");
    const double a = number(parts[0]), b = number(parts[1]), c = number(parts[2]);
    if (c < 2 || c != std::floor(c) || c > 100000)
      throw InputError("--values: the count of a range must be an integer from 2 to 100000, got '" + parts[2] + "'");
    const int n = static_cast<int>(c);
    for (int i = 0; i < n; ++i) {
      std::ostringstream o;
      o.precision(12);
      o << (a + (b - a) * i / (n - 1));
      v.push_back(o.str());
    }
    return v;
  }
  std::stringstream ss(text);
  for (std::string p; std::getline(ss, p, ',');) {
    if (p.empty()) throw InputError("--values: empty value in '" + text + "'");
    v.push_back(p);
  }
  if (v.empty()) throw InputError("--values: no values given");
  return v;
}

std::vector<Scenario> scan_points(const Scenario& base, const std::string& key,
                                  const std::vector<std::string>& values) {
  if (values.empty()) throw InputError("scan: no values given");
  std::vector<Scenario> points;
  // Several keys (comma-separated) all take each value: a sweep at a fixed ratio.
  std::vector<std::string> keys;
  {
    std::stringstream ks(key);
    for (std::string k; std::getline(ks, k, ',');)
      if (!k.empty()) keys.push_back(k);
  }
  if (keys.empty()) throw InputError("--param: no key given");
  for (const auto& v : values) {
    Scenario sc = base;
    for (const auto& k : keys) sc.set(k, v, "--values");
    points.push_back(sc);
  }
  // Every point's ring is built (and its optics checked) before any point runs: an
  // unstable point is bad input found in seconds, not after the others have run.
  for (std::size_t i = 0; i < points.size(); ++i) {
    try {
      build_ring(points[i]);
    } catch (const InputError& e) {
      throw InputError("scan point " + key + " = " + values[i] + ": " + e.what());
    }
  }
  return points;
}

ScanResult run_scan(const Scenario& base, const std::string& key, const std::vector<std::string>& values,
                    const std::string& out_dir, int threads, const std::function<void(double)>& progress,
                    const Comm* opt_comm, const std::atomic<int>* stop) {
  ScanResult res;
  res.key = key;
  // Validate every point before running any (bad input loses nothing).
  const std::vector<Scenario> points = scan_points(base, key, values);
  std::vector<std::string> keys;
  {
    std::stringstream ks(key);
    for (std::string k; std::getline(ks, k, ',');)
      if (!k.empty()) keys.push_back(k);
  }
  threads = resolve_threads(threads);
  res.threads = threads;
  res.rows.resize(points.size());
  std::vector<std::string> errors(points.size());
  std::atomic<int> done{0};
  const auto wall0 = std::chrono::steady_clock::now();
  const Comm* comm = opt_comm;
  const int rank = comm ? comm->rank() : 0, ranks = comm ? comm->size() : 1;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(ranks)) != rank) continue;  // another rank's point
    if (stop && stop->load() != 0) continue;
    try {
      RunOptions o;
      o.threads = 1;
      o.record = !out_dir.empty();
      o.stop = stop;
      RunOutcome r = run_scenario(points[i], o);
      if (r.result.interrupted) continue;  // stopped by *stop: no row, no folder
      ScanRow& row = res.rows[i];
      row.text = values[i];
      try {
        row.value = validated_real(points[i].str(keys.front()));
      } catch (const std::exception&) {
        row.value = static_cast<double>(i);  // a non-numeric key: the point's index
      }
      row.spin_rate_mean = r.result.spin_rate_mean;
      row.spin_rate_rms = r.result.spin_rate_rms;
      row.slope = r.summary.rate_vs_delta.c[1];
      row.curvature = r.summary.rate_vs_delta.c[2];
      row.sct = r.result.spin_coherence_time;
      row.final_sextupole_strength = r.result.final_sextupole_strength;
      row.polarization = r.result.polarization;
      row.sx_drift = r.summary.sx_drift;
      row.wall_seconds = r.result.wall_seconds;
      row.lost = r.result.lost;
      if (!out_dir.empty()) {
        char name[64];
        std::snprintf(name, sizeof name, "%03zu", i);
        write_run_outputs(out_dir + "/points/" + name, r);
      }
    } catch (const std::exception& e) {
      errors[i] = "scan point " + key + " = " + values[i] + ": " + e.what();
    }
    const int k = ++done;
    if (progress) {
      // Nothing may leave the parallel loop: a report that throws is kept as the point's error.
#pragma omp critical(scan_progress)
      try {
        progress(static_cast<double>(k) / static_cast<double>(points.size()));
      } catch (const std::exception& e) {
        if (errors[i].empty()) errors[i] = std::string("progress report: ") + e.what();
      }
    }
  }
  if (stop && stop->load() != 0) throw Interrupted(stop->load(), "scanning (" + std::to_string(done.load()) + " of " +
                                                                     std::to_string(points.size()) + " points done)", true);
  int failed = 0;
  for (const auto& e : errors)
    if (!e.empty()) failed = 1;
  if (ranks > 1) {
    // Each point's numbers live on its rank: sum over ranks (the others hold zeros).
    const auto& cols = scan_columns();
    const std::size_t K = cols.size();
    std::vector<double> packed(points.size() * K, 0.0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (static_cast<int>(i % static_cast<std::size_t>(ranks)) != rank) continue;
      for (std::size_t k = 0; k < K; ++k) packed[i * K + k] = cols[k].value(res.rows[i], 0);
    }
    comm->allreduce_sum(packed);
    for (std::size_t i = 0; i < points.size(); ++i) {
      ScanRow& r = res.rows[i];
      r.text = values[i];
      for (std::size_t k = 0; k < K; ++k) cols[k].set(r, packed[i * K + k]);
    }
    failed = comm->allreduce_max(failed);
  }
  for (const auto& e : errors)
    if (!e.empty()) throw InputError(e);
  if (failed) throw InputError("a scan point failed on another rank (see its message above)");
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  // The fit over the points with a rate: a point whose particles were all lost (or
  // whose fit window held too few samples) has none and stays out of the fit.
  std::vector<double> x, y;
  for (const auto& r : res.rows) {
    if (!std::isfinite(r.spin_rate_mean)) continue;
    x.push_back(r.value);
    y.push_back(r.spin_rate_mean);
  }
  res.fitted_points = x.size();
  res.fit = polyfit(x, y, 1);
  res.zero_crossing = res.fit.c[1] != 0.0 ? -res.fit.c[0] / res.fit.c[1] : std::numeric_limits<double>::quiet_NaN();
  return res;
}
}  // namespace sextant
