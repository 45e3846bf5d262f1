// Field errors and misalignments (docs/theory.md, "Field errors and misalignments") and
// the counter-rotating ring (docs/theory.md, "Two beams"): each against what its
// definition fixes exactly (a rigid motion of a field pattern, the Larmor rotation in a
// longitudinal field) and the reversal's bookkeeping.
#include <gtest/gtest.h>

#include <cmath>

#include "sextant/core/constants.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/lattice/ring.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/tracking/tracker.hpp"

using namespace sextant;

namespace {
Reference magic_proton() { return Reference::magic(Species::proton()); }

Ring one_element(const Element& e) {
  Ring ring;
  ring.reference = magic_proton();
  ring.elements.push_back(e);
  ring.prepare();
  return ring;
}

ParticleState off_axis() {
  ParticleState p;
  p.x = 2e-3;
  p.px = 1e-4;
  p.y = -1.5e-3;
  p.py = 2e-4;
  p.sx = 0.3;
  p.ss = std::sqrt(1 - 0.09);
  return p;
}

ParticleState through(const Element& e, ParticleState p) {
  const Ring ring = one_element(e);
  EXPECT_EQ(track_elements(ring, p, 0, 1, 0, {true, false}), -1);
  return p;
}

Quadrupole quad(double g, double ks) {
  Quadrupole q;
  q.name = std::string(1, 'Q');  // (a literal here trips GCC 12's -Wrestrict false positive)
  q.length = 0.4;
  q.gradient = g;
  q.sextupole = ks;
  q.stepper = {3, 4};
  return q;
}
}  // namespace

// A quadrupole rolled by pi/2 is the quadrupole of the opposite polarity: its field
// pattern g (y, x) turned by 90 degrees is -g (y, x). With a sextupole the turn by pi/3
// negates the sextupole part (a sextupole has threefold symmetry with alternating sign).
TEST(Misalignment, QuadrupoleRolledByHalfPiIsTheOtherPolarity) {
  Quadrupole rolled = quad(0.3, 0.0), flipped = quad(-0.3, 0.0);
  rolled.roll = constants::pi / 2;
  const ParticleState a = through(rolled, off_axis()), b = through(flipped, off_axis());
  for (auto m : {&ParticleState::x, &ParticleState::px, &ParticleState::y, &ParticleState::py, &ParticleState::sx,
                 &ParticleState::sy, &ParticleState::ss})
    EXPECT_NEAR(a.*m, b.*m, 1e-15);
  Quadrupole srolled = quad(0.0, 2.0), sflipped = quad(0.0, -2.0);
  srolled.roll = constants::pi / 3;
  const ParticleState c = through(srolled, off_axis()), d = through(sflipped, off_axis());
  for (auto m : {&ParticleState::x, &ParticleState::px, &ParticleState::y, &ParticleState::py, &ParticleState::sx,
                 &ParticleState::sy, &ParticleState::ss})
    EXPECT_NEAR(c.*m, d.*m, 1e-15);
}

// An offset is a rigid shift: a particle displaced with the magnet sees the ideal
// magnet (a straight element, so the shift commutes with the drift in between).
TEST(Misalignment, QuadrupoleOffsetIsARigidShift) {
  Quadrupole moved = quad(0.3, 1.5), ideal = quad(0.3, 1.5);
  moved.dx = 1e-3;
  moved.dy = -2e-3;
  ParticleState p = off_axis(), q = off_axis();
  q.x += 1e-3;
  q.y -= 2e-3;
  const ParticleState a = through(ideal, p), b = through(moved, q);
  EXPECT_NEAR(b.x - 1e-3, a.x, 1e-15);
  EXPECT_NEAR(b.y + 2e-3, a.y, 1e-15);
  EXPECT_NEAR(b.px, a.px, 1e-15);
  EXPECT_NEAR(b.py, a.py, 1e-15);
  EXPECT_NEAR(b.sx, a.sx, 1e-15);
  EXPECT_NEAR(b.sy, a.sy, 1e-15);
}

// The kick of an offset quadrupole on the design orbit: a thin-lens estimate
// Delta y' = k L dy (k = q g/p0, vertical defocusing for g > 0 ... with the sign of
// B_x = g (y - dy)), to the accuracy of the thin lens (k L^2 ~ 5e-3 here).
TEST(Misalignment, OffsetQuadrupoleKicksTheDesignOrbit) {
  Quadrupole q = quad(0.05, 0.0);
  q.dy = 1e-4;
  const ParticleState out = through(q, ParticleState{});
  const Reference ref = magic_proton();
  const double k = 0.05 / ref.rigidity();
  // py' = b_x = q B_x/p0 = k (y - dy) at y = 0: py = -k L dy.
  EXPECT_NEAR(out.py / (-k * q.length * q.dy), 1.0, 1e-2);
  EXPECT_NEAR(out.px, 0.0, 1e-18);
}

