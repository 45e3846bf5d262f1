#pragma once
#include <string>
#include <vector>

#include "sextant/elements/params.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/fields/uniform_field.hpp"
#include "sextant/integrators/gauss_legendre.hpp"
#include "sextant/physics/thomas_bmt.hpp"

namespace sextant {
/// Field-free straight section. With a uniform imperfection field present the drift is
/// integrated by the field stepper (straight frame, uniform B); otherwise it is the
/// exact drift map.
struct Drift {
  static constexpr const char* kind = "drift";
  static constexpr const char* madx_keyword = "DRIFT";
  static constexpr const char* doc = "field-free straight section (exact drift; the stepper with stray fields)";
  std::string name;
  double length = 0.0;  // m
  StepperSettings stepper{3, 1};
  double longitudinal_field = 0.0;  // B_s, T: a field error (solenoid-like stray field)
  double radial_field = 0.0;  // extra uniform B_x over this element, T (a field error)
  double potential = 0.0;     // V: the drift held at this potential (an E_s pair at its ends), a field error

  static const std::vector<Param<Drift>>& params() {
    static const std::vector<Param<Drift>> p = {
        {{"length", "m", "length", ParamSpec::Real, 0.0, 0.0, 1e6, true, true},
         [](const Drift& e) { return e.length; }, [](Drift& e, double v) { e.length = v; }},
        {field_error({"radial_field", "T", "extra uniform radial field B_x over this element (a field error; adds to the ring's)"}),
         [](const Drift& e) { return e.radial_field; }, [](Drift& e, double v) { e.radial_field = v; }},
        {reverses(field_error({"longitudinal_field", "T", "uniform longitudinal magnetic field B_s (a field error; no end fields)"})),
         [](const Drift& e) { return e.longitudinal_field; },
         [](Drift& e, double v) { e.longitudinal_field = v; }},
        {field_error({"potential", "V",
          "the drift's electrostatic potential against the ring (a field error): the longitudinal field of the "
          "potential step at each end (hard edges, as a deflector's) decelerates and re-accelerates the beam"}),
         [](const Drift& e) { return e.potential; }, [](Drift& e, double v) { e.potential = v; }},
        {{"steps", "1", "integrator steps (with stray fields)", ParamSpec::Integer, 1, 1, 100000},
         [](const Drift& e) { return double(e.stepper.steps); }, [](Drift& e, double v) { e.stepper.steps = int(v); }},
        {{"stages", "1", "Gauss-Legendre stages (1, 2, 3: order 2, 4, 6)", ParamSpec::Integer, 3, 1, 3},
         [](const Drift& e) { return double(e.stepper.stages); },
         [](Drift& e, double v) { e.stepper.stages = int(v); }},
    };
    return p;
  }
  // The rows marked reverses() are the parameters that change sign for a beam going round the other way (Ring's
  // counter_rotating: a proper rotation by pi about the radial axis flips B_s).
  struct Cache {
    UniformField uniform;
    double bs = 0.0;  // q B_s/p0, 1/m
    double u = 0.0;   // q phi/(p0 c)
  };
  void prepare(const PrepareContext& c, Cache& k) const {
    k.uniform = {c.bx, c.by};
    if (radial_field != 0.0) k.uniform.bx += radial_field * c.to_norm;
    k.bs = longitudinal_field * c.to_norm;
    k.u = potential * c.reference.species.charge / (c.reference.p0_MeV * 1e6);
  }
};

template <class V>
inline mask_t<V> push(const Prepared<Drift>& d, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  if (d.c.u != 0.0) {
    // Hard potential edges: the canonical coordinates pass unchanged, the kinetic energy
    // steps by -q phi, and the edge's longitudinal field turns the spin (thin-field kick).
    const V outside = mechanical_energy(c.kin, p.ptau, V(0.0)), inside = outside - d.c.u;
    if (c.spin) rotate_spin(p, longitudinal_field_spin_kick(c.kin, p.px, p.py, outside, inside));
    active = integrate(StraightSolenoidField{d.c.uniform, d.c.bs, d.c.u}, c.kin, 0.0, d.e.length, d.e.stepper.stages,
                       d.e.stepper.steps, p, c.spin, nullptr, active);
    if (c.spin) rotate_spin(p, longitudinal_field_spin_kick(c.kin, p.px, p.py, inside, outside));
    return active;
  }
  if (d.c.bs != 0.0)
    return integrate(StraightSolenoidField{d.c.uniform, d.c.bs}, c.kin, 0.0, d.e.length, d.e.stepper.stages,
                     d.e.stepper.steps, p, c.spin, nullptr, active);
  if (d.c.uniform.zero()) return active && exact_drift(c.kin, d.e.length, p);
  return integrate(StraightUniformField{d.c.uniform}, c.kin, 0.0, d.e.length, d.e.stepper.stages, d.e.stepper.steps, p,
                   c.spin, nullptr, active);
}
}  // namespace sextant
