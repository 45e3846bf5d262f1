#include "sextant/setup/build.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <sstream>
#include <tuple>

#include "sextant/physics/residual_gas.hpp"
#include "sextant/tracking/gas_scattering.hpp"
#include "sextant/tracking/rf_noise.hpp"
#include "sextant/tracking/ibs_kicks.hpp"
#include "sextant/physics/ibs.hpp"
#include "sextant/core/constants.hpp"
#include "sextant/control/knob_ramp.hpp"
#include "sextant/core/parse.hpp"
#include "sextant/interchange/openpmd.hpp"
#include "sextant/io/ring_presets.hpp"
#include "sextant/interchange/ring_input.hpp"
#include "sextant/optics/optics.hpp"

namespace sextant {

Reference build_reference(const Scenario& sc) {
  const Settings& s = sc.settings();
  Species sp;
  const auto& name = s.species.name;
  if (name != "custom") {
    const Species* known = find_species(name.str());
    if (!known) throw std::logic_error("species.name '" + name.str() + "' is a choice without a species (core/species.hpp)");
    sp = *known;
  } else {
    sp = {"custom", s.species.mass, s.species.charge, s.species.anomaly, 0.0};
    if (sp.charge == 0.0) throw InputError(sc.where(&s.species.charge) + " must be non-zero");
  }
  sp.edm_eta = s.species.edm_eta;
  if (s.species.edm != 0.0) {
    const double eta = edm_eta_from_edm(s.species.edm, sp.mass_MeV, sp.charge);
    if (s.species.edm_eta != 0.0 && std::fabs(s.species.edm_eta - eta) > 1e-9 * std::fabs(eta))
      throw InputError(sc.where(&s.species.edm) + " gives eta = " + std::to_string(eta) + ", but species.edm_eta is " +
                       std::to_string(s.species.edm_eta) + ": set one of them");
    sp.edm_eta = eta;
  }
  const double p0 = s.reference.momentum;
  return p0 > 0 ? Reference::with_momentum(sp, p0) : Reference::magic(sp);
}

Hybrid696Options hybrid696_options(const Scenario& sc, const StepperSettings& defl, const StepperSettings& mag) {
  const Settings& s = sc.settings();
  // pedm800 is the same generator with its deflectors' length fixed (its defaults of
  // other keys come with the scenario: load_scenario).
  const RingPreset* preset = find_ring_preset(s.ring.preset.str());
  Hybrid696Options o;
  if (preset && s.ring.layout == "literal") {
    std::ostringstream m;
    m << sc.where(&s.ring.layout) << " is hybrid696's: " << preset->name << " has one layout ("
      << preset->deflector_length << " m deflectors)";
    throw InputError(m.str());
  }
  o.deflector_length = preset ? preset->deflector_length : 0.0;
  o.literal_layout = s.ring.layout == "literal";
  o.cells = static_cast<int>(s.ring.cells);
  if (o.cells % 2 != 0) throw InputError(sc.where(&s.ring.cells) + " must be even (F and D alternate)");
  o.circumference = s.ring.circumference;
  o.gradient = s.ring.quadrupole.gradient;
  o.quad_length = s.ring.quadrupole.length;
  o.sextupole = s.ring.sextupole.strength;
  o.field_index = s.ring.deflector.field_index;
  o.edge = s.ring.deflector.edge == "soft" ? EdgeModel::Soft : EdgeModel::Hard;
  o.fringe_length = s.ring.deflector.fringe_length;
  o.rf_enabled = s.ring.rf.enabled;
  o.rf_voltage = s.ring.rf.voltage;
  o.rf_harmonic = static_cast<double>(s.ring.rf.harmonic);
  o.rf_frequency_offset = s.ring.rf.frequency_offset;
  o.deflector_stepper = defl;
  o.magnet_stepper = mag;
  o.monitors = s.ring.monitors;
  return o;
}

void apply_ring_errors(const Scenario& sc, Ring& ring) {
  const Settings& s = sc.settings();
  const auto& e = s.ring.errors;
  bool changed = false;
  if (s.ring.quadrupole.polarity == "reversed") {
    for (auto& el : ring.elements)
      if (auto* q = std::get_if<Quadrupole>(&el)) q->gradient = 0.0 - q->gradient;
    changed = true;
  }
  // Random misalignments and field errors: one Gaussian draw per magnet name (the halves
  // of a split quadrupole are one magnet), in ring order, each group from a stream of its
  // own, each draw made whether or not its rms is zero (a seed gives the same magnets the
  // same errors whichever rms are set). A group is a kind of element (or every element
  // with a length) and up to three parameters of its table, by name: what an element
  // type has of them gets the error, so the application lists no types.
  struct Draw {
    const char* param;   // nullptr: slot unused
    const double* rms;   // the ring.errors key
  };
  struct Group {
    const char* kind;  // element kind; nullptr: every element with a length
    const char* tag;   // the draws' key prefix
    uint64_t stream;   // seed ^ stream
    std::array<Draw, 3> draws;
  };
  const Group groups[] = {
      {"quadrupole", "Q:", 0x51A3C2E1D00F0001ull,
       {{{"dx", &e.quadrupole.dx_rms}, {"dy", &e.quadrupole.dy_rms}, {"roll", &e.quadrupole.roll_rms}}}},
      {"deflector", "D:", 0xDEF1EC7002000002ull, {{{"dx", &e.deflector.dx_rms}, {"tilt", &e.deflector.tilt_rms}, {}}}},
      // Field errors: B_x on every element with a length, B_s and a potential where the
      // table has them (drifts).
      {nullptr, "F:", 0xF1E1D0E770300003ull,
       {{{"radial_field", &e.radial_field.rms},
         {"longitudinal_field", &e.drift.longitudinal_field_rms},
         {"potential", &e.drift.potential_rms}}}},
  };
  std::map<std::string, std::array<double, 3>> drawn;
  for (const Group& grp : groups) {
    bool active = false;
    for (const Draw& d : grp.draws) active = active || (d.param && *d.rms > 0);
    if (!active) continue;
    // The generator and the distribution both the group's own: a normal distribution
    // keeps the second value of each pair it draws, which would carry into the next group.
    std::mt19937_64 rng(static_cast<uint64_t>(e.seed) ^ grp.stream);
    std::normal_distribution<double> g(0.0, 1.0);
    for (auto& el : ring.elements) {
      if (grp.kind ? element_kind(el) != grp.kind : !(element_length(el) > 0.0)) continue;
      auto it = drawn.find(grp.tag + element_name(el));  // made on the magnet's first element
      if (it == drawn.end()) {
        std::array<double, 3> z{};
        for (double& v : z) v = g(rng);
        it = drawn.emplace(grp.tag + element_name(el), z).first;
      }
      const auto params = element_params(el);
      for (std::size_t k = 0; k < grp.draws.size(); ++k) {
        const Draw& d = grp.draws[k];
        if (!d.param || std::none_of(params.begin(), params.end(), [&](const ParamSpec& p) { return p.name == d.param; }))
          continue;
        try {
          set_param(el, d.param, get_param(el, d.param) + *d.rms * it->second[k]);
        } catch (const InputError& x) {
          throw InputError(sc.where(d.rms) + ": " + x.what());
        }
      }
    }
    changed = true;
  }
  // The harmonic radial field: each element with a length gets its value at its centre.
  if (const auto& h = e.radial_field; h.amplitude != 0.0) {
    const double C = ring.circumference();
    double s0 = 0.0;
    for (auto& el : ring.elements) {
      const double L = element_length(el);
      if (L > 0.0) {
        const double v = h.amplitude * std::cos(constants::two_pi * static_cast<double>(h.harmonic) * (s0 + 0.5 * L) / C +
                                                h.phase);
        std::visit(
            [&](auto& x) {
              if constexpr (requires { x.radial_field; }) x.radial_field += v;
            },
            el);
      }
      s0 += L;
    }
    changed = true;
  }
  // Per-element settings: NAME.PARAM=VALUE, NAME possibly ending in '*'.
  if (!e.elements.empty()) {
    const std::string where = sc.where(&s.ring.errors.elements);
    std::stringstream ss(e.elements);
    // Each element's parameter at most once: a second setting would silently replace the
    // first (the items are applied in order), so it is refused naming both.
    std::map<std::pair<std::size_t, std::string>, std::string> set_by;
    for (std::string item; std::getline(ss, item, ',');) {
      item.erase(0, item.find_first_not_of(" \t"));
      item.erase(item.find_last_not_of(" \t") + 1);
      if (item.empty()) continue;
      const auto eq = item.find('='), dot = item.rfind('.', eq);
      if (eq == std::string::npos || dot == std::string::npos || dot == 0 || dot + 1 >= eq)
        throw InputError(where + ": '" + item + "' is not NAME.PARAM=VALUE");
      const std::string name = item.substr(0, dot), param = item.substr(dot + 1, eq - dot - 1);
      const auto value = parse_finite(item.substr(eq + 1));
      if (!value) throw InputError(where + ": '" + item + "': the value is not a finite number");
      const bool prefix = name.back() == '*';
      const std::string stem = prefix ? name.substr(0, name.size() - 1) : name;
      std::size_t hits = 0;
      for (std::size_t i = 0; i < ring.elements.size(); ++i) {
        Element& el = ring.elements[i];
        const std::string& n = element_name(el);
        if (prefix ? n.rfind(stem, 0) == 0 : n == stem) {
          const auto [at, fresh] = set_by.emplace(std::make_pair(i, param), item);
          if (!fresh)
            throw InputError(where + ": '" + item + "' sets " + param + " of element " + n + " (index " +
                             std::to_string(i) + ") that '" + at->second +
                             "' already set: give each element's parameter once");
          try {
            set_param(el, param, *value);
          } catch (const InputError& x) {
            throw InputError(where + ": '" + item + "': " + x.what());
          }
          ++hits;
        }
      }
      if (hits == 0) throw InputError(where + ": '" + item + "': no element is named " + name);
    }
    changed = true;
  }
  if (changed) {
    ring.reread_knobs();
    ring.prepare();
  }
}

namespace {
std::string knob_list(const Ring& ring) {
  std::string list;
  for (const auto& k : ring.knobs()) list += (list.empty() ? "" : ", ") + k.name;
  return list;
}
}  // namespace

void apply_knob_settings(const Scenario& sc, Ring& ring) {
  const std::string& text = sc.settings().ring.knobs;
  if (text.empty()) return;
  const std::string where = sc.where(&sc.settings().ring.knobs);
  std::stringstream ss(text);
  std::set<std::string> given;
  for (std::string item; std::getline(ss, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError(where + ": '" + item + "' is not KNOB=VALUE");
    std::string name = item.substr(0, eq);
    name.erase(name.find_last_not_of(" \t") + 1);
    const auto value = parse_finite(item.substr(eq + 1));
    if (!value) throw InputError(where + ": '" + item + "': the value is not a finite number");
    if (!ring.has_knob(name))
      throw InputError(where + ": the ring has no knob '" + name + "' (knobs: " + knob_list(ring) + ")");
    if (!given.insert(name).second) throw InputError(where + ": knob '" + name + "' is given twice");
    try {
      ring.set_knob(name, *value);
    } catch (const InputError& x) {
      throw InputError(where + ": '" + item + "': " + x.what());
    }
  }
}

Ring build_ring(const Scenario& sc) {
  const Settings& s = sc.settings();
  const Reference ref = build_reference(sc);
  const StepperSettings defl{static_cast<int>(s.integrator.stages), static_cast<int>(s.integrator.deflector_steps)};
  const StepperSettings mag{static_cast<int>(s.integrator.stages), static_cast<int>(s.integrator.magnet_steps)};
  Ring ring;
  if (s.ring.preset == "file") {
    std::string file = s.ring.lattice_file;
    if (file.empty()) throw InputError(sc.where(&s.ring.preset) + ": 'file' needs key 'ring.lattice_file'");
    file = sc.resolve(file);
    // A PALS file's BeginningEle gives the species and momentum the scenario leaves at
    // their defaults (docs/interchange.md); what the scenario sets, the file must agree with.
    PalsReferenceDefaults from_file;
    from_file.species = sc.is_default(&s.species.name) && sc.is_default(&s.species.edm) &&
                        sc.is_default(&s.species.edm_eta);
    from_file.momentum = sc.is_default(&s.reference.momentum);
    ring = load_ring_file(file, ref, defl, mag, from_file);
    // The scenario's family strengths, when given, override the file's.
    if (!sc.is_default(&s.ring.quadrupole.gradient)) ring.set_knob("quadrupole.gradient", s.ring.quadrupole.gradient);
    if (!sc.is_default(&s.ring.sextupole.strength)) ring.set_knob("sextupole.strength", s.ring.sextupole.strength);
    for (auto& el : ring.elements)
      if (auto* rf = std::get_if<RFCavity>(&el)) {
        rf->enabled = s.ring.rf.enabled;
        if (!sc.is_default(&s.ring.rf.voltage)) rf->voltage = s.ring.rf.voltage;
        if (!sc.is_default(&s.ring.rf.harmonic)) rf->harmonic = static_cast<double>(s.ring.rf.harmonic);
        rf->frequency_offset = s.ring.rf.frequency_offset;
      }
  } else {
    const Hybrid696Options o = hybrid696_options(sc, defl, mag);
    const double cell = o.circumference / o.cells;
    const double ld = deflector_length(o);
    if (!(o.quad_length < cell - ld) || !(ld > 0))
      throw InputError(sc.where(&s.ring.quadrupole.length) + " leaves no room for the drifts in a " +
                       std::to_string(cell) + " m cell");
    ring = make_hybrid696(ref, o);
    if (o.edge == EdgeModel::Soft) {
      const auto* d = std::get_if<Deflector>(&ring.elements[1]);
      const auto* o1 = std::get_if<Drift>(&ring.elements[2]);
      if ((d && o.fringe_length >= d->length) || (o1 && !(o1->length > 0)))
        throw InputError(sc.where(&s.ring.deflector.fringe_length) +
                         " must be below the deflector length and leave room "
                         "in the drifts");
    }
  }
  for (auto& el : ring.elements)
    if (auto* d = std::get_if<Deflector>(&el)) d->fringe_steps = static_cast<int>(s.integrator.fringe_steps);
  apply_ring_errors(sc, ring);
  ring.aperture = s.ring.aperture;
  ring.set_knob("imperfections.vertical_field", s.ring.imperfections.vertical_field);
  ring.set_knob("imperfections.radial_field", s.ring.imperfections.radial_field);
  apply_knob_settings(sc, ring);
  try {
    ring.set_rf_stable_phase(slip_factor(ring));
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()) +
                     " [ring.quadrupole.gradient = " + std::to_string(s.ring.quadrupole.gradient) + " T/m from " +
                     sc.origin(sc.key_of(&s.ring.quadrupole.gradient)) + "]");
  }
  return ring;
}

