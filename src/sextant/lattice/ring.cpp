#include "sextant/lattice/ring.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "sextant/core/constants.hpp"
#include "sextant/core/serialize.hpp"

namespace sextant {

namespace {
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }
}  // namespace

double Ring::circumference() const {
  // A counter-rotating ring sums its lengths in the order of the ring it mirrors, so
  // both beams have bit for bit one circumference (and one revolution period).
  double c = 0.0;
  if (reversed_)
    for (auto e = elements.rbegin(); e != elements.rend(); ++e) c += element_length(*e);
  else
    for (const auto& e : elements) c += element_length(e);
  return c;
}

PrepareContext Ring::prepare_context() const {
  const double pc = reference.p0_MeV * 1e6;  // eV
  const double q = reference.species.charge;
  const double to_norm = q * constants::c / pc;  // T -> 1/m (q B/p0)
  PrepareContext c{reference, kinematics(), radial_field * to_norm, vertical_field * to_norm, circumference(), to_norm};
  return c;
}

void Ring::prepare_one(std::size_t i, const PrepareContext& c) {
  const std::string why = element_problem(elements[i]);
  if (!why.empty()) throw InputError("element " + std::to_string(i) + ": " + why);
  std::visit(
      [&](const auto& e) {
        using T = std::decay_t<decltype(e)>;
        if (!std::holds_alternative<Prepared<T>>(prepared_[i])) prepared_[i] = Prepared<T>{};
        auto& p = std::get<Prepared<T>>(prepared_[i]);
        p.e = e;
        e.prepare(c, p.c);  // in place: solver caches keep what has not changed
      },
      elements[i]);
  fingerprint_[i].clear();
  param_values(elements[i], fingerprint_[i]);
  ++element_prepares_;
}

void Ring::prepare() {
  prepared_.resize(elements.size());
  fingerprint_.resize(elements.size());
  const PrepareContext c = prepare_context();
  for (std::size_t i = 0; i < elements.size(); ++i) prepare_one(i, c);
  prepared_fields_[0] = radial_field;
  prepared_fields_[1] = vertical_field;
  prepared_fields_[2] = reference.p0_MeV;
  prepared_fields_[3] = reference.species.charge;
  prepared_fields_[4] = reference.species.mass_MeV;
  prepared_circumference_ = c.circumference;
  is_prepared_ = true;
}

void Ring::prepare_elements(const std::vector<std::size_t>& which) {
  const bool everything = !is_prepared_ || prepared_.size() != elements.size() ||
                          !same_bits(prepared_fields_[0], radial_field) ||
                          !same_bits(prepared_fields_[1], vertical_field) ||
                          !same_bits(prepared_circumference_, circumference());
  if (everything) return prepare();
  const PrepareContext c = prepare_context();
  for (std::size_t i : which) prepare_one(i, c);
}

std::string Ring::stale(std::size_t first, std::size_t last) const {
  if (!is_prepared_) return "the ring was never prepared";
  if (prepared_.size() != elements.size())
    return "elements were added or removed since prepare() (" + std::to_string(prepared_.size()) + " then, " +
           std::to_string(elements.size()) + " now)";
  if (!same_bits(prepared_fields_[0], radial_field) || !same_bits(prepared_fields_[1], vertical_field))
    return "the ring's uniform fields changed since prepare()";
  if (!same_bits(prepared_fields_[2], reference.p0_MeV) || !same_bits(prepared_fields_[3], reference.species.charge) ||
      !same_bits(prepared_fields_[4], reference.species.mass_MeV))
    return "the reference particle changed since prepare()";
  for (std::size_t i = first; i < last && i < elements.size(); ++i) {
    const std::string* why = nullptr;
    std::visit(
        [&](const auto& e) {
          using T = std::decay_t<decltype(e)>;
          if (!std::holds_alternative<Prepared<T>>(prepared_[i])) {
            static const std::string s = "an element was replaced";
            why = &s;
            return;
          }
          const auto& ps = T::params();
          const auto& f = fingerprint_[i];
          for (std::size_t j = 0; j < ps.size(); ++j)
            if (!same_bits(ps[j].get(e), f[j])) {
              why = &ps[j].spec.name;
              return;
            }
        },
        elements[i]);
    if (why) return "element " + std::to_string(i) + " '" + element_name(elements[i]) + "' changed since prepare() (" + *why + ")";
  }
  return "";
}

