#pragma once
#include <cmath>
#include <string>
#include <vector>

#include "sextant/elements/deflector.hpp"
#include "sextant/elements/params.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/fields/bend_field.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
/// Magnetic sector dipole with a uniform vertical field, hard edges (no edge focusing:
/// a sector magnet), curved frame, with an optional superposed radial electric field
/// (a Wien-filter-like bend, cylindrical potential).
struct SectorDipole {
  static constexpr const char* kind = "sector_dipole";
  static constexpr const char* madx_keyword = "SBEND";
  static constexpr const char* doc = "magnetic sector dipole (uniform B, hard edges), optional radial E";
  std::string name;
  double length = 0.0;          // arc length, m
  double radius = 0.0;          // design radius, m
  double field = std::nan("");  // B_y in T; NaN: the field that bends the reference, p0/(q R)
  double electric_field = 0.0;  // radial E0, V/m
  double radial_field = 0.0;  // extra uniform B_x over this element, T (a field error)
  StepperSettings stepper{3, 2};

  static const std::vector<Param<SectorDipole>>& params() {
    using D = SectorDipole;
    static const std::vector<Param<D>> p = {
        {{"length", "m", "arc length", ParamSpec::Real, 0.0, 0.0, 1e6, true, true},
         [](const D& e) { return e.length; }, [](D& e, double v) { e.length = v; }},
        {{"radius", "m", "design radius", ParamSpec::Real, 0.0, 0.0, 1e9, true, true},
         [](const D& e) { return e.radius; }, [](D& e, double v) { e.radius = v; }},
        {reverses({"field", "T", "B_y (default: the field that bends the reference, p0/(q R))", ParamSpec::Real, std::nan("")}),
         [](const D& e) { return e.field; }, [](D& e, double v) { e.field = v; }},
        {{"electric_field", "V/m", "superposed radial E0 (cylindrical potential)"},
         [](const D& e) { return e.electric_field; }, [](D& e, double v) { e.electric_field = v; }},
        {field_error({"radial_field", "T", "extra uniform radial field B_x over this element (a field error; adds to the ring's)"}),
         [](const D& e) { return e.radial_field; }, [](D& e, double v) { e.radial_field = v; }},
        {{"steps", "1", "integrator steps", ParamSpec::Integer, 2, 1, 100000},
         [](const D& e) { return double(e.stepper.steps); }, [](D& e, double v) { e.stepper.steps = int(v); }},
        {{"stages", "1", "Gauss-Legendre stages (1, 2, 3: order 2, 4, 6)", ParamSpec::Integer, 3, 1, 3},
         [](const D& e) { return double(e.stepper.stages); }, [](D& e, double v) { e.stepper.stages = int(v); }},
    };
    return p;
  }
  // For a beam going round the other way the magnetic field changes sign (the electric
  // one does not): its row is marked reverses() (counter_rotating_element).
  void resolve_defaults(const Reference& ref) {
    if (std::isnan(field)) field = ref.rigidity() / radius;
  }
  struct Cache {
    BendField field;
    NewtonCache newton;
  };
  void prepare(const PrepareContext& c, Cache& k) const {
    const double B = std::isnan(field) ? c.reference.rigidity() / radius : field;
    k.field = make_bend_field(c, length, radius, electric_field, 1.0, B, 0.0);
    if (radial_field != 0.0) k.field.ubx += radial_field * c.to_norm;
    with_bend_kind(k.field, [&](const auto& f) {
      update_newton(k.newton, f, c.kin, 0.5 * length, length / stepper.steps, stepper.stages);
    });
  }
};

template <class V>
inline mask_t<V> push(const Prepared<SectorDipole>& pd, const TrackContext& c, ParticleStateT<V>& p,
                      mask_t<V> active) {
  const SectorDipole& d = pd.e;
  const BendField& f = pd.c.field;
  const bool has_e = f.kind != BendField::None;
  if (has_e && c.spin) hard_edge_spin_kick(f, c.kin, p, true);
  active = with_bend_kind(f, [&](const auto& bf) {
    return integrate(bf, c.kin, 0.0, d.length, d.stepper.stages, d.stepper.steps, p, c.spin, &pd.c.newton, active);
  });
  if (has_e && c.spin) hard_edge_spin_kick(f, c.kin, p, false);
  return active;
}
}  // namespace sextant