namespace {
double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }
double normal_quantile(double p) {
  // Bisection on the CDF: 200 halvings of [-40, 40] reach double precision.
  double lo = -40, hi = 40;
  for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    (normal_cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}
}  // namespace

std::vector<double> truncated_gaussian_quantiles(std::size_t n, double sigma, double cut) {
  std::vector<double> d(n);
  const double a = normal_cdf(-cut), b = normal_cdf(cut);
  for (std::size_t i = 0; i < n; ++i)
    d[i] = sigma * normal_quantile(a + (static_cast<double>(i) + 0.5) / static_cast<double>(n) * (b - a));
  return d;
}

std::string unstartable(const Ring& ring, const ParticleState& p, double delta) {
  // A NaN or 1e300 was "lost at the polarimeter, turn 0" in a run that said complete;
  // a zero spin tracked and got rates.
  const double dl = std::isnan(delta) ? delta_from_ptau(ring.kinematics(), p.ptau) : delta;
  const double s2 = p.sx * p.sx + p.sy * p.sy + p.ss * p.ss;
  if (!(std::isfinite(p.x) && std::isfinite(p.px) && std::isfinite(p.y) && std::isfinite(p.py) &&
        std::isfinite(p.tau) && std::isfinite(p.ptau)))
    return "a coordinate is not finite";
  if (!(std::abs(p.x) <= ring.aperture && std::abs(p.y) <= ring.aperture))
    return "it is outside the aperture (|x|, |y| <= " + std::to_string(ring.aperture) + " m)";
  if (!(std::isfinite(dl) && dl > -1.0 && std::abs(dl) < 1.0))
    return "its momentum offset is not a number in (-1, 1)";
  if (!(std::isfinite(s2) && s2 > 0.25 && s2 < 4.0)) return "its spin is not finite or not near a unit vector";
  return {};
}

