// Knobs as data (bindings to element parameters, families as an explicit attribute)
// and elements that own their parameters (one table per type).
#include <gtest/gtest.h>

#include "tmp_file.hpp"

#include <cmath>
#include <cstring>
#include <fstream>

#include "sextant/app/runner.hpp"
#include "sextant/control/control_system.hpp"
#include "sextant/core/serialize.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/lattice/ring.hpp"

using namespace sextant;

namespace {
using test_helpers::write_tmp;
// The paper's cell as a ring file with sextupoles in it (k_s = 0.002 T/m^2, +at QF, -at QD).
std::string sextupole_ring(double qf2 = 0.002) {
  return write_tmp("sext_ring.yaml",
                   "elements:\n"
                   "  D:  {type: deflector, length: 6.85, radius: 52.33014528}\n"
                   "  O:  {type: drift, length: 3.625}\n"
                   "  QF: {type: quadrupole, length: 0.4, gradient: 0.05, sextupole: 0.002, family: F}\n"
                   "  QF2: {type: quadrupole, length: 0.4, gradient: 0.05, sextupole: " +
                       std::to_string(qf2) +
                       ", family: F}\n"
                       "  QD: {type: quadrupole, length: 0.4, gradient: -0.05, sextupole: -0.002, family: D}\n"
                       "sequence:\n"
                       "  - {sequence: [D, O, QF2, O, D, O, QD, O]}\n"
                       "  - {repeat: 23, sequence: [D, O, QF, O, D, O, QD, O]}\n");
}
std::vector<double> sextupoles(const Ring& r) {
  std::vector<double> v;
  for (const auto& e : r.elements)
    if (const auto* q = std::get_if<Quadrupole>(&e)) v.push_back(q->sextupole);
  return v;
}
}  // namespace

TEST(Knobs, ARingFileKeepsItsSextupolesWithThePidOn) {
  // The family knob starts from what the elements hold, so the control system (which
  // sets its knob to the actuator's initial value) changes nothing before it acts.
  const std::string ring_file = sextupole_ring();
  const Scenario sc = load_scenario(write_tmp("sext_sc.yaml", "ring:\n  preset: file\n  lattice_file: " + ring_file +
                                                                  "\ncontrol:\n  pid:\n    enabled: true\n"),
                                    {});
  Ring ring = build_ring(sc);
  const std::vector<double> before = sextupoles(ring);
  ASSERT_EQ(before.size(), 48u);
  EXPECT_DOUBLE_EQ(before[0], 0.002);
  EXPECT_DOUBLE_EQ(before[1], -0.002);
  EXPECT_DOUBLE_EQ(ring.knob("sextupole.strength"), 0.002);
  EXPECT_DOUBLE_EQ(ring.knob("quadrupole.gradient"), 0.05);
  auto control = build_control(sc, ring);
  EXPECT_TRUE(control->active());
  EXPECT_EQ(sextupoles(ring), before);
  EXPECT_DOUBLE_EQ(control->applied(0), 0.002);
}

TEST(Knobs, AKnobOverDifferingParametersRefusesToWipeThem) {
  const std::string ring_file = sextupole_ring(0.003);
  const Scenario sc =
      load_scenario(write_tmp("sext_sc2.yaml", "ring:\n  preset: file\n  lattice_file: " + ring_file + "\n"), {});
  Ring ring = build_ring(sc);
  EXPECT_FALSE(ring.knob_info("sextupole.strength").consistent);
  EXPECT_THROW(ring.set_knob("sextupole.strength", 0.001), InputError);
  EXPECT_THROW(build_control(sc, ring), InputError);  // the PID would set it every period
  EXPECT_DOUBLE_EQ(sextupoles(ring)[0], 0.003);       // nothing was changed
}

TEST(Knobs, FamiliesAreAnAttributeNotANameAndKnobsAreData) {
  Ring ring = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  // Renaming every element changes nothing: the knobs bind by index and family.
  for (auto& e : ring.elements) std::visit([](auto& x) { x.name = "X"; }, e);
  ring.set_knob("sextupole.qd", 0.004);
  for (const auto& e : ring.elements)
    if (const auto* q = std::get_if<Quadrupole>(&e)) {
      EXPECT_DOUBLE_EQ(q->sextupole, q->family == Family::D ? -0.004 : 0.0);
    }
  const Knob& k = ring.knob_info("sextupole.strength");
  EXPECT_EQ(k.unit, "T/m^2");
  EXPECT_EQ(k.bindings.size(), 49u);  // 48 quadrupoles, the first split around the RF cavity
  for (const auto& b : k.bindings) EXPECT_EQ(b.param, "sextupole");
}