// A deflector's electrodes moved by dx: the field pattern shifted (checked on the field
// itself), and tilted: E_y = E_x sin(tilt) on the orbit.
TEST(Misalignment, DeflectorOffsetAndTiltMoveTheFieldPattern) {
  Deflector d;
  d.name = "D";
  d.length = 6.85;
  d.radius = 52.33;
  Deflector m = d;
  m.dx = 2e-3;
  m.tilt = 1e-3;
  const Ring ri = one_element(d), rm = one_element(m);
  const auto& fi = std::get<Prepared<Deflector>>(ri.prepared()[0]).c.field;
  const auto& fm = std::get<Prepared<Deflector>>(rm.prepared()[0]).c.field;
  FieldValue a, b;
  fi.eval(0.0, 0.0, 1.0, a);
  fm.eval(2e-3, 0.0, 1.0, b);  // on the moved electrodes' axis
  EXPECT_NEAR(b.u, a.u, 1e-18);
  EXPECT_NEAR(b.ex, a.ex * std::cos(1e-3), 1e-18);
  EXPECT_NEAR(b.ey, a.ex * std::sin(1e-3), 1e-18);
  // The design orbit in the moved pattern sits dx inside its axis: the potential there is
  // the ideal one's at -dx, phi(0) + E_x dx to first order (E = -grad phi), i.e. the
  // kinetic energy on the design orbit changes by q E0 dx (80 keV per cm at E0 = 8 MV/m).
  FieldValue c, t;
  Deflector o = d;
  o.dx = 2e-3;
  const Ring ro = one_element(o);
  const auto& fo = std::get<Prepared<Deflector>>(ro.prepared()[0]).c.field;
  fo.eval(0.0, 0.0, 1.0, c);
  fi.eval(-2e-3, 0.0, 1.0, t);
  EXPECT_EQ(c.u, t.u);
  EXPECT_NEAR((c.u - a.u) / (a.ex * 2e-3), 1.0, 2e-3 / 52.33 * 2);
}

// A longitudinal field in a drift: the transverse momentum turns by b_s L / P_s
// (Larmor), the spin about s by (1 + G) times as much, in the same sense
// (Thomas-BMT for B along beta: Omega = -(q/m)(1 + G) B/gamma).
TEST(FieldError, LongitudinalFieldTurnsMomentumAndSpinLarmor) {
  Drift d;
  d.name = "S";
  d.length = 2.0;
  d.longitudinal_field = 0.05;  // T
  d.stepper = {3, 50};
  ParticleState p;
  p.px = 1e-4;
  p.sx = 1.0;
  p.ss = 0.0;
  const ParticleState out = through(d, p);
  const Reference ref = magic_proton();
  const double bs = 0.05 / ref.rigidity();
  const double ps = std::sqrt(1.0 - 1e-8);
  const double turn_p = std::atan2(out.py, out.px), turn_s = std::atan2(out.sy, out.sx);
  EXPECT_NEAR(turn_p, -bs * d.length / ps, 1e-9);
  EXPECT_NEAR(turn_s / turn_p, 1.0 + ref.species.anomaly, 1e-6);
  EXPECT_NEAR(std::hypot(out.px, out.py), 1e-4, 1e-15);
}

