#include <gtest/gtest.h>

#include "tmp_file.hpp"

#include <cstdio>
#include <fstream>
#include <string>

#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"
#include "sextant/core/species.hpp"
#include "sextant/setup/build.hpp"
#include "sextant/io/scenario.hpp"

using namespace sextant;

namespace {
using test_helpers::write_tmp;
std::string error_of(const std::string& path, const std::vector<std::string>& sets = {}) {
  try {
    Scenario sc = load_scenario(path, sets);
    build_ring(sc);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Scenario, DefaultsCoverTheContractKeys) {
  const Scenario sc = load_scenario("", {});
  for (const char* k : {"ring.preset",
                        "ring.quadrupole.gradient",
                        "ring.sextupole.strength",
                        "ring.rf.voltage",
                        "ring.rf.harmonic",
                        "ring.rf.frequency_offset",
                        "ring.rf.enabled",
                        "ring.imperfections.vertical_field",
                        "beam.particles",
                        "beam.momentum.sigma",
                        "beam.momentum.delta",
                        "beam.transverse.radius",
                        "beam.seed",
                        "tracking.duration",
                        "control.pid.enabled",
                        "control.pid.kp",
                        "control.pid.ki",
                        "control.pid.kd",
                        "control.pid.period",
                        "control.polarimeter.noise",
                        "beam.launch",
                        "output.checkpoint_interval"})
    EXPECT_NO_THROW(sc.str(k)) << k;
  EXPECT_EQ(sc.integer("beam.particles"), 74);
  EXPECT_DOUBLE_EQ(sc.real("ring.quadrupole.gradient"), 0.05);
}

TEST(Scenario, SetOverridesAndFileValuesApply) {
  const std::string p = write_tmp("ok.yaml", "ring:\n  quadrupole:\n    gradient: 0.06\nbeam:\n  particles: 3\n");
  const Scenario sc = load_scenario(p, {"beam.particles=5"});
  EXPECT_DOUBLE_EQ(sc.real("ring.quadrupole.gradient"), 0.06);
  EXPECT_EQ(sc.integer("beam.particles"), 5);
  EXPECT_EQ(sc.origin("ring.quadrupole.gradient"), p + ":3");
  // The resolved YAML reads back to the same scenario.
  const std::string back = write_tmp("back.yaml", sc.to_yaml(true));
  const Scenario sc2 = load_scenario(back, {});
  EXPECT_EQ(sc2.integer("beam.particles"), 5);
  EXPECT_DOUBLE_EQ(sc2.real("ring.quadrupole.gradient"), 0.06);
}

TEST(Scenario, MalformedYamlNamesFileAndLine) {
  const std::string p = write_tmp("bad.yaml", "ring:\n  quadrupole:\n    gradient: [0.05\n");
  const std::string e = error_of(p);
  EXPECT_NE(e.find(p + ":"), std::string::npos) << e;
  EXPECT_NE(e.find("malformed YAML"), std::string::npos) << e;
}

TEST(Scenario, UnknownKeyGetsDidYouMean) {
  const std::string p = write_tmp("typo.yaml", "ring:\n  quadrupole:\n    gradiant: 0.05\n");
  const std::string e = error_of(p);
  EXPECT_NE(e.find(p + ":3"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'ring.quadrupole.gradiant'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'ring.quadrupole.gradient'"), std::string::npos) << e;
  EXPECT_NE(error_of("", {"beam.partcles=3"}).find("did you mean 'beam.particles'"), std::string::npos);
}

TEST(Scenario, WrongTypeNegativeLengthAndNaNAreRejected) {
  const std::string p = write_tmp("type.yaml", "beam:\n  particles: many\n");
  std::string e = error_of(p);
  EXPECT_NE(e.find(p + ":2"), std::string::npos) << e;
  EXPECT_NE(e.find("'beam.particles' expects an integer"), std::string::npos) << e;
  e = error_of(write_tmp("neg.yaml", "ring:\n  quadrupole:\n    length: -0.4\n"));
  EXPECT_NE(e.find("'ring.quadrupole.length' expects a finite number > 0"), std::string::npos) << e;
  e = error_of("", {"tracking.duration=.nan"});
  EXPECT_NE(e.find("not finite"), std::string::npos) << e;
  e = error_of("", {"ring.rf.enabled=maybe"});
  EXPECT_NE(e.find("true or false"), std::string::npos) << e;
  e = error_of("", {"beam.launch=sideways"});
  EXPECT_NE(e.find("one of 'design' 'closed_orbit'"), std::string::npos) << e;
}

TEST(Scenario, UnstableLatticeIsAnInputErrorNamingTheKey) {
  // |k_q| = 1 T/m: focal length 5.8 m, below a quarter of the 29 m FODO period (thin-lens
  // stability needs f > L_period/4), so the lattice has no stable optics.
  const std::string e = error_of("", {"ring.quadrupole.gradient=1.0"});
  EXPECT_NE(e.find("unstable"), std::string::npos) << e;
  EXPECT_NE(e.find("ring.quadrupole.gradient"), std::string::npos) << e;
}

TEST(Scenario, RingFileErrorsNameFileLineAndElement) {
  const std::string ring = write_tmp("ring.yaml", "elements:\n  O: {type: drift, length: -1}\nsequence: [O]\n");
  const std::string sc = write_tmp("sc.yaml", "ring:\n  preset: file\n  lattice_file: " + ring + "\n");
  const std::string e = error_of(sc);
  EXPECT_NE(e.find(ring + ":2"), std::string::npos) << e;
  EXPECT_NE(e.find("element 'O' key 'length' expects a positive number"), std::string::npos) << e;
}

TEST(Scenario, SettingsStructDefaultsAreTheSchemas) {
  // The C++ settings structs default to what the scenario schema defaults to, so a run
  // set up in C++ from default-constructed settings is the default scenario's run.
  const Scenario sc = load_scenario("", {});
  Ring ring = build_ring(sc);
  auto control = build_control(sc, ring);
  const FamilySettings& f = control->families().front();
  const PidSettings d;
  EXPECT_EQ(f.pid.kp, d.kp);
  EXPECT_EQ(f.pid.ki, d.ki);
  EXPECT_EQ(f.pid.kd, d.kd);
  EXPECT_EQ(f.pid.target, d.target);
  EXPECT_EQ(f.pid.incremental, d.incremental);
  EXPECT_EQ(f.pid.accumulate, d.accumulate);
  EXPECT_EQ(f.pid.derivative_on_measurement, d.derivative_on_measurement);
  EXPECT_EQ(f.pid.derivative_per_period, d.derivative_per_period);
  EXPECT_EQ(f.pid.out_min, d.out_min);
  EXPECT_EQ(f.pid.out_max, d.out_max);
  EXPECT_EQ(f.pid.anti_windup, d.anti_windup);
  const ActuatorSettings a;
  EXPECT_EQ(f.actuator.delay_periods, a.delay_periods);
  EXPECT_EQ(f.actuator.slew_rate, a.slew_rate);
  EXPECT_EQ(f.actuator.hysteresis.width, a.hysteresis.width);
  EXPECT_EQ(f.actuator.hysteresis.saturation, a.hysteresis.saturation);
  EXPECT_EQ(f.actuator.ripple_amplitude, a.ripple_amplitude);
  EXPECT_EQ(f.actuator.ripple_frequency, a.ripple_frequency);
  const PolarimeterSettings p;
  EXPECT_EQ(control->polarimeter().turns_per_period, p.turns_per_period);
  EXPECT_EQ(control->polarimeter().cumulative, p.cumulative);
  EXPECT_EQ(control->polarimeter().noise, p.noise);
  const Hybrid696Options o = hybrid696_options(sc, {3, 1}, {3, 1});
  const Hybrid696Options h;
  EXPECT_EQ(o.literal_layout, h.literal_layout);
  EXPECT_EQ(o.gradient, h.gradient);
  EXPECT_EQ(o.sextupole, h.sextupole);
  EXPECT_EQ(o.quad_length, h.quad_length);
  EXPECT_EQ(o.cells, h.cells);
  EXPECT_EQ(o.circumference, h.circumference);
  EXPECT_EQ(o.field_index, h.field_index);
  EXPECT_EQ(o.edge, h.edge);
  EXPECT_EQ(o.fringe_length, h.fringe_length);
  EXPECT_EQ(o.rf_enabled, h.rf_enabled);
  EXPECT_EQ(o.rf_voltage, h.rf_voltage);
  EXPECT_EQ(o.rf_harmonic, h.rf_harmonic);
  EXPECT_EQ(o.rf_frequency_offset, h.rf_frequency_offset);
  EXPECT_EQ(o.monitors, h.monitors);
}

TEST(Scenario, TypedSettingsAreTheScenarioAndGiveTheSameRun) {
  // Every key is a typed field (the schema points at it); settings built in C++ become
  // the scenario --set would have given, validated the same way.
  Scenario cli = load_scenario("", {"ring.sextupole.strength=-0.0012", "beam.particles=5", "control.pid.form=incremental",
                                    "ring.rf.enabled=false"});
  EXPECT_EQ(cli.settings().ring.sextupole.strength, -0.0012);
  EXPECT_EQ(cli.settings().beam.particles, 5);
  EXPECT_EQ(cli.settings().control.pid.form.str(), "incremental");
  EXPECT_FALSE(cli.settings().ring.rf.enabled);
  Settings s = load_scenario("", {}).settings();
  EXPECT_EQ(s.ring.quadrupole.gradient, 0.05);  // the schema's default
  s.ring.sextupole.strength = -0.0012;
  s.beam.particles = 5;
  s.control.pid.form = "incremental";
  s.ring.rf.enabled = false;
  const Scenario built = Scenario::from_settings(s);
  EXPECT_EQ(built.to_yaml(false), cli.to_yaml(false));
  EXPECT_EQ(built.origin("beam.particles"), "settings");
  EXPECT_EQ(built.origin("ring.cells"), "default");
  // Validated like --set: out of range or not a choice is an InputError naming the key.
  s.beam.particles = 0;
  EXPECT_THROW(Scenario::from_settings(s), InputError);
  s.beam.particles = 5;
  // A choice holds only its names: a literal that is none of them does not compile
  // (tests/compile/choice_literal.cpp), a name known at run time is refused.
  EXPECT_THROW(s.control.pid.form.set("fast"), InputError);
  EXPECT_EQ(s.control.pid.form.str(), "incremental");
  // Messages name the key a field belongs to.
  EXPECT_EQ(cli.key_of(&cli.settings().ring.deflector.fringe_length), "ring.deflector.fringe_length");
  EXPECT_EQ(cli.where(&cli.settings().beam.particles), "--set: key 'beam.particles'");
}

// A number below the smallest normal double is the subnormal it rounds to, everywhere a
// number is read (std::stod throws out_of_range for it: "internal error: stod", exit 1);
// one beyond the largest double is refused as an input error.
TEST(Scenario, SubnormalNumbersAreNumbersAndHugeOnesAreRefused) {
  const Scenario sc = load_scenario("", {"ring.rf.voltage=1e-320"});
  EXPECT_EQ(sc.settings().ring.rf.voltage, 1e-320);
  EXPECT_EQ(sc.real("ring.rf.voltage"), 1e-320);
  const Scenario file = load_scenario(test_helpers::write_tmp("subnormal.yaml", "ring:\n  rf:\n    voltage: 1e-320\n"), {});
  EXPECT_EQ(file.settings().ring.rf.voltage, 1e-320);
  EXPECT_THROW(load_scenario("", {"ring.rf.voltage=1e400"}), InputError);
  EXPECT_EQ(parse_finite("1e-320").value(), 1e-320);
  EXPECT_FALSE(parse_finite("1e400"));
  EXPECT_FALSE(parse_finite("1e-3x"));
  EXPECT_FALSE(parse_finite(""));
}

// species.name's choices are the species table's names and "custom": a choice without a
// species would have nothing to build the reference from.
TEST(Scenario, EverySpeciesChoiceIsAKnownSpeciesOrCustom) {
  const auto& names = decltype(Settings{}.species.name)::kNames;
  std::size_t found = 0;
  for (std::string_view n : names) {
    if (n == "custom") continue;
    EXPECT_NE(find_species(std::string(n)), nullptr) << n;
    ++found;
  }
  EXPECT_EQ(found, known_species().size());
  EXPECT_EQ(known_species_names(), "proton, deuteron, electron or positron");
  for (const Species& s : known_species()) {
    // (The deuteron's G < 0 has no magic momentum: a momentum of its own.)
    const Scenario sc = load_scenario("", {"species.name=" + s.name, "reference.momentum=1000"});
    EXPECT_EQ(build_reference(sc).species.name, s.name);
  }
}