TEST(Knobs, SettingAKnobPreparesOnlyWhatItBinds) {
  Ring ring = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  const std::size_t n = ring.elements.size();
  uint64_t c0 = ring.element_prepares();
  ring.set_knob("sextupole.qf", 0.001);
  EXPECT_EQ(ring.element_prepares() - c0, 25u);  // 24 QF + the second half of QF0
  c0 = ring.element_prepares();
  ring.set_knob("sextupole.strength", 0.001);
  EXPECT_EQ(ring.element_prepares() - c0, 49u);
  c0 = ring.element_prepares();
  ring.set_knob("imperfections.vertical_field", 1e-12);  // a field every element adds
  EXPECT_EQ(ring.element_prepares() - c0, n);
  EXPECT_TRUE(ring.stale(0, n).empty());
  // Each knob counts the prepares it made (map mode tells them from other changes).
  EXPECT_EQ(ring.knob_prepares("sextupole.qf"), 25u);
  EXPECT_EQ(ring.knob_prepares("sextupole.strength"), 49u);
  EXPECT_EQ(ring.knob_prepares("imperfections.vertical_field"), n);
  EXPECT_EQ(ring.knob_prepares("quadrupole.gradient"), 0u);
  c0 = ring.element_prepares();
  ring.prepare();
  EXPECT_EQ(ring.element_prepares() - c0, n);
  EXPECT_EQ(ring.knob_prepares("sextupole.strength"), 49u);  // not a knob's doing
}

TEST(Elements, TheTableValidatesEveryParameter) {
  Element q = make_element("quadrupole", "Q");
  EXPECT_THROW(set_param(q, "length", -1.0), InputError);
  EXPECT_THROW(set_param(q, "steps", 0.5), InputError);  // an integer, never truncated
  EXPECT_THROW(set_param(q, "steps", 0.0), InputError);
  EXPECT_THROW(set_param(q, "family", 3.0), InputError);
  EXPECT_THROW(set_param(q, "no_such", 1.0), InputError);
  set_param(q, "steps", 4.0);
  EXPECT_EQ(std::get<Quadrupole>(q).stepper.steps, 4);
  EXPECT_THROW(make_element("wiggler", "W"), InputError);
  // Every kind has a table and can be made by name.
  for (const auto& kind : element_kinds()) {
    const Element e = make_element(kind, "E");
    EXPECT_EQ(element_kind(e), kind);
    for (const auto& p : element_params(e)) {
      EXPECT_FALSE(p.name.empty());
      EXPECT_FALSE(p.doc.empty()) << kind << "." << p.name;
    }
  }
}

TEST(Elements, AnElementThatCannotBeTrackedIsRefusedAtPrepare) {
  Ring ring;
  ring.reference = Reference::magic(Species::proton());
  Deflector d;
  d.name = "D";
  d.length = 1.0;
  d.radius = -5.0;  // set directly, not through the table
  ring.elements.push_back(d);
  EXPECT_THROW(ring.prepare(), InputError);
}

TEST(Elements, CheckpointsCarryEveryParameterOfTheTable) {
  Ring a = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  a.set_knob("sextupole.strength", -0.0016);
  a.set_knob("rf.frequency_offset", 1e-9);
  Writer w;
  a.save_state(w);
  Ring b = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  Reader r(w.data());
  b.load_state(r);
  EXPECT_TRUE(r.done());
  EXPECT_EQ(sextupoles(a), sextupoles(b));
  EXPECT_DOUBLE_EQ(b.knob("sextupole.strength"), -0.0016);
  EXPECT_DOUBLE_EQ(std::get<RFCavity>(b.elements[4]).frequency_offset, 1e-9);
  EXPECT_TRUE(b.stale(0, b.elements.size()).empty());
}