// The counter-rotating ring: the elements in reverse order with the magnetic strengths,
// vertical offsets and rolls negated, the knobs mirrored (one value, one magnet setting
// for both), and the reversal of the reversal is the ring itself.
TEST(CounterRotating, ReversesSignsAndKnobs) {
  Hybrid696Options o;
  o.sextupole = 0.01;
  Ring ring = make_hybrid696(magic_proton(), o);
  ring.set_knob("imperfections.vertical_field", 2e-12);
  ring.set_knob("imperfections.radial_field", 3e-12);
  auto& q3 = std::get<Quadrupole>(ring.elements[9]);
  q3.dy = 1e-5;
  q3.dx = 2e-5;
  q3.roll = 1e-4;
  std::get<Deflector>(ring.elements[1]).tilt = 1e-6;
  ring.prepare();
  const Ring ccw = ring.counter_rotating();
  const std::size_t n = ring.elements.size();
  ASSERT_EQ(ccw.elements.size(), n);
  EXPECT_EQ(ccw.vertical_field, -2e-12);
  EXPECT_EQ(ccw.radial_field, 3e-12);
  const auto& c3 = std::get<Quadrupole>(ccw.elements[n - 1 - 9]);
  EXPECT_EQ(c3.name, q3.name);
  EXPECT_EQ(c3.gradient, -q3.gradient);
  EXPECT_EQ(c3.sextupole, -q3.sextupole);
  EXPECT_EQ(c3.dy, -1e-5);
  EXPECT_EQ(c3.dx, 2e-5);
  EXPECT_EQ(c3.roll, -1e-4);
  EXPECT_EQ(std::get<Deflector>(ccw.elements[n - 2]).tilt, -1e-6);
  EXPECT_EQ(ccw.knob("sextupole.strength"), ring.knob("sextupole.strength"));
  // One knob set: a knob set on either ring sets the other's mirrored magnets.
  Ring cw = ring;
  Ring follower = ring.counter_rotating();
  cw.share_knobs(follower);
  cw.set_knob("sextupole.strength", 0.02);
  EXPECT_EQ(follower.knob("sextupole.strength"), 0.02);
  EXPECT_EQ(std::get<Quadrupole>(follower.elements[n - 1 - 9]).sextupole,
            -std::get<Quadrupole>(cw.elements[9]).sextupole);
  EXPECT_EQ(follower.stale(0, n), "");
  follower.set_knob("sextupole.strength", 0.03);
  EXPECT_EQ(cw.knob("sextupole.strength"), 0.03);
  EXPECT_EQ(cw.stale(0, n), "");
  // A third ring joins the same set.
  Ring pilot = ring;
  cw.share_knobs(pilot);
  EXPECT_EQ(cw.knob_set_size(), 3u);
  follower.set_knob("sextupole.strength", 0.01);
  EXPECT_EQ(pilot.knob("sextupole.strength"), 0.01);
  // A copy is another magnet: not in the set; a ring destroyed leaves it.
  Ring copy = cw;
  copy.set_knob("sextupole.strength", 0.5);
  EXPECT_EQ(follower.knob("sextupole.strength"), 0.01);
  EXPECT_EQ(copy.knob_set_size(), 1u);
  {
    Ring gone = ring;
    cw.share_knobs(gone);
    EXPECT_EQ(cw.knob_set_size(), 4u);
  }
  EXPECT_EQ(cw.knob_set_size(), 3u);
  cw.set_knob("sextupole.strength", 0.02);  // (no dangling ring in the set)
  EXPECT_EQ(pilot.knob("sextupole.strength"), 0.02);
  // Twice reversed: every parameter as it was.
  const Ring back = ccw.counter_rotating();
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<double> a, b;
    param_values(ring.elements[i], a);
    param_values(back.elements[i], b);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t k = 0; k < a.size(); ++k)  // (NaN: an automatic default, on both)
      EXPECT_TRUE(a[k] == b[k] || (std::isnan(a[k]) && std::isnan(b[k]))) << element_name(ring.elements[i]) << " " << k;
  }
}

// The ccw ring's closed orbit in a uniform radial field is displaced the other way in
// the lab (its own y points down, the radial field keeps its sign there, the magnetic
// force on the reversed velocity is reversed): y0(ccw, own frame) > 0 means down.
TEST(CounterRotating, RadialFieldSplitsTheClosedOrbits) {
  Ring ring = make_hybrid696(magic_proton(), Hybrid696Options{});
  ring.set_knob("imperfections.radial_field", 1e-9);
  const Ring ccw = ring.counter_rotating();
  const double ycw = closed_orbit(ring, 0.0)[2], yccw_lab = -closed_orbit(ccw, 0.0)[2];
  EXPECT_GT(ycw, 1e-6);
  EXPECT_LT(yccw_lab, -1e-6);
  // The two lattices are the same cells shifted by half a cell: the orbits agree in size
  // to a few per cent (the RF split of QF0 and the polarimeter's place break the symmetry).
  EXPECT_NEAR(-yccw_lab / ycw, 1.0, 0.05);
}