BeamEmittances beam_emittances(const Scenario& sc, const Reference& ref) {
  const auto& t = sc.settings().beam.transverse;
  BeamEmittances e{t.emittance_x, t.emittance_y};
  const double bg = ref.beta_gamma();
  for (const auto& [geo, norm, out] : {std::tuple{&t.emittance_x, &t.normalized_emittance_x, &e.x},
                                       std::tuple{&t.emittance_y, &t.normalized_emittance_y, &e.y}}) {
    if (*norm > 0 && *geo > 0)
      throw InputError(sc.where(norm) + " and " + sc.where(geo) + " both give the emittance: give one");
    if (*norm > 0) *out = *norm / bg;
  }
  return e;
}

Particles build_beam(const Scenario& sc, const Ring& ring, std::vector<double>& deltas, Frame frame,
                     const std::function<void(const std::string&)>& warn) {
  const Settings& s = sc.settings();
  const auto n = static_cast<std::size_t>(s.beam.particles);
  const auto& spin = s.beam.spin;
  const double spin0[3] = {spin == "radial" ? 1.0 : 0.0, spin == "vertical" ? 1.0 : 0.0,
                           spin == "longitudinal" ? 1.0 : 0.0};
  if (!s.beam.file.empty()) {
    if (frame.counter_rotating)
      throw InputError(sc.where(&s.beam.file) +
                       ": a beam file holds one beam in its own frame; beam.direction ccw or both builds the beam");
    bool defaulted = false;
    Particles b = read_openpmd_beam(sc.resolve(s.beam.file), s.beam.file_iteration, ring.reference, deltas, n,
                                    100000000, spin0, &defaulted);
    if (defaulted && warn)
      warn(sc.where(&s.beam.file) + ": the file has no spin record: every particle starts with beam.spin = " +
           std::string(spin) + " (" + std::string(spin) + " unit vector)");
    if (b.size() != n)
      throw InputError(sc.where(&s.beam.file) + ": the file holds " + std::to_string(b.size()) +
                       " particles, beam.particles is " + std::to_string(n) +
                       " (set beam.particles = " + std::to_string(b.size()) + ")");
    for (std::size_t i = 0; i < b.size(); ++i) {
      const std::string why = unstartable(ring, b.get(i), i < deltas.size() ? deltas[i] : std::nan(""));
      if (!why.empty())
        throw InputError(sc.where(&s.beam.file) + ": particle " + std::to_string(i) + " of the file: " + why);
    }
    return b;
  }
  const double sigma = s.beam.momentum.sigma, cut = s.beam.momentum.cut;
  const uint64_t seed = static_cast<uint64_t>(s.beam.seed);
  if (n == 1) {
    deltas = {s.beam.momentum.delta};
  } else if (s.beam.momentum.distribution == "quantile") {
    deltas = truncated_gaussian_quantiles(n, sigma, cut);
  } else {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    deltas.clear();
    while (deltas.size() < n) {
      const double z = g(rng);
      if (std::abs(z) <= cut) deltas.push_back(sigma * z);
    }
  }
  // A bunch in (tau, delta): drawn here, replacing the deltas above.
  std::vector<double> taus, ptaus;
  if (s.beam.longitudinal.distribution == "delta_only" && s.beam.longitudinal.bunch_length > 0)
    throw InputError(sc.where(&s.beam.longitudinal.bunch_length) +
                     " is the length of a drawn bunch: set beam.longitudinal.distribution = gaussian");
  const Kinematics k = ring.kinematics();
  if (s.beam.longitudinal.distribution == "gaussian" && n > 1) {
    const double sp = ring.reference.beta0 * sigma;  // rms ptau (ptau = beta0 delta at first order)
    const double length = s.beam.longitudinal.bunch_length / ring.reference.beta0;  // rms tau; 0: matched
    // Matched: the 6D matrix's synchrotron mode, scaled to the rms ptau (tau and ptau
    // from it; x and px as beam.launch puts them).
    const SynchrotronMode z = length > 0 ? SynchrotronMode{} : synchrotron_mode(ring);
    const std::complex<double> v4 = z.vector[4], v5 = z.vector[5];
    const double scale = length > 0 ? 0.0 : sp / std::abs(v5);
    std::mt19937_64 lrng(seed ^ 0xD6E8FEB86659FD93ull);
    std::normal_distribution<double> g(0.0, 1.0);
    deltas.clear();
    while (deltas.size() < n) {
      const double a = g(lrng), b = g(lrng);
      if (a * a + b * b > cut * cut) continue;
      const double tau = length > 0 ? length * a : scale * (a * v4.real() - b * v4.imag());
      const double pt = length > 0 ? sp * b : scale * (a * v5.real() - b * v5.imag());
      taus.push_back(tau);
      ptaus.push_back(pt);
      deltas.push_back(delta_from_ptau(k, pt));
    }
  }
  const double radius = s.beam.transverse.radius;
  const BeamEmittances em = beam_emittances(sc, ring.reference);
  const double ex = em.x, ey = em.y;
  const bool waterbag = s.beam.transverse.distribution == "waterbag";
  double bx = 0, ax = 0, by = 0, ay = 0;
  if (ex > 0 || ey > 0) {
    // A mismatched beam: the ring's beta and alpha at s = 0 times F (gamma then follows).
    const OpticsResult o = compute_optics(ring, true);
    const double f = s.beam.transverse.mismatch;
    bx = f * o.twiss.front().beta_x;
    ax = f * o.twiss.front().alpha_x;
    by = f * o.twiss.front().beta_y;
    ay = f * o.twiss.front().alpha_y;
  } else if (waterbag || s.beam.transverse.mismatch != 1.0) {
    throw InputError(sc.where(waterbag ? static_cast<const void*>(&s.beam.transverse.distribution)
                                       : static_cast<const void*>(&s.beam.transverse.mismatch)) +
                     " shapes an emittance: give beam.transverse.emittance_x/_y (or normalized_emittance_x/_y)");
  }
  std::mt19937_64 grng(seed ^ 0x5851F42D4C957F2Dull);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::mt19937_64 trng(seed ^ 0x9E3779B97F4A7C15ull);  // its own stream: deltas do not move when radius changes
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const bool closed = s.beam.launch == "closed_orbit";
  Particles beam;
  beam.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    ParticleState p;
    if (closed) {
      p = to_state(closed_orbit(ring, deltas[i]));
    }
    p.ptau = ptaus.empty() ? ptau_from_delta(k, deltas[i]) : ptaus[i];
    if (!taus.empty()) p.tau = taus[i];
    if (radius > 0) {
      const double r = radius * std::sqrt(u(trng)), th = constants::two_pi * u(trng);
      p.x += r * std::cos(th);
      p.y += r * std::sin(th);
    }
    // Gaussian in normalised phase space: x = sqrt(eps beta) u, px = -sqrt(eps/beta)(alpha u + v).
    // A waterbag: (u, v) of both planes uniform in the 4D ball of radius sqrt(6), so that
    // <u^2> = <v^2> = 1 as for the Gaussian (a direction from four normal draws, the radius
    // from one uniform draw as sqrt(6) U^(1/4)).
    if (waterbag) {
      double z[4], r2 = 0;
      for (double& v : z) {
        v = gauss(grng);
        r2 += v * v;
      }
      const double scale = std::sqrt(6.0) * std::pow(u(grng), 0.25) / std::sqrt(r2);
      for (double& v : z) v *= scale;
      p.x += std::sqrt(ex * bx) * z[0];
      p.px += -std::sqrt(ex / bx) * (ax * z[0] + z[1]);
      p.y += std::sqrt(ey * by) * z[2];
      p.py += -std::sqrt(ey / by) * (ay * z[2] + z[3]);
    }
    if (ex > 0 && !waterbag) {
      const double a = gauss(grng), b = gauss(grng);
      p.x += std::sqrt(ex * bx) * a;
      p.px += -std::sqrt(ex / bx) * (ax * a + b);
    }
    if (ey > 0 && !waterbag) {
      const double a = gauss(grng), b = gauss(grng);
      p.y += std::sqrt(ey * by) * a;
      p.py += -std::sqrt(ey / by) * (ay * a + b);
    }
    p.sx = spin0[0];
    p.sy = spin0[1];
    p.ss = spin0[2];
    if (frame.counter_rotating) {  // the lab-frame draws in the beam's own frame (y down)
      const ParticleState co = closed ? to_state(closed_orbit(ring, deltas[i])) : ParticleState{};
      p.y = frame.vertical_about(p.y, co.y);
      p.py = frame.vertical_about(p.py, co.py);
      p.sy = frame.vertical(p.sy);
    }
    beam.set(i, p);
  }
  return beam;
}
}  // namespace sextant