TEST(Knobs, QuadrupolesWithoutAFamilyJoinNoFamilyKnobAndTheErrorSaysSo) {
  const std::string ring = write_tmp("nofam_ring.yaml",
                                     "elements:\n"
                                     "  D:  {type: deflector, length: 6.85, radius: 52.33014528}\n"
                                     "  O:  {type: drift, length: 3.625}\n"
                                     "  QF: {type: quadrupole, length: 0.4, gradient: 0.05}\n"
                                     "  QD: {type: quadrupole, length: 0.4, gradient: -0.05}\n"
                                     "sequence:\n"
                                     "  - {repeat: 24, sequence: [D, O, QF, O, D, O, QD, O]}\n");
  const Scenario sc = load_scenario(write_tmp("nofam_sc.yaml", "ring:\n  preset: file\n  lattice_file: " + ring + "\n"), {});
  Ring r = build_ring(sc);
  EXPECT_FALSE(r.has_knob("sextupole.strength"));
  try {
    build_control(sc, r);
    FAIL() << "the PID on sextupole.strength needs the family knob";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("family: F or D"), std::string::npos) << e.what();
  }
  // With the loop off the ring runs: no family, nothing sets a sextupole.
  const Scenario off = load_scenario(write_tmp("nofam_off.yaml", "ring:\n  preset: file\n  lattice_file: " + ring +
                                                                      "\ncontrol:\n  pid:\n    enabled: false\n"),
                                     {"tracking.duration=0.0002", "beam.particles=2"});
  RunOptions o;
  o.record = false;
  const RunOutcome r0 = run_scenario(off, o);
  EXPECT_TRUE(r0.control->families().empty());
  EXPECT_EQ(r0.result.particles.size(), 2u);
  EXPECT_TRUE(std::isfinite(r0.result.spin_rate_mean));
}

// Ring::parameters is the one layout of the ring's parameters (what a RingMap compares to
// know it was built from the ring as it is): parameter_index finds a knob's entry in it,
// and a change of any parameter, ring-level or element, changes the vector.
TEST(Knobs, TheRingsParametersAreOneVectorThatKnobsIndex) {
  Ring ring = make_hybrid696(Reference::magic(Species::proton()), Hybrid696Options{});
  const std::vector<double> p0 = ring.parameters();
  std::size_t total = Ring::kRingParameters;
  for (const Element& e : ring.elements) total += element_params(e).size();
  EXPECT_EQ(p0.size(), total);
  ring.set_knob("sextupole.strength", 0.00125);
  const std::vector<double> p1 = ring.parameters();
  std::size_t changed = 0;
  for (const KnobBinding& b : ring.knob_info("sextupole.strength").bindings) {
    const std::size_t at = ring.parameter_index(b.element, b.param);
    ASSERT_NE(at, std::string::npos) << b.param;
    EXPECT_NE(p0[at], p1[at]) << b.param;
    EXPECT_EQ(std::abs(p1[at]), 0.00125);
    ++changed;
  }
  std::size_t differ = 0;
  for (std::size_t i = 0; i < p0.size(); ++i)  // bitwise: an unset RF phase is NaN in both
    differ += std::memcmp(&p0[i], &p1[i], sizeof(double)) != 0;
  EXPECT_EQ(differ, changed);  // exactly the knob's entries
  EXPECT_EQ(ring.parameter_index(0, "no_such_parameter"), std::string::npos);
  ring.aperture = 0.05;
  EXPECT_NE(ring.parameters()[2], p1[2]);
  EXPECT_EQ(Ring::ring_parameter_index("radial_field"), 1u);
  EXPECT_THROW(Ring::ring_parameter_index("aperture"), InputError);
}

// ring.knobs sets any knob of the ring after the other keys (the two sextupole families
// here, which ring.sextupole.strength cannot set apart), and refuses what it cannot do:
// an unknown knob (naming the ring's), one given twice, a value that is not a number.
TEST(Knobs, TheScenarioSetsAnyKnobByName) {
  const Ring ring = build_ring(load_scenario(
      "", {"ring.sextupole.strength=0.004", "ring.knobs=sextupole.qf=0.002, sextupole.qd=-0.001,rf.voltage=2000"}));
  EXPECT_EQ(ring.knob("sextupole.qf"), 0.002);
  EXPECT_EQ(ring.knob("sextupole.qd"), -0.001);
  EXPECT_EQ(ring.knob("rf.voltage"), 2000.0);
  // The bound elements carry it: QF +k, QD -k (the family sign of sextupole.strength).
  for (const auto& e : ring.elements) {
    if (const auto* q = std::get_if<Quadrupole>(&e); q && q->family != Family::None) {
      EXPECT_EQ(q->sextupole, q->family == Family::F ? 0.002 : 0.001) << q->name;
    }
  }
  auto refused = [](const std::string& knobs, const std::string& says) {
    try {
      build_ring(load_scenario("", {"ring.knobs=" + knobs}));
      ADD_FAILURE() << knobs << " was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("ring.knobs"), std::string::npos) << e.what();
    }
  };
  refused("sextupole.qx=1", "knobs: imperfections.vertical_field");
  refused("sextupole.qf=1e-3,sextupole.qf=2e-3", "given twice");
  refused("sextupole.qf=abc", "not a finite number");
  refused("sextupole.qf", "not KNOB=VALUE");
}