std::vector<double> Ring::parameters() const {
  std::vector<double> f = {vertical_field,          radial_field, aperture, reference.p0_MeV, reference.species.charge,
                           reference.species.mass_MeV};
  for (const Element& e : elements) param_values(e, f);
  return f;
}

std::size_t Ring::parameter_index(std::size_t element, const std::string& name) const {
  std::size_t n = kRingParameters;
  for (std::size_t i = 0; i < element; ++i) n += element_params(elements[i]).size();
  const auto params = element_params(elements.at(element));
  for (std::size_t j = 0; j < params.size(); ++j)
    if (params[j].name == name) return n + j;
  return std::string::npos;
}

std::size_t Ring::ring_parameter_index(const std::string& name) {
  if (name == "vertical_field") return 0;
  if (name == "radial_field") return 1;
  throw InputError("ring: no ring-level parameter '" + name + "' (vertical_field, radial_field)");
}

const std::vector<PreparedElement>& Ring::prepared(std::size_t first, std::size_t last) const {
  const std::string why = stale(first, last);
  if (!why.empty()) throw InputError("ring: " + why + ": call prepare() before tracking");
  return prepared_;
}

double Ring::ring_param(const std::string& name) const {
  if (name == "vertical_field") return vertical_field;
  if (name == "radial_field") return radial_field;
  throw InputError("ring: no ring-level parameter '" + name + "' (vertical_field, radial_field)");
}
void Ring::set_ring_param(const std::string& name, double value) {
  if (!std::isfinite(value)) throw InputError("ring: parameter '" + name + "' expects a finite number");
  if (name == "vertical_field")
    vertical_field = value;
  else if (name == "radial_field")
    radial_field = value;
  else
    throw InputError("ring: no ring-level parameter '" + name + "' (vertical_field, radial_field)");
}

void Ring::set_rf_stable_phase(double slip_factor) {
  for (auto& el : elements)
    if (auto* rf = std::get_if<RFCavity>(&el); rf && std::isnan(rf->phase))
      rf->phase = slip_factor > 0.0 ? constants::pi : 0.0;
  prepare();
}

const RFCavity* Ring::active_rf() const {
  for (const auto& el : elements)
    if (const auto* rf = std::get_if<RFCavity>(&el); rf && rf->enabled && rf->voltage > 0) return rf;
  return nullptr;
}

double Ring::rf_bucket_drift_per_turn() const {
  const RFCavity* rf = active_rf();
  if (!rf) return 0.0;
  return rf->frequency_offset * circumference() / ((1.0 + rf->frequency_offset) * reference.beta0);
}

void Ring::save_state(Writer& w) const {
  w.pod(vertical_field);
  w.pod(radial_field);
  w.pod<uint64_t>(elements.size());
  std::vector<double> v;
  for (const auto& el : elements) {
    v.clear();
    param_values(el, v);
    w.vec(v);
  }
  w.pod<uint64_t>(knobs_.size());
  for (const auto& k : knobs_) w.pod(k.value);
}

void Ring::load_state(Reader& r) {
  r.pod(vertical_field);
  r.pod(radial_field);
  uint64_t n = 0;
  r.pod(n);
  if (n != elements.size()) throw InputError("checkpoint: the ring differs from the scenario's");
  std::vector<double> v, mine;
  for (auto& el : elements) {
    r.vec(v);
    mine.clear();
    param_values(el, mine);
    if (v.size() != mine.size()) throw InputError("checkpoint: the ring differs from the scenario's");
    std::visit(
        [&](auto& e) {
          const auto& ps = std::decay_t<decltype(e)>::params();
          for (std::size_t j = 0; j < ps.size(); ++j) {
            const std::string why = param_problem(ps[j].spec, v[j]);
            if (!why.empty())
              throw InputError("checkpoint: element '" + e.name + "' parameter '" + ps[j].spec.name + "' " + why);
            ps[j].set(e, v[j]);
          }
        },
        el);
  }
  r.pod(n);
  if (n != knobs_.size()) throw InputError("checkpoint: the ring's knobs differ from the scenario's");
  for (auto& k : knobs_) {
    r.pod(k.value);
    if (!std::isfinite(k.value)) throw InputError("checkpoint: knob '" + k.name + "' is not finite");
  }
  if (!std::isfinite(vertical_field) || !std::isfinite(radial_field))
    throw InputError("checkpoint: the ring's uniform fields are not finite");
  prepare();
}