namespace sextant {
std::unique_ptr<KnobRamp> build_ramp(const Scenario& sc, const Ring& ring, const ControlSystem& control) {
  const Settings& s = sc.settings();
  if (s.control.ramp.file.empty()) return nullptr;
  const std::string where = sc.where(&s.control.ramp.file);
  auto ramp = std::make_unique<KnobRamp>(read_ramp_file(sc.resolve(s.control.ramp.file)), ring, where);
  for (const auto& f : control.families())
    if (f.enabled && ramp->ramps().count(f.knob))
      throw InputError(where + ": knob '" + f.knob + "' is driven by a sextupole loop and cannot also be ramped");
  return ramp;
}

std::unique_ptr<ControlSystem> build_control(const Scenario& sc, Ring& ring) {
  const Settings& s = sc.settings();
  PolarimeterSettings pol;
  pol.turns_per_period = std::max<int64_t>(1, std::llround(s.control.pid.period * ring.revolution_frequency()));
  pol.cumulative = s.control.polarimeter.window == "cumulative";
  pol.noise = s.control.polarimeter.noise;
  pol.noise_per_period = s.control.polarimeter.noise_placement == "period";
  pol.seed = static_cast<uint64_t>(s.beam.seed);
  const auto& p = s.control.polarimeter;
  pol.counting = p.model == "counting";
  if (pol.counting) {
    // The counting model's noise is its counts' statistics: a Gaussian noise beside it
    // would be counted twice.
    if (p.noise != 0.0)
      throw InputError(sc.where(&p.noise) + ": control.polarimeter.noise is the gaussian model's; the counting "
                       "model's noise comes from its counts (set control.polarimeter.noise: 0)");
    if (p.noise_placement == "period")
      throw InputError(sc.where(&p.noise_placement) + ": control.polarimeter.noise_placement is the gaussian "
                       "model's; the counting model's window sums its counts");
  }
  // The particles stored: beam.intensity, the real particles the tracked ones stand for.
  pol.intensity = s.beam.intensity;
  if (pol.counting && !(s.beam.intensity > 0))
    throw InputError(sc.where(&s.beam.intensity) + ": the counting polarimeter counts the stored particles: give "
                     "beam.intensity (e.g. 1e10)");
  pol.lifetime = p.lifetime;
  pol.efficiency = p.efficiency;
  pol.analysing_power = p.analysing_power;
  if (!p.analysing_power_table.empty()) {
    std::string where = sc.where(&p.analysing_power_table);
    if (!pol.counting)
      throw InputError(where + ": an A(theta) table is the counting model's (control.polarimeter.model: counting)");
    if (!sc.is_default(&p.analysing_power))
      throw InputError(where + ": give an A(theta) table or control.polarimeter.analysing_power, not both");
    const NumberRows table = parse_rows(p.analysing_power_table);
    if (!table.bad.empty()) throw InputError(where + ": '" + table.bad + "' is not a number");
    double lo = table.rows.empty() || table.rows.front().empty() ? 0.0 : table.rows.front()[0];
    double hi = table.rows.empty() || table.rows.back().empty() ? 0.0 : table.rows.back()[0];
    if (!p.acceptance.empty()) {
      const NumberRows a = parse_rows(p.acceptance);
      if (!a.bad.empty() || a.rows.size() != 1 || a.rows[0].size() != 2)
        throw InputError(sc.where(&p.acceptance) + ": the acceptance is two angles in degrees, 'theta_min theta_max'");
      lo = a.rows[0][0];
      hi = a.rows[0][1];
      where += " with " + sc.where(&p.acceptance);
    }
    pol.analyser = analyser_bins(table.rows, lo, hi, where);
  } else if (!p.acceptance.empty()) {
    throw InputError(sc.where(&p.acceptance) + ": an acceptance needs an A(theta) table "
                     "(control.polarimeter.analysing_power_table)");
  }
  pol.update_error = p.update_error;
  if (p.update_error > 0 && !(pol.counting && !pol.cumulative))
    throw InputError(sc.where(&p.update_error) + ": control.polarimeter.update_error needs the counting model "
                     "(control.polarimeter.model: counting) and the period window (control.polarimeter.window: "
                     "period), whose error is that of the counts since the last update");
  const double period = static_cast<double>(pol.turns_per_period) * ring.revolution_period();
  ActuatorSettings act;
  // Whole periods, in double first: a delay longer than the run means the set value
  // never arrives within it, which a delay of one period more than the run already
  // gives (and an int cannot hold 3e9 periods, nor memory their queue).
  const double run_periods = std::ceil(s.tracking.duration / period) + 1.0;
  act.delay_periods =
      static_cast<int>(std::min({std::round(s.control.actuator.delay / period), run_periods + 1.0, 2e9}));
  act.slew_rate = s.control.actuator.slew_rate;
  act.hysteresis.width = s.control.actuator.hysteresis_width;
  act.hysteresis.saturation = s.control.actuator.saturation;
  act.ripple_amplitude = s.control.actuator.ripple_amplitude;
  act.ripple_frequency = s.control.actuator.ripple_frequency;
  std::vector<FamilySettings> fams;
  // One family from control.pid or control.pid2 (its gains and strength limits its own;
  // the loop's form, anti-windup and actuator control.pid's for both).
  auto family = [&](const auto& loop) {
    FamilySettings f;
    f.knob = loop.knob;
    if (!ring.has_knob(f.knob)) {
      const std::string list = knob_list(ring);
      bool unfamilied = false;
      for (const auto& e : ring.elements)
        if (const auto* q = std::get_if<Quadrupole>(&e); q && q->family == Family::None) unfamilied = true;
      throw InputError(sc.where(&loop.knob) + ": the ring has no knob '" + f.knob + "' (knobs: " + list + ")" +
                       (unfamilied ? "; its quadrupoles have no family: give them family: F or D in the ring file "
                                     "to bind them to the family knobs"
                                   : ""));
    }
    f.enabled = loop.enabled;
    f.pid.kp = loop.kp;
    f.pid.ki = loop.ki;
    f.pid.kd = loop.kd;
    f.pid.incremental = s.control.pid.form == "incremental";
    f.pid.accumulate = s.control.pid.form == "accumulate";
    f.pid.derivative_on_measurement = s.control.pid.derivative == "measurement";
    f.pid.derivative_per_period = s.control.pid.derivative_form == "difference";
    f.pid.out_min = loop.output_min;  // each family's own strength limits
    f.pid.out_max = loop.output_max;
    f.pid.anti_windup = s.control.pid.anti_windup;
    f.actuator = act;
    return f;
  };
  if (!(s.control.pid.output_min < s.control.pid.output_max))
    throw InputError(sc.where(&s.control.pid.output_min) + " must be below control.pid.output_max");
  if (!(s.control.pid2.output_min < s.control.pid2.output_max))
    throw InputError(sc.where(&s.control.pid2.output_min) + " must be below control.pid2.output_max");
  // A ring without the first loop's knob (a ring file whose quadrupoles have no family)
  // runs with the loop off and no ripple: no family at all, so nothing sets or reads a
  // sextupole (timeseries.csv's per-family columns are then NaN, summary.json has no
  // families). With the loop on, the knob is required and its absence an error.
  const bool idle = !s.control.pid.enabled && s.control.actuator.ripple_amplitude == 0.0 && !s.control.pid2.enabled;
  if (!(idle && !ring.has_knob(s.control.pid.knob))) fams.push_back(family(s.control.pid));
  if (s.control.pid2.enabled) {
    fams.push_back(family(s.control.pid2));
    if (fams[1].knob == fams[0].knob)
      throw InputError(sc.where(&s.control.pid2.knob) + " must differ from control.pid.knob");
  }
  StrayFieldSettings stray;
  stray.base = s.ring.imperfections.vertical_field;
  stray.spread = s.ring.imperfections.vertical_field_spread;
  return std::make_unique<ControlSystem>(ring, pol, std::move(fams), stray);
}
}  // namespace sextant