// Random misalignments: one draw per magnet name (the split QF0 is one magnet), the
// same magnets for one seed whatever the rms, another set for another seed.
TEST(Misalignment, RandomErrorsPerMagnet) {
  auto ring_with = [](const std::string& seed, const std::string& rms) {
    Scenario sc = load_scenario("", {"ring.errors.seed=" + seed, "ring.errors.quadrupole.dy_rms=" + rms});
    return build_ring(sc);
  };
  const Ring a = ring_with("3", "1e-5"), b = ring_with("3", "2e-5"), c = ring_with("4", "1e-5");
  std::vector<double> qa;
  int halves = 0;
  for (std::size_t i = 0; i < a.elements.size(); ++i)
    if (const auto* q = std::get_if<Quadrupole>(&a.elements[i])) {
      const auto& qb = std::get<Quadrupole>(b.elements[i]);
      EXPECT_DOUBLE_EQ(qb.dy, 2.0 * q->dy);
      EXPECT_NE(std::get<Quadrupole>(c.elements[i]).dy, q->dy);
      if (q->name == "QF0") {
        qa.push_back(q->dy);
        ++halves;
      }
    }
  ASSERT_EQ(halves, 2);
  EXPECT_EQ(qa[0], qa[1]);
  // The rms over the 48 magnets is near the setting (a Gaussian sample of 48).
  double s2 = 0;
  int m = 0;
  for (const auto& e : a.elements)
    if (const auto* q = std::get_if<Quadrupole>(&e); q && q->name != "QF0") {
      s2 += q->dy * q->dy;
      ++m;
    }
  EXPECT_NEAR(std::sqrt(s2 / m) / 1e-5, 1.0, 0.35);
}

// Each group of random errors (quadrupole offsets and roll, deflector offset and tilt,
// field errors) draws from a stream of its own: a magnet's errors of one group are the
// same whichever other groups are on.
TEST(Misalignment, EachGroupOfRandomErrorsIsIndependentOfTheOthers) {
  auto ring_with = [](std::vector<std::string> sets) {
    sets.push_back("ring.errors.seed=7");
    return build_ring(load_scenario("", sets));
  };
  const Ring fields = ring_with({"ring.errors.radial_field.rms=1e-9", "ring.errors.drift.potential_rms=1"});
  const Ring quads = ring_with({"ring.errors.quadrupole.dx_rms=1e-5", "ring.errors.quadrupole.roll_rms=1e-5"});
  const Ring defls = ring_with({"ring.errors.deflector.tilt_rms=1e-6"});
  const Ring all = ring_with({"ring.errors.radial_field.rms=1e-9", "ring.errors.drift.potential_rms=1",
                              "ring.errors.quadrupole.dx_rms=1e-5", "ring.errors.quadrupole.roll_rms=1e-5",
                              "ring.errors.deflector.tilt_rms=1e-6"});
  ASSERT_EQ(all.elements.size(), fields.elements.size());
  int with_field = 0, quad_count = 0, defl_count = 0;
  for (std::size_t i = 0; i < all.elements.size(); ++i) {
    const Element& e = all.elements[i];
    for (const ParamSpec& p : element_params(e)) {
      const double v = get_param(e, p.name);
      if (p.name == "radial_field" || p.name == "potential") {
        EXPECT_EQ(v, get_param(fields.elements[i], p.name)) << element_name(e) << " " << p.name;
        with_field += v != 0.0;
      }
    }
    if (const auto* q = std::get_if<Quadrupole>(&e)) {
      EXPECT_EQ(q->dx, std::get<Quadrupole>(quads.elements[i]).dx) << q->name;
      EXPECT_EQ(q->roll, std::get<Quadrupole>(quads.elements[i]).roll) << q->name;
      quad_count += q->dx != 0.0;
    }
    if (const auto* d = std::get_if<Deflector>(&e)) {
      EXPECT_EQ(d->tilt, std::get<Deflector>(defls.elements[i]).tilt) << d->name;
      defl_count += d->tilt != 0.0;
    }
  }
  EXPECT_GT(with_field, 100);
  EXPECT_GT(quad_count, 40);
  EXPECT_GT(defl_count, 40);
}

// An error that takes a parameter out of its range is refused naming the key.
TEST(Misalignment, ARandomErrorOutOfRangeNamesItsKey) {
  try {
    build_ring(load_scenario("", {"ring.errors.quadrupole.dx_rms=50"}));
    FAIL() << "a 50 m rms offset was accepted";
  } catch (const InputError& x) {
    EXPECT_NE(std::string(x.what()).find("ring.errors.quadrupole.dx_rms"), std::string::npos) << x.what();
  }
}