void Ring::add_knob(const std::string& name, const std::string& unit, std::vector<KnobBinding> bindings) {
  Knob k{name, unit, 0.0, std::move(bindings), true, ""};
  auto read = [&](const KnobBinding& b) {
    return b.element == kRingParameter ? ring_param(b.param) : get_param(elements.at(b.element), b.param);
  };
  if (!k.bindings.empty()) {
    const KnobBinding& b0 = k.bindings.front();
    k.value = read(b0) / b0.factor;
    for (const auto& b : k.bindings) {
      const double want = b.factor * k.value, have = read(b);
      if (want != have) {  // (+0 and -0 agree)
        k.consistent = false;
        const std::string where = b.element == kRingParameter ? "the ring" : "'" + element_name(elements[b.element]) + "'";
        const std::string first =
            b0.element == kRingParameter ? "the ring" : "'" + element_name(elements[b0.element]) + "'";
        k.inconsistency = b.param + " of " + where + " is " + std::to_string(have) + ", of " + first + " " +
                          std::to_string(read(b0));
        break;
      }
    }
  }
  for (auto& existing : knobs_)
    if (existing.name == name) {
      existing = std::move(k);
      return;
    }
  knobs_.push_back(std::move(k));
}

void Ring::reread_knobs() {
  const std::vector<Knob> old = knobs_;
  for (const auto& k : old) add_knob(k.name, k.unit, k.bindings);
}

bool Ring::has_knob(const std::string& name) const {
  for (const auto& k : knobs_)
    if (k.name == name) return true;
  return false;
}

const Knob& Ring::knob_info(const std::string& name) const {
  for (const auto& k : knobs_)
    if (k.name == name) return k;
  std::string list;
  for (const auto& k : knobs_) list += (list.empty() ? "" : ", ") + k.name;
  throw InputError("unknown knob '" + name + "' (this ring has: " + (list.empty() ? "none" : list) + ")");
}

void Ring::share_knobs(Ring& other) {
  if (&other == this) return;
  if (!knob_set_.set) {
    knob_set_.set = std::make_shared<std::vector<Ring*>>(std::vector<Ring*>{this});
    knob_set_.owner = this;
  }
  other.knob_set_.leave();
  other.knob_set_.set = knob_set_.set;
  other.knob_set_.owner = &other;
  knob_set_.set->push_back(&other);
}

void Ring::set_knob(const std::string& name, double value) {
  apply_knob(name, value);
  if (knob_set_.set)
    for (Ring* r : *knob_set_.set)
      if (r != this && r->has_knob(name)) r->apply_knob(name, value);
}

void Ring::apply_knob(const std::string& name, double value) {
  const Knob& info = knob_info(name);
  Knob& k = knobs_[static_cast<std::size_t>(&info - knobs_.data())];
  if (!k.consistent)
    throw InputError("knob '" + name + "' binds parameters that differ (" + k.inconsistency +
                     "): setting it would overwrite them all; make them equal (times their factors) or set the "
                     "elements directly");
  if (!std::isfinite(value)) throw InputError("knob '" + name + "': value must be finite");
  std::vector<std::size_t> touched;
  for (const auto& b : k.bindings) {
    if (b.element == kRingParameter) {
      set_ring_param(b.param, b.factor * value);
    } else {
      set_param(elements.at(b.element), b.param, b.factor * value);
      touched.push_back(b.element);
    }
  }
  k.value = value;
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
  const uint64_t before = element_prepares_;
  prepare_elements(touched);
  k.prepares += element_prepares_ - before;
}

Ring Ring::counter_rotating() const {
  Ring r;
  r.reversed_ = !reversed_;
  r.reference = reference;
  r.aperture = aperture;
  r.vertical_field = 0.0 - vertical_field;
  r.radial_field = radial_field;
  const std::size_t n = elements.size();
  r.elements.reserve(n);
  for (std::size_t i = 0; i < n; ++i) r.elements.push_back(counter_rotating_element(elements[n - 1 - i], reference));
  for (const auto& k : knobs_) {
    std::vector<KnobBinding> b;
    for (const auto& x : k.bindings) {
      if (x.element == kRingParameter)
        b.push_back({x.element, x.param, x.param == "vertical_field" ? -x.factor : x.factor});
      else
        b.push_back({n - 1 - x.element, x.param, x.factor * reversal_sign(elements[x.element], x.param)});
    }
    r.add_knob(k.name, k.unit, std::move(b));
  }
  r.prepare();
  return r;
}

