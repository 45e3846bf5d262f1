#include "sextant/lattice/ring.hpp"

#include <cmath>

#include "sextant/core/constants.hpp"
#include "sextant/core/serialize.hpp"

namespace sextant {

namespace {
BendField bend_cache(const Reference& ref, double length, double radius, double electric_field, double field_index,
                     double magnetic_field, double fringe, const UniformField& u) {
  BendField f;
  f.h = 1.0 / radius;
  f.frame_h = f.h;
  f.radius = radius;
  f.length = length;
  f.fringe = fringe;
  f.ubx = u.bx;
  f.uby = u.by;
  const double pc = ref.p0_MeV * 1e6;  // p0 c in eV
  const double q = ref.species.charge;
  if (electric_field != 0.0 && !std::isnan(electric_field)) {
    f.e0 = q * electric_field / pc;
    f.n = field_index;
    f.kind = field_index == 1.0   ? BendField::Cylindrical
             : field_index == 2.0 ? BendField::Spherical
                                  : BendField::General;
  }
  f.bdip = std::isnan(magnetic_field) ? 0.0 : q * magnetic_field * constants::c / pc;
  return f;
}
}  // namespace

double Ring::circumference() const {
  double c = 0.0;
  for (const auto& e : elements) c += element_length(e);
  return c;
}

void Ring::prepare() {
  const double pc = reference.p0_MeV * 1e6;  // eV
  const double q = reference.species.charge;
  const double to_norm = q * constants::c / pc;  // T -> 1/m (q B/p0)
  const UniformField u{radial_field * to_norm, vertical_field * to_norm};
  const double C = circumference();
  const Kinematics kin = kinematics();
  for (auto& el : elements) {
    std::visit(
        [&](auto& e) {
          using T = std::decay_t<decltype(e)>;
          if constexpr (std::is_same_v<T, Drift>) {
            e.uniform = u;
          } else if constexpr (std::is_same_v<T, Quadrupole>) {
            e.kq = e.gradient * to_norm;
            e.ks = e.sextupole * to_norm;
            e.uniform = u;
            update_newton(e.newton, QuadSextField{e.kq, e.ks, e.uniform}, kin, 0.5 * e.length,
                          e.length / e.stepper.steps, e.stepper.stages);
          } else if constexpr (std::is_same_v<T, Deflector>) {
            const double E0 = std::isnan(e.field) ? reference.electric_rigidity() / e.radius : e.field;
            e.cache = bend_cache(reference, e.total_length(), e.radius, E0, e.field_index, 0.0,
                                 e.edge == EdgeModel::Soft ? e.fringe_length : 0.0, u);
            const double body = e.edge == EdgeModel::Soft ? e.length - e.fringe_length : e.length;
            update_newton(e.newton, e.cache, kin, 0.5 * e.length, body / e.stepper.steps, e.stepper.stages);
          } else if constexpr (std::is_same_v<T, SectorDipole>) {
            const double B = std::isnan(e.field) ? reference.rigidity() / e.radius : e.field;
            e.cache = bend_cache(reference, e.length, e.radius, e.electric_field, 1.0, B, 0.0, u);
            update_newton(e.newton, e.cache, kin, 0.5 * e.length, e.length / e.stepper.steps, e.stepper.stages);
          } else if constexpr (std::is_same_v<T, RFCavity>) {
            e.kick = q * e.voltage / pc;
            e.wave_number = constants::two_pi * e.harmonic * (1.0 + e.frequency_offset) * reference.beta0 / C;
            e.phase_s = std::isnan(e.phase) ? constants::pi : e.phase;
          }
        },
        el);
  }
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
  for (const auto& el : elements) {
    if (const auto* q = std::get_if<Quadrupole>(&el)) {
      w.pod(q->gradient);
      w.pod(q->sextupole);
    } else if (const auto* rf = std::get_if<RFCavity>(&el)) {
      w.pod(rf->voltage);
      w.pod(rf->frequency_offset);
    }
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
  for (auto& el : elements) {
    if (auto* q = std::get_if<Quadrupole>(&el)) {
      r.pod(q->gradient);
      r.pod(q->sextupole);
    } else if (auto* rf = std::get_if<RFCavity>(&el)) {
      r.pod(rf->voltage);
      r.pod(rf->frequency_offset);
    }
  }
  r.pod(n);
  if (n != knobs_.size()) throw InputError("checkpoint: the ring's knobs differ from the scenario's");
  for (auto& k : knobs_) r.pod(k.value);
  prepare();
}

void Ring::add_knob(Knob k) {
  for (auto& existing : knobs_)
    if (existing.name == k.name) {
      existing = std::move(k);
      return;
    }
  knobs_.push_back(std::move(k));
}
bool Ring::has_knob(const std::string& name) const {
  for (const auto& k : knobs_)
    if (k.name == name) return true;
  return false;
}
void Ring::set_knob(const std::string& name, double value) {
  for (auto& k : knobs_)
    if (k.name == name) {
      k.value = value;
      k.apply(*this, value);
      prepare();
      return;
    }
  throw InputError("unknown knob '" + name + "'");
}
double Ring::knob(const std::string& name) const {
  for (const auto& k : knobs_)
    if (k.name == name) return k.value;
  throw InputError("unknown knob '" + name + "'");
}

void add_common_knobs(Ring& ring) {
  ring.add_knob(
      {"imperfections.vertical_field", "T", ring.vertical_field, [](Ring& r, double v) { r.vertical_field = v; }});
  ring.add_knob({"imperfections.radial_field", "T", ring.radial_field, [](Ring& r, double v) { r.radial_field = v; }});
  auto for_rf = [](Ring& r, auto fn) {
    for (auto& el : r.elements)
      if (auto* rf = std::get_if<RFCavity>(&el)) fn(*rf);
  };
  double v0 = 0.0, off0 = 0.0;
  for (const auto& el : ring.elements)
    if (const auto* rf = std::get_if<RFCavity>(&el)) {
      v0 = rf->voltage;
      off0 = rf->frequency_offset;
    }
  ring.add_knob(
      {"rf.voltage", "V", v0, [for_rf](Ring& r, double v) { for_rf(r, [v](RFCavity& c) { c.voltage = v; }); }});
  ring.add_knob({"rf.frequency_offset", "1", off0,
                 [for_rf](Ring& r, double v) { for_rf(r, [v](RFCavity& c) { c.frequency_offset = v; }); }});
}

Ring make_hybrid696(const Reference& ref, const Hybrid696Options& opt) {
  Ring ring;
  ring.reference = ref;
  const double cell = opt.circumference / opt.cells;
  const double lq = opt.quad_length;
  const double ld = opt.literal_layout ? 0.5 * cell : 0.5 * cell - lq;  // deflector length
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
    ring.elements.push_back(Drift{"O" + index + "a", lo, opt.magnet_stepper, {}});
    Quadrupole q;
    q.name = focusing ? "QF" : "QD";
    q.name += index;
    q.length = lq;
    q.gradient = sign * opt.gradient;
    q.sextupole = sign * opt.sextupole;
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
    ring.elements.push_back(Drift{"O" + index + "b", lo, opt.magnet_stepper, {}});
  }
  add_common_knobs(ring);
  auto for_quads = [](Ring& r, auto fn) {
    for (auto& el : r.elements)
      if (auto* q = std::get_if<Quadrupole>(&el)) fn(*q, q->name[1] == 'F' ? 1.0 : -1.0);
  };
  ring.add_knob({"quadrupole.gradient", "T/m", opt.gradient, [for_quads](Ring& r, double v) {
                   for_quads(r, [v](Quadrupole& q, double s) { q.gradient = s * v; });
                 }});
  ring.add_knob({"sextupole.strength", "T/m^2", opt.sextupole, [for_quads](Ring& r, double v) {
                   for_quads(r, [v](Quadrupole& q, double s) { q.sextupole = s * v; });
                 }});
  // One family each: QF sextupoles at +v, QD sextupoles at -v (so sextupole.qf =
  // sextupole.qd = k_s is the same as sextupole.strength = k_s).
  auto for_family = [](Ring& r, char fam, double v) {
    for (auto& el : r.elements)
      if (auto* q = std::get_if<Quadrupole>(&el); q && q->name[1] == fam) q->sextupole = fam == 'F' ? v : -v;
  };
  ring.add_knob({"sextupole.qf", "T/m^2", opt.sextupole, [for_family](Ring& r, double v) { for_family(r, 'F', v); }});
  ring.add_knob({"sextupole.qd", "T/m^2", opt.sextupole, [for_family](Ring& r, double v) { for_family(r, 'D', v); }});
  ring.prepare();
  return ring;
}
}  // namespace sextant