// Per-element settings: a name, a prefix, an error for a name that matches nothing.
TEST(Misalignment, PerElementSettings) {
  Scenario sc = load_scenario("", {"ring.errors.elements=QF2.dy=1e-5, DEF*.tilt=2e-6"});
  const Ring r = build_ring(sc);
  int tilted = 0;
  for (const auto& e : r.elements) {
    if (const auto* q = std::get_if<Quadrupole>(&e)) {
      EXPECT_EQ(q->dy, q->name == "QF2" ? 1e-5 : 0.0);
    }
    if (const auto* d = std::get_if<Deflector>(&e)) tilted += d->tilt == 2e-6;
  }
  EXPECT_EQ(tilted, 48);
  EXPECT_THROW(build_ring(load_scenario("", {"ring.errors.elements=QX9.dy=1e-5"})), InputError);
  EXPECT_THROW(build_ring(load_scenario("", {"ring.errors.elements=QF2.nope=1"})), InputError);
  // A parameter set twice (by the same name, or by a prefix and a name) is refused, naming both.
  for (const char* twice : {"ring.errors.elements=QF2.dy=1e-4,QF2.dy=0", "ring.errors.elements=QF*.dy=1e-5, QF2.dy=0"}) {
    try {
      build_ring(load_scenario("", {twice}));
      FAIL() << twice << " was accepted";
    } catch (const InputError& x) {
      EXPECT_NE(std::string(x.what()).find("already set"), std::string::npos) << x.what();
    }
  }
  EXPECT_NO_THROW(build_ring(load_scenario("", {"ring.errors.elements=QF2.dy=1e-4,QF2.dx=1e-4"})));
  EXPECT_THROW(build_ring(load_scenario("", {"ring.errors.elements=QF2.dy"})), InputError);
}

// A drift held at a potential V (an E_s pair at its ends): the beam crosses it at the speed
// of kinetic energy gamma0 m c^2 - q V, so tau (c times the delay behind the reference)
// grows by L (1/beta_in - 1/beta0) (the code's tau' = 1/beta0 - 1/beta); the canonical
// coordinates pass the edges unchanged, and the two edges' spin kicks, about the same
// axis (p_y, -p_x, 0) with opposite energy steps, cancel on a straight path.
TEST(FieldError, DriftAtAPotentialDelaysTheBeam) {
  const Reference ref = magic_proton();
  Drift d;
  d.name = "T";
  d.length = 3.0;
  d.potential = 1.0e4;  // V
  d.stepper = {3, 4};
  ParticleState p;
  const ParticleState out = through(d, p);
  const double mc2 = ref.species.mass_MeV * 1e6;
  const double g_in = ref.gamma0 - 1.0e4 / mc2;
  const double b_in = std::sqrt(1.0 - 1.0 / (g_in * g_in));
  EXPECT_NEAR(out.tau / (d.length * (1.0 / ref.beta0 - 1.0 / b_in)), 1.0, 1e-9);
  EXPECT_EQ(out.ptau, 0.0);
  ParticleState q;
  q.px = 1e-3;
  q.py = -5e-4;
  const ParticleState o2 = through(d, q);
  EXPECT_EQ(o2.px, q.px);
  EXPECT_EQ(o2.py, q.py);
  EXPECT_NEAR(o2.ss, 1.0, 1e-15);
  EXPECT_NEAR(o2.sx, 0.0, 1e-15);
  EXPECT_NEAR(o2.sy, 0.0, 1e-15);
}

// Random field errors: B_x on every element with a length, B_s and a potential on every
// drift, one draw per name, the rms as set, and no draw touches the misalignments.
TEST(FieldError, RandomFieldErrorsPerElement) {
  const Ring r = build_ring(load_scenario("", {"ring.errors.seed=5", "ring.errors.radial_field.rms=1e-9",
                                               "ring.errors.drift.longitudinal_field_rms=1e-6",
                                               "ring.errors.drift.potential_rms=10"}));
  double sx = 0, ss = 0, sv = 0;
  int nx = 0, nd = 0;
  double qf0 = std::nan("");
  for (const auto& e : r.elements) {
    if (element_length(e) == 0.0) continue;
    std::visit(
        [&](const auto& x) {
          if constexpr (requires { x.radial_field; }) {
            sx += x.radial_field * x.radial_field;
            ++nx;
          }
        },
        e);
    if (const auto* d = std::get_if<Drift>(&e)) {
      ss += d->longitudinal_field * d->longitudinal_field;
      sv += d->potential * d->potential;
      ++nd;
    }
    if (const auto* q = std::get_if<Quadrupole>(&e)) {
      EXPECT_EQ(q->dy, 0.0);
      if (q->name == "QF0") {
        if (std::isnan(qf0))
          qf0 = q->radial_field;
        else
          EXPECT_EQ(q->radial_field, qf0);  // the two halves of one magnet
      }
    }
  }
  EXPECT_EQ(nd, 96);
  EXPECT_NEAR(std::sqrt(sx / nx) / 1e-9, 1.0, 0.15);
  EXPECT_NEAR(std::sqrt(ss / nd) / 1e-6, 1.0, 0.2);
  EXPECT_NEAR(std::sqrt(sv / nd) / 10.0, 1.0, 0.2);
}