namespace sextant {
std::unique_ptr<GasScattering> build_gas(const Scenario& sc, const Ring& ring) {
  const auto& g = sc.settings().ring.gas;
  if (!(g.pressure > 0)) return nullptr;
  std::vector<GasComponent> gas;
  try {
    gas = parse_gas(g.composition);
  } catch (const InputError& e) {
    throw InputError(sc.where(&g.composition) + ": " + e.what());
  }
  const GasProperties p = gas_properties(gas);
  const Reference& ref = ring.reference;
  const double z = ref.species.charge, length = ring.circumference();
  // The turn's thickness, g/cm^2: density (kg/m^3 = 1e-3 g/cm^3) times the path (m = 100 cm).
  const double x = gas_mass_density(p, g.pressure, g.temperature) * 0.1 * length;
  GasScatteringSettings s;
  // Rossi-Greisen (Highland's formula without its logarithm): the mean square angle adds
  // over the turns (docs/theory.md, "Residual gas").
  s.angle_rms = rossi_greisen_angle(x / p.radiation_length, ref.beta0, ref.p0_MeV, z);
  // The lumped kick at s = 0 that grows the emittance as the scattering round the ring
  // does: d<J>/dturn = <beta> theta^2 / 2 (the ring-average beta).
  const OpticsResult o = compute_optics(ring, true);
  const RingMeanBeta mean = ring_mean_beta(o);
  const TwissPoint& t0 = o.twiss.front();
  s.kick_x = s.angle_rms * std::sqrt(mean.x / t0.beta_x);
  s.kick_y = s.angle_rms * std::sqrt(mean.y / t0.beta_y);
  s.energy_loss = bethe_stopping_power(p, ref.beta0, ref.gamma0, ref.species.mass_MeV, z) * x / ref.p0_MeV;
  if (g.acceptance_angle > 0)
    s.loss_probability = gas_number_density(g.pressure, g.temperature) * length *
                         single_scattering_cross_section(p, ref.beta0, ref.p0_MeV, z, g.acceptance_angle);
  s.seed = static_cast<uint64_t>(sc.settings().beam.seed) ^ 0x6A5D39EAE116586Dull;
  return std::make_unique<GasScattering>(s);
}
}  // namespace sextant

