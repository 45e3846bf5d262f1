#pragma once
#include <cmath>
#include <string>
#include <vector>

#include "sextant/core/constants.hpp"
#include "sextant/elements/params.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/fields/bend_field.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
enum class EdgeModel { Hard, Soft };

/// Field constants of a sector bend (deflector or magnetic dipole), shared by both.
BendField make_bend_field(const PrepareContext& c, double length, double radius, double electric_field,
                          double field_index, double magnetic_field, double fringe);

/// Electrostatic sector deflector, exact potential, curved frame (docs/theory.md).
/// field: E0 on the design orbit in V/m, pointing to the centre for E0 > 0; NaN (the
/// default) means "the field that bends the reference": E0 = p0 v0/(q R).
/// field_index: n in E_r = -E0 (R/r)^n on the mid-plane (1 cylindrical, 2 spherical).
/// edge: Hard (default): the zero-length limit of a fringe field. In the canonical
/// variables used here (total energy as ptau) a hard edge leaves x, px, y, py, tau, ptau
/// unchanged, while the kinetic energy steps by -q phi(x, y); its longitudinal field
/// turns the spin by longitudinal_field_spin_kick(). Soft: a sin^2 ramp of the potential
/// over `fringe_length` centred on each hard-edge position (half in the straight
/// outside, half in the bend), so the field integral equals the hard edge's; the element
/// then occupies length + fringe_length of the ring (total_length()), integrated with
/// `fringe_steps` steps per half ramp.
struct Deflector {
  static constexpr const char* kind = "deflector";
  // The TFS KEYWORD: not one of MAD-X's, which has no electrostatic bend.
  static constexpr const char* madx_keyword = "DEFLECTOR";
  static constexpr const char* doc = "electrostatic sector deflector (exact potential, curved frame)";
  std::string name;
  double length = 0.0;  // arc length on the design orbit, m
  double radius = 0.0;  // design radius R, m
  double field = std::nan("");
  double field_index = 1.0;
  EdgeModel edge = EdgeModel::Hard;
  double fringe_length = 0.0;
  int fringe_steps = 16;
  double dx = 0.0;    // misalignment: radial offset of the electrodes, m
  double tilt = 0.0;  // misalignment: roll of the electrodes about s, rad (gives E_y)
  double radial_field = 0.0;  // extra uniform B_x over this element, T (a field error)
  StepperSettings stepper{3, 1};
  double total_length() const { return edge == EdgeModel::Soft ? length + fringe_length : length; }

