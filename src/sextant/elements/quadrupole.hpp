#pragma once
#include <cmath>
#include <string>
#include <vector>

#include "sextant/elements/params.hpp"
#include "sextant/elements/track_context.hpp"
#include "sextant/fields/multipole_field.hpp"
#include "sextant/integrators/gauss_legendre.hpp"

namespace sextant {
/// Magnet family of a quadrupole (and its sextupole): the family knobs
/// (quadrupole.gradient, sextupole.strength, sextupole.qf, sextupole.qd) bind the
/// quadrupoles by this attribute, +value at F and -value at D. None: bound by no knob.
enum class Family { None = 0, F = 1, D = 2 };

/// Thick magnetic quadrupole with an optional overlapping sextupole field (the paper's
/// sextupoles sit inside the quads), exact kinematics:
///   B_x = g y - 2 k_s x y,   B_y = g x - k_s (x^2 - y^2).
struct Quadrupole {
  static constexpr const char* kind = "quadrupole";
  static constexpr const char* madx_keyword = "QUADRUPOLE";
  static constexpr const char* doc = "thick quadrupole with an overlapping sextupole (exact kinematics)";
  std::string name;
  double length = 0.0;     // m (> 0)
  double gradient = 0.0;   // g in T/m; g > 0 focuses a positive particle horizontally
  double sextupole = 0.0;  // k_s in T/m^2 (the paper's definition of k_s)
  Family family = Family::None;
  double dx = 0.0, dy = 0.0;  // misalignment: the magnet's centre, m
  double roll = 0.0;          // misalignment: rotation about s, rad (right-handed)
  double radial_field = 0.0;  // extra uniform B_x over this element, T (a field error)
  StepperSettings stepper{3, 1};
  bool misaligned() const { return dx != 0.0 || dy != 0.0 || roll != 0.0; }

  static const std::vector<Param<Quadrupole>>& params() {
    using Q = Quadrupole;
    static const std::vector<Param<Q>> p = {
        {{"length", "m", "length", ParamSpec::Real, 0.0, 0.0, 1e6, true, true}, [](const Q& e) { return e.length; },
         [](Q& e, double v) { e.length = v; }},
        {reverses({"gradient", "T/m", "quadrupole gradient g (> 0 focuses horizontally)"}),
         [](const Q& e) { return e.gradient; }, [](Q& e, double v) { e.gradient = v; }},
        {reverses({"sextupole", "T/m^2", "sextupole strength k_s: B_y = -k_s (x^2 - y^2) on top of g x"}),
         [](const Q& e) { return e.sextupole; }, [](Q& e, double v) { e.sextupole = v; }},
        {{"family", "", "magnet family for the family knobs: +value at F, -value at D", ParamSpec::Choice, 0, 0, 2,
          false, false, {"none", "F", "D"}},
         [](const Q& e) { return double(static_cast<int>(e.family)); },
         [](Q& e, double v) { e.family = static_cast<Family>(int(v)); }},
        {alignment({"dx", "m", "misalignment: horizontal offset of the magnet's centre", ParamSpec::Real, 0.0, -1.0, 1.0}),
         [](const Q& e) { return e.dx; }, [](Q& e, double v) { e.dx = v; }},
        {reverses(alignment({"dy", "m", "misalignment: vertical offset of the magnet's centre", ParamSpec::Real, 0.0, -1.0, 1.0})),
         [](const Q& e) { return e.dy; }, [](Q& e, double v) { e.dy = v; }},
        {reverses(alignment({"roll", "rad", "misalignment: rotation about s (right-handed, from +x towards +y)", ParamSpec::Real, 0.0,
          -3.2, 3.2})),
         [](const Q& e) { return e.roll; }, [](Q& e, double v) { e.roll = v; }},
        {field_error({"radial_field", "T", "extra uniform radial field B_x over this element (a field error; adds to the ring's)"}),
         [](const Q& e) { return e.radial_field; }, [](Q& e, double v) { e.radial_field = v; }},
        {{"steps", "1", "integrator steps", ParamSpec::Integer, 1, 1, 100000},
         [](const Q& e) { return double(e.stepper.steps); }, [](Q& e, double v) { e.stepper.steps = int(v); }},
        {{"stages", "1", "Gauss-Legendre stages (1, 2, 3: order 2, 4, 6)", ParamSpec::Integer, 3, 1, 3},
         [](const Q& e) { return double(e.stepper.stages); }, [](Q& e, double v) { e.stepper.stages = int(v); }},
    };
    return p;
  }
  // The rows marked reverses() are the parameters that change sign for a beam going round the other way (Ring's
  // counter_rotating, a rotation by pi about the radial axis: y -> -y, s -> -s): the
  // magnetic strengths (the force on the reversed velocity), the vertical offset and
  // the roll.
  struct Cache {
    double kq = 0.0, ks = 0.0;  // normalised strengths q g/p0 (1/m^2), q k_s/p0 (1/m^3)
    UniformField uniform;
    NewtonCache newton;
    MisalignedQuadSextField moved{};  // the field as placed (used when misaligned())
  };
  void prepare(const PrepareContext& c, Cache& k) const {
    k.kq = gradient * c.to_norm;
    k.ks = sextupole * c.to_norm;
    k.uniform = {c.bx, c.by};
    if (radial_field != 0.0) k.uniform.bx += radial_field * c.to_norm;
    if (misaligned()) {
      k.moved = {k.kq, k.ks, k.uniform, dx, dy, std::cos(roll), std::sin(roll)};
      update_newton(k.newton, k.moved, c.kin, 0.5 * length, length / stepper.steps, stepper.stages);
    } else {
      update_newton(k.newton, QuadSextField{k.kq, k.ks, k.uniform}, c.kin, 0.5 * length, length / stepper.steps,
                    stepper.stages);
    }
  }
};

template <class V>
inline mask_t<V> push(const Prepared<Quadrupole>& q, const TrackContext& c, ParticleStateT<V>& p, mask_t<V> active) {
  if (q.e.misaligned())
    return integrate(q.c.moved, c.kin, 0.0, q.e.length, q.e.stepper.stages, q.e.stepper.steps, p, c.spin,
                     &q.c.newton, active);
  return integrate(QuadSextField{q.c.kq, q.c.ks, q.c.uniform}, c.kin, 0.0, q.e.length, q.e.stepper.stages,
                   q.e.stepper.steps, p, c.spin, &q.c.newton, active);
}
}  // namespace sextant