namespace sextant {
std::unique_ptr<RfNoise> build_rf_noise(const Scenario& sc, const Ring& ring) {
  const auto& n = sc.settings().ring.rf.noise;
  RfNoiseSettings s;
  s.phase = {n.phase, parse_noise_spectrum(n.phase_spectrum)};
  s.amplitude = {n.amplitude, parse_noise_spectrum(n.amplitude_spectrum)};
  s.frequency = {n.frequency, parse_noise_spectrum(n.frequency_spectrum)};
  if (!s.any()) return nullptr;
  if (!ring.active_rf())
    throw InputError(sc.where(n.phase != 0 ? &n.phase : n.amplitude != 0 ? &n.amplitude : &n.frequency) +
                     ": RF noise needs an RF cavity with a voltage (ring.rf.enabled, ring.rf.voltage)");
  s.stretch = n.stretch;
  s.octaves = static_cast<int>(n.octaves);
  s.seed = static_cast<uint64_t>(sc.settings().beam.seed) ^ 0x3C6EF372FE94F82Bull;
  return std::make_unique<RfNoise>(s);
}
}  // namespace sextant

namespace sextant {
IbsLattice ibs_lattice(const OpticsResult& o) {
  IbsLattice l;
  l.circumference = o.circumference;
  for (const TwissPoint& t : o.twiss)
    l.points.push_back({t.s, t.beta_x, t.alpha_x, t.beta_y, t.alpha_y, t.dx, t.dpx, t.x_co, t.px_co, t.y_co, t.py_co});
  return l;
}

StochasticEffects::StochasticEffects() = default;
StochasticEffects::StochasticEffects(StochasticEffects&&) noexcept = default;
StochasticEffects::~StochasticEffects() = default;
StochasticEffects build_stochastic(const Scenario& sc, const Ring& ring) {
  StochasticEffects fx;
  fx.gas = build_gas(sc, ring);
  fx.ibs = build_ibs(sc, ring);
  fx.rf_noise = build_rf_noise(sc, ring);
  return fx;
}

std::unique_ptr<IbsKicks> build_ibs(const Scenario& sc, const Ring& ring) {
  const Settings& st = sc.settings();
  const auto& c = st.ring.ibs;
  if (c.model == "none") return nullptr;
  const auto need = [&](bool ok, const void* key, const char* what) {
    if (!ok) throw InputError(sc.where(key) + ": " + what + " (ring.ibs.model = nagaitsev)");
  };
  need(st.beam.intensity > 0, &st.beam.intensity, "intrabeam scattering needs the bunch's particles");
  const BeamEmittances em = beam_emittances(sc, ring.reference);
  need(em.x > 0, &st.beam.transverse.emittance_x, "intrabeam scattering needs the emittance");
  need(em.y > 0, &st.beam.transverse.emittance_y, "intrabeam scattering needs the emittance");
  need(st.beam.momentum.sigma > 0, &st.beam.momentum.sigma, "intrabeam scattering needs the momentum spread");
  need(ring.active_rf() != nullptr, &c.model,
       "intrabeam scattering is computed for a bunch: the ring needs an RF cavity with a voltage");
  const OpticsResult o = compute_optics(ring, true);
  const Reference& ref = ring.reference;
  IbsBeam b;
  b.particles = st.beam.intensity / static_cast<double>(c.bunches);
  b.emittance_x = em.x;
  b.emittance_y = em.y;
  b.sigma_delta = st.beam.momentum.sigma;
  b.bunch_length = c.bunch_length > 0 ? c.bunch_length
                                      : std::abs(o.slip_factor) * o.circumference * b.sigma_delta /
                                            (constants::two_pi * o.synchrotron_tune);
  b.beta = ref.beta0;
  b.gamma = ref.gamma0;
  b.mass_MeV = ref.species.mass_MeV;
  b.charge = ref.species.charge;
  IbsModel m;
  m.lattice = ibs_lattice(o);
  m.beam = b;
  m.coulomb_log = c.coulomb_log;  // 0: the bunch's, recomputed with the rates
  m.t_rev = ring.revolution_period();
  m.bunched = true;
  m.seed = static_cast<uint64_t>(st.beam.seed) ^ 0xA54FF53A5F1D36F1ull;
  return std::make_unique<IbsKicks>(m);
}
}  // namespace sextant