  static const std::vector<Param<Deflector>>& params() {
    using D = Deflector;
    static const std::vector<Param<D>> p = {
        {{"length", "m", "arc length on the design orbit", ParamSpec::Real, 0.0, 0.0, 1e6, true, true},
         [](const D& e) { return e.length; }, [](D& e, double v) { e.length = v; }},
        {{"radius", "m", "design radius R", ParamSpec::Real, 0.0, 0.0, 1e9, true, true},
         [](const D& e) { return e.radius; }, [](D& e, double v) { e.radius = v; }},
        {{"field", "V/m", "E0 on the design orbit, towards the centre for E0 > 0 (default: the field that bends the "
                          "reference, p0 v0/(q R))",
          ParamSpec::Real, std::nan("")},
         [](const D& e) { return e.field; }, [](D& e, double v) { e.field = v; }},
        {{"field_index", "1", "n in E_r = -E0 (R/r)^n: 1 cylindrical, 2 spherical", ParamSpec::Real, 1.0, -10, 10},
         [](const D& e) { return e.field_index; }, [](D& e, double v) { e.field_index = v; }},
        {{"edge", "", "edge model: hard (zero-length fringe limit) or soft (sin^2 ramps of fringe_length)",
          ParamSpec::Choice, 0, 0, 1, false, false, {"hard", "soft"}},
         [](const D& e) { return e.edge == EdgeModel::Soft ? 1.0 : 0.0; },
         [](D& e, double v) { e.edge = v != 0.0 ? EdgeModel::Soft : EdgeModel::Hard; }},
        {{"fringe_length", "m", "length of each soft-edge ramp (edge = soft)", ParamSpec::Real, 0.0, 0.0, 1e3},
         [](const D& e) { return e.fringe_length; }, [](D& e, double v) { e.fringe_length = v; }},
        {{"fringe_steps", "1", "integrator steps per half ramp (edge = soft)", ParamSpec::Integer, 16, 1, 100000},
         [](const D& e) { return double(e.fringe_steps); }, [](D& e, double v) { e.fringe_steps = int(v); }},
        {alignment({"dx", "m", "misalignment: radial offset of the electrodes (their field pattern moved by dx)", ParamSpec::Real,
          0.0, -1.0, 1.0}),
         [](const D& e) { return e.dx; }, [](D& e, double v) { e.dx = v; }},
        {reverses(alignment({"tilt", "rad", "misalignment: roll of the electrodes about s (right-handed): E_y = E_x sin(tilt) on the "
                         "orbit",
          ParamSpec::Real, 0.0, -3.2, 3.2})),
         [](const D& e) { return e.tilt; }, [](D& e, double v) { e.tilt = v; }},
        {field_error({"radial_field", "T", "extra uniform radial field B_x over this element (a field error; adds to the ring's)"}),
         [](const D& e) { return e.radial_field; }, [](D& e, double v) { e.radial_field = v; }},
        {{"steps", "1", "integrator steps over the body", ParamSpec::Integer, 1, 1, 100000},
         [](const D& e) { return double(e.stepper.steps); }, [](D& e, double v) { e.stepper.steps = int(v); }},
        {{"stages", "1", "Gauss-Legendre stages (1, 2, 3: order 2, 4, 6)", ParamSpec::Integer, 3, 1, 3},
         [](const D& e) { return double(e.stepper.stages); }, [](D& e, double v) { e.stepper.stages = int(v); }},
    };
    return p;
  }
  /// Cross-parameter conditions the table's ranges cannot say ("" if none is broken).
  std::string problem() const {
    if (edge == EdgeModel::Soft && !(fringe_length > 0.0 && fringe_length < length))
      return "a soft edge needs 0 < fringe_length < length";
    return "";
  }
  // The rows marked reverses() are the parameters that change sign for a beam going round the other way (Ring's
  // counter_rotating): the electric field is the same, the tilt is seen mirrored.
  struct Cache {
    BendField field;
    NewtonCache newton;  // for the body steps
  };
  void prepare(const PrepareContext& c, Cache& k) const {
    const double E0 = std::isnan(field) ? c.reference.electric_rigidity() / radius : field;
    k.field = make_bend_field(c, total_length(), radius, E0, field_index, 0.0,
                              edge == EdgeModel::Soft ? fringe_length : 0.0);
    if (radial_field != 0.0) k.field.ubx += radial_field * c.to_norm;
    if (dx != 0.0 || tilt != 0.0) {
      k.field.moved = true;
      k.field.dx = dx;
      k.field.tilt_c = std::cos(tilt);
      k.field.tilt_s = std::sin(tilt);
    }
    const double body = edge == EdgeModel::Soft ? length - fringe_length : length;
    with_bend_kind(k.field, [&](const auto& f) {
      update_newton(k.newton, f, c.kin, 0.5 * length, body / stepper.steps, stepper.stages);
    });
  }
};

inline BendField make_bend_field(const PrepareContext& c, double length, double radius, double electric_field,
                                 double field_index, double magnetic_field, double fringe) {
  BendField f;
  f.h = 1.0 / radius;
  f.frame_h = f.h;
  f.radius = radius;
  f.length = length;
  f.fringe = fringe;
  f.ubx = c.bx;
  f.uby = c.by;
  const double pc = c.reference.p0_MeV * 1e6;  // p0 c in eV
  const double q = c.reference.species.charge;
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

template <class V>
inline mask_t<V> push(const Prepared<Deflector>& pd, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  const Deflector& d = pd.e;
  const BendField& f = pd.c.field;
  if (d.edge == EdgeModel::Hard) {
    if (c.spin) hard_edge_spin_kick(f, c.kin, p, true);
    active = with_bend_kind(f, [&](const auto& bf) {
      return integrate(bf, c.kin, 0.0, d.length, d.stepper.stages, d.stepper.steps, p, c.spin, &pd.c.newton, active);
    });
    if (c.spin) hard_edge_spin_kick(f, c.kin, p, false);
    return active;
  }
  const double l = f.fringe, half = 0.5 * l, L = d.length;
  BendField straight = f;
  straight.frame_h = 0.0;
  const int st = d.stepper.stages;
  return with_bend_kind(f, [&](const auto& bf) {
    using B = std::decay_t<decltype(bf)>;
    const B sf{straight};
    active = integrate(sf, c.kin, 0.0, half, st, d.fringe_steps, p, c.spin, nullptr, active);
    active = integrate(bf, c.kin, half, l, st, d.fringe_steps, p, c.spin, nullptr, active);
    active = integrate(bf, c.kin, l, L, st, d.stepper.steps, p, c.spin, &pd.c.newton, active);
    active = integrate(bf, c.kin, L, L + half, st, d.fringe_steps, p, c.spin, nullptr, active);
    return integrate(sf, c.kin, L + half, L + l, st, d.fringe_steps, p, c.spin, nullptr, active);
  });
}
}  // namespace sextant