double Ring::knob(const std::string& name) const { return knob_info(name).value; }

void add_standard_knobs(Ring& ring) {
  ring.add_knob("imperfections.vertical_field", "T", {{kRingParameter, "vertical_field", 1.0}});
  ring.add_knob("imperfections.radial_field", "T", {{kRingParameter, "radial_field", 1.0}});
  std::vector<KnobBinding> volt, off, grad, sext, qf, qd;
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    const Element& el = ring.elements[i];
    if (std::holds_alternative<RFCavity>(el)) {
      volt.push_back({i, "voltage", 1.0});
      off.push_back({i, "frequency_offset", 1.0});
    } else if (const auto* q = std::get_if<Quadrupole>(&el); q && q->family != Family::None) {
      const double s = q->family == Family::F ? 1.0 : -1.0;
      grad.push_back({i, "gradient", s});
      sext.push_back({i, "sextupole", s});
      (q->family == Family::F ? qf : qd).push_back({i, "sextupole", s});
    }
  }
  if (!volt.empty()) {
    ring.add_knob("rf.voltage", "V", volt);
    ring.add_knob("rf.frequency_offset", "1", off);
  }
  if (!grad.empty()) {
    ring.add_knob("quadrupole.gradient", "T/m", grad);
    ring.add_knob("sextupole.strength", "T/m^2", sext);
  }
  if (!qf.empty()) ring.add_knob("sextupole.qf", "T/m^2", qf);
  if (!qd.empty()) ring.add_knob("sextupole.qd", "T/m^2", qd);
}

double deflector_length(const Hybrid696Options& opt) {
  const double cell = opt.circumference / opt.cells;
  return opt.deflector_length > 0 ? opt.deflector_length
         : opt.literal_layout     ? 0.5 * cell
                                  : 0.5 * cell - opt.quad_length;
}

Ring make_hybrid696(const Reference& ref, const Hybrid696Options& opt) {
  Ring ring;
  ring.reference = ref;
  const double cell = opt.circumference / opt.cells;
  const double lq = opt.quad_length;
  const double ld = deflector_length(opt);
  // Each drift; a soft-edge deflector reaches fringe/2 into each neighbouring drift.
  const double lo = 0.5 * (cell - ld - lq) - (opt.edge == EdgeModel::Soft ? 0.5 * opt.fringe_length : 0.0);
  const double radius = opt.cells * ld / constants::two_pi;

  ring.elements.push_back(Marker{"polarimeter"});
  for (int i = 0; i < opt.cells; ++i) {
    const bool focusing = i % 2 == 0;
    const double sign = focusing ? 1.0 : -1.0;
    Deflector d;
    const std::string index = std::to_string(i);
    d.name = "DEF";
    d.name += index;
    d.length = ld;
    d.radius = radius;
    d.field_index = opt.field_index;
    d.edge = opt.edge;
    d.fringe_length = opt.fringe_length;
    d.stepper = opt.deflector_stepper;
    ring.elements.push_back(d);
    ring.elements.push_back(Drift{"O" + index + "a", lo, opt.magnet_stepper});
    Quadrupole q;
    q.name = focusing ? "QF" : "QD";
    q.name += index;
    q.length = lq;
    q.gradient = sign * opt.gradient;
    q.sextupole = sign * opt.sextupole;
    q.family = focusing ? Family::F : Family::D;
    q.stepper = opt.magnet_stepper;
    if (i == 0) {
      // The RF cavity sits at the centre of this straight: split the quad around it.
      q.length = 0.5 * lq;
      ring.elements.push_back(q);
      RFCavity rf;
      rf.name = "RF";
      rf.enabled = opt.rf_enabled;
      rf.voltage = opt.rf_voltage;
      rf.harmonic = opt.rf_harmonic;
      rf.frequency_offset = opt.rf_frequency_offset;
      ring.elements.push_back(rf);
      ring.elements.push_back(q);
    } else {
      ring.elements.push_back(q);
    }
    ring.elements.push_back(Drift{"O" + index + "b", lo, opt.magnet_stepper});
    if (opt.monitors) ring.elements.push_back(Monitor{"BPM" + index});
  }
  add_standard_knobs(ring);
  ring.prepare();
  return ring;
}
}  // namespace sextant
