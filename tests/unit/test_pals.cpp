// PALS as the standard writes it (pals-project/pals at the commit kPalsRevision names):
// its documented root keys, periodic lines and branches with parameters, the default
// lattice, negative repeat counts, include, species other than the proton with the
// reference taken from the file, and the commands sextant refuses rather than skips.
// The documents here are written for these tests, following the standard's text
// ("Fundamental Structure", "Lattice Construction", "Beamlines").
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/interchange/pals.hpp"
#include "sextant/interchange/ring_input.hpp"
#include "sextant/io/scenario.hpp"
#include "sextant/elements/rf_cavity.hpp"
#include "sextant/optics/optics.hpp"
#include "sextant/optics/spin_optics.hpp"
#include "sextant/setup/build.hpp"
#include "expect_throw.hpp"

using namespace sextant;

namespace {
std::string folder() {
  const std::string d = ::testing::TempDir() + "pals_standard/";
  std::filesystem::create_directories(d + "parts");
  return d;
}
std::string put(const std::string& name, const std::string& text) {
  const std::string p = folder() + name;
  std::ofstream(p) << text;
  return p;
}

// An 8-cell magnetic FODO ring of 1 GeV (total energy) particles of `species`, its
// quadrupoles given by `quads` (two MagneticMultipoleP lines, qf's then qd's).
std::string fodo_ring(const std::string& species, const std::string& qf, const std::string& qd) {
  return "PALS:\n"
         "  authors:\n    - name: Lastname, Firstname\n"
         "  notes:\n    - an 8-cell FODO ring\n"
         "  facility:\n"
         "    - begin:\n        kind: BeginningEle\n        ReferenceP:\n          species_ref: " +
         species +
         "\n          E_tot_ref: 1.0e9\n"
         "    - d:\n        kind: Drift\n        length: 0.5\n"
         "    - qf:\n        kind: Quadrupole\n        length: 0.3\n        MagneticMultipoleP:\n          " + qf +
         "\n    - qd:\n        kind: Quadrupole\n        length: 0.3\n        MagneticMultipoleP:\n          " + qd +
         "\n    - b:\n        kind: Bend\n        length: 2.0\n        BendP:\n          angle_ref: 0.39269908169872414\n"
         "    - cell:\n        kind: BeamLine\n        line: [qf, d, b, d, qd, d, b, d]\n"
         "    - ring:\n        kind: BeamLine\n        periodic: true\n        line:\n          - begin\n"
         "          - cell:\n              repeat: 8\n"
         "    - lat:\n        kind: Lattice\n        branches:\n          - ring\n";
}

PalsReferenceDefaults from_file() {
  PalsReferenceDefaults d;
  d.species = d.momentum = true;
  return d;
}
const Reference proton = Reference::magic(Species::proton());

std::vector<std::string> names(const Ring& r) {
  std::vector<std::string> n;
  for (const auto& e : r.elements) n.push_back(element_name(e));
  return n;
}
}  // namespace

// The electron's and positron's spin tune in a flat magnetic ring is G gamma (Thomas-BMT
// on the design orbit: the spin turns G gamma times per turn relative to the momentum;
// e.g. S. Y. Lee, "Spin Dynamics and Snakes in Synchrotrons" (1997), chapter 2). G = a_e =
// 1.15965218128e-3 (CODATA 2018), gamma = E_tot / (m_e c^2) with the file's E_tot = 1 GeV.
// sextant gives the fractional part.
TEST(Pals, AnElectronRingTakesItsReferenceFromTheFileAndItsSpinTuneIsGGamma) {
  for (const std::string sp : {"electron", "positron"}) {
    const Ring r = load_ring_text(fodo_ring(sp, "Kn1: 1.2", "Kn1: -1.1"), "e.pals.yaml", proton, {}, {}, from_file());
    EXPECT_EQ(r.reference.species.name, sp);
    EXPECT_EQ(r.reference.species.charge, sp == "electron" ? -1.0 : 1.0);
    const double gamma = 1.0e9 / (constants::electron_mass_MeV * 1e6);
    EXPECT_NEAR(r.reference.gamma0, gamma, 1e-9 * gamma);
    const double g_gamma = 1.15965218128e-3 * gamma;  // 2.2694
    EXPECT_NEAR(closed_orbit_spin(r, 0.0).spin_tune(), g_gamma - std::floor(g_gamma), 1e-12) << sp;  // in [0, 1/2]
  }
}

// K = q B / P0 (the standard's MagneticMultipoleP): an electron ring given by field
// gradients Bn1 is the positron ring with the gradients' signs reversed, to the bit; given
// by normalised strengths Kn1, the two are the same ring.
TEST(Pals, TheChargeSignEntersThroughTheRigidity) {
  auto tunes = [](const std::string& sp, const std::string& qf, const std::string& qd) {
    const Ring r = load_ring_text(fodo_ring(sp, qf, qd), "e.pals.yaml", proton, {}, {}, from_file());
    const OpticsResult o = compute_optics(r, false);
    return std::pair{o.qx, o.qy};
  };
  EXPECT_EQ(tunes("electron", "Bn1: 4.0", "Bn1: -3.6"), tunes("positron", "Bn1: -4.0", "Bn1: 3.6"));
  EXPECT_EQ(tunes("electron", "Kn1: 1.2", "Kn1: -1.1"), tunes("positron", "Kn1: 1.2", "Kn1: -1.1"));
  EXPECT_NE(tunes("electron", "Bn1: 4.0", "Bn1: -3.6"), tunes("positron", "Bn1: 4.0", "Bn1: -3.6"));
}

// What the scenario sets, the file must agree with; only keys left at their defaults are
// taken from the file.
TEST(Pals, AReferenceTheScenarioSetsMustAgreeWithTheFile) {
  const std::string text = fodo_ring("electron", "Kn1: 1.2", "Kn1: -1.1");
  EXPECT_THROW_MSG(load_ring_text(text, "e.pals.yaml", proton, {}, {}), "set species.name = electron");
  PalsReferenceDefaults species_only;
  species_only.species = true;
  // The species from the file, the scenario's 700 MeV/c kept: the file's 1 GeV differs.
  EXPECT_THROW_MSG(load_ring_text(text, "e.pals.yaml", proton, {}, {}, species_only), "reference momentum pc_ref");
  std::string unknown = text;
  unknown.replace(unknown.find("electron"), 8, "muon");
  EXPECT_THROW_MSG(load_ring_text(unknown, "e.pals.yaml", proton, {}, {}, from_file()), "species.name = custom");
  // Through a scenario: species.name and reference.momentum at their defaults.
  const std::string ring = put("scenario_ring.pals.yaml", text);
  const std::string sc = put("scenario.yaml", "ring:\n  preset: file\n  lattice_file: " + ring + "\n");
  EXPECT_EQ(build_ring(load_scenario(sc, {})).reference.species.name, "electron");
  EXPECT_THROW_MSG(build_ring(load_scenario(sc, {"species.name=proton"})), "set species.name = electron");
}

// The root keys of "PALS Root Object"; a BeamLine's and a branch's `periodic`; a branch
// named with its parameters (inherit, periodic); without `use`, the last Lattice.
TEST(Pals, TheStandardsRootKeysBranchesAndDefaultLatticeAreRead) {
  const std::string doc =
      "PALS:\n"
      "  version: null\n"
      "  authors:\n    - name: Lastname, Firstname\n      orcid: AAAA-BBBB-CCCC-DDDD\n"
      "  notes:\n    - a note\n"
      "  reminders:\n    - check the RF phase\n"
      "  phase_space_coordinates: KINETIC_AND_MOMENTUM\n"
      "  facility:\n"
      "    - d:\n        kind: Drift\n        length: 1.0\n"
      "    - m:\n        kind: Marker\n"
      "    - unused:\n        kind: BeamLine\n        line: [d]\n"
      "    - ring:\n        kind: BeamLine\n        periodic: false\n        line: [d, m, d]\n"
      "    - first:\n        kind: Lattice\n        branches: [unused]\n"
      "    - last:\n        kind: Lattice\n        branches:\n          - named:\n              inherit: ring\n"
      "              periodic: true\n";
  ::testing::internal::CaptureStderr();
  const Ring r = load_ring_text(doc, "root.pals.yaml", proton, {}, {});
  const std::string said = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(names(r), (std::vector<std::string>{"polarimeter", "d", "m", "d"}));
  EXPECT_NE(said.find("root.pals.yaml:9: PALS reminder: check the RF phase"), std::string::npos) << said;
  // The branch's periodic: true overrides the BeamLine's false: nothing else is said.
  EXPECT_EQ(said.find("periodic"), std::string::npos) << said;

  // Not periodic (PALS's default, a single-pass line): read as one turn of a ring, and said.
  std::string single = doc;
  single.replace(single.find("              periodic: true\n"), 30, "");
  ::testing::internal::CaptureStderr();
  load_ring_text(single, "root.pals.yaml", proton, {}, {});
  EXPECT_NE(::testing::internal::GetCapturedStderr().find("sextant tracks it as one turn of a ring"),
            std::string::npos);

  std::string bad = doc;
  bad.replace(bad.find("KINETIC_AND_MOMENTUM"), 20, "POLAR");
  EXPECT_THROW_MSG(load_ring_text(bad, "root.pals.yaml", proton, {}, {}), "phase_space_coordinates expects");
  bad = doc;
  bad.replace(bad.find("inherit: ring"), 13, "inherit: nothere");
  EXPECT_THROW_MSG(load_ring_text(bad, "root.pals.yaml", proton, {}, {}), "BeamLine 'nothere' is not defined");
}

// "Repetition": a negative count repeats the item in reverse order.
TEST(Pals, ANegativeRepeatCountReversesTheOrder) {
  const std::string doc =
      "PALS:\n  facility:\n"
      "    - a:\n        kind: Drift\n        length: 1.0\n"
      "    - b:\n        kind: Marker\n"
      "    - c:\n        kind: Drift\n        length: 2.0\n"
      "    - half:\n        kind: BeamLine\n        line: [a, b, c]\n"
      "    - ring:\n        kind: BeamLine\n        periodic: true\n        line:\n          - half\n"
      "          - half:\n              repeat: -2\n"
      "    - use: ring\n";
  const Ring r = load_ring_text(doc, "rev.pals.yaml", proton, {}, {});
  EXPECT_EQ(names(r), (std::vector<std::string>{"polarimeter", "a", "b", "c", "c", "b", "a", "c", "b", "a"}));
  std::string zero = doc;
  zero.replace(zero.find("repeat: -2"), 10, "repeat: 0");
  EXPECT_THROW_MSG(load_ring_text(zero, "rev.pals.yaml", proton, {}, {}), "non-zero integer");
}

// "Including Other Files": the file's data verbatim at the include point's level of
// nesting (a facility entry, an element's groups), its own indentation ignored, paths
// relative to the including file; messages name the included file and its line.
TEST(Pals, IncludedFilesAreSplicedInWhereTheStandardSays) {
  put("parts/cell.subpals.yaml",
      "      - q:\n          kind: Quadrupole\n          length: 0.2\n          include: q_field.subpals.yaml\n"
      "      - cell:\n          kind: BeamLine\n          line: [d, q, d]\n");
  put("parts/q_field.subpals.yaml", "MagneticMultipoleP:\n  Kn1: 0.5\n");
  const std::string main = put("main.pals.yaml",
                               "PALS:\n  include: \"parts/version.subpals.yaml\"\n  facility:\n"
                               "    - d:\n        kind: Drift\n        length: 1.0\n"
                               "    - include: parts/cell.subpals.yaml  # the cell\n"
                               "    - ring:\n        kind: BeamLine\n        periodic: true\n        line:\n"
                               "          - cell:\n              repeat: 4\n"
                               "    - use: ring\n");
  put("parts/version.subpals.yaml", "version: null\n");
  const Ring r = load_ring_file(main, proton, {}, {});
  ASSERT_EQ(r.elements.size(), 13u);
  const auto* q = std::get_if<Quadrupole>(&r.elements[2]);
  ASSERT_NE(q, nullptr);
  EXPECT_EQ(q->gradient, 0.5 * proton.rigidity());

  // An error inside an included file names that file and its own line.
  put("parts/q_field.subpals.yaml", "MagneticMultipoleP:\n  Kn1: 0.5\n  Ks1: 0.1\n");
  EXPECT_THROW_MSG(load_ring_file(main, proton, {}, {}), "parts/q_field.subpals.yaml:3");
  // A file that includes itself, and a missing one.
  put("parts/q_field.subpals.yaml", "include: q_field.subpals.yaml\n");
  EXPECT_THROW_MSG(load_ring_file(main, proton, {}, {}), "includes itself");
  std::filesystem::remove(folder() + "parts/q_field.subpals.yaml");
  EXPECT_THROW_MSG(load_ring_file(main, proton, {}, {}), "q_field.subpals.yaml");
}

// Commands that would change what sextant reads are refused, never skipped: a `set`
// entry used to be taken for a definition named "set" and ignored, and the ring read
// without the change it asked for.
TEST(Pals, CommandsSextantDoesNotApplyAreRefusedNotSkipped) {
  auto doc = [](const std::string& entry, const std::string& line_keys = "") {
    return "PALS:\n  facility:\n"
           "    - q:\n        kind: Quadrupole\n        length: 0.5\n        MagneticMultipoleP:\n          Kn1L: 0.375\n" +
           entry + "    - ring:\n        kind: BeamLine\n" + line_keys + "        line: [q]\n    - use: ring\n";
  };
  EXPECT_THROW_MSG(load_ring_text(doc("    - set:\n        parameter: q>MagneticMultipoleP.Kn1L\n        value: 0.75\n"),
                                  "s.pals.yaml", proton, {}, {}),
                   "s.pals.yaml:8: 'set' (a parameter set command) is not applied");
  EXPECT_THROW_MSG(load_ring_text(doc("    - sets:\n        - q>MagneticMultipoleP.Kn1L: 0.75\n"), "s.pals.yaml", proton,
                                  {}, {}),
                   "'sets' (a parameter set command)");
  EXPECT_THROW_MSG(load_ring_text(doc("    - constants:\n        k: 0.3\n"), "s.pals.yaml", proton, {}, {}),
                   "not PALS expressions");
  EXPECT_THROW_MSG(load_ring_text(doc("", "        multipass: true\n"), "s.pals.yaml", proton, {}, {}),
                   "multipass lines are not modelled");
  EXPECT_THROW_MSG(load_ring_text(doc("    - use: ring\n"), "s.pals.yaml", proton, {}, {}), "several root lattices");
  EXPECT_THROW_MSG(load_ring_text("PALS:\n  load: [a.pals.yaml, SELF]\n  facility: []\n", "s.pals.yaml", proton, {}, {}),
                   "'load' (joining several PALS documents) is not read");
  EXPECT_THROW_MSG(
      load_ring_text("PALS:\n  facility:\n    - q:\n        kind: Quadrupole\n        length: 0\n"
                     "        MagneticMultipoleP: {Kn1L: 0.1}\n    - ring: {kind: BeamLine, line: [q]}\n    - use: ring\n",
                     "s.pals.yaml", proton, {}, {}),
      "thin multipole");
}

// sextant's export says the ring is a ring (periodic: true), and its RF cavity's stable
// phase above transition (pi) as PALS's own zero for it (ABOVE_TRANSITION, phase 0), read
// back to the same phase.
TEST(Pals, TheExportIsPeriodicAndItsRfPhaseIsAboveTransition) {
  const Ring ring = build_ring(load_scenario_text(std::nullopt, "", {}));
  const std::string text = write_pals(ring, {}, {}, "the default scenario");
  EXPECT_NE(text.find("        periodic: true"), std::string::npos);
  EXPECT_NE(text.find("  zero_phase: ABOVE_TRANSITION\n"), std::string::npos);
  EXPECT_EQ(text.find("BELOW_TRANSITION"), std::string::npos);
  ::testing::internal::CaptureStderr();
  const Ring back = load_ring_text(text, "back.pals.yaml", ring.reference, {}, {});
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");  // nothing to say about sextant's own file
  int cavities = 0;
  for (const auto& e : back.elements)
    if (const auto* rf = std::get_if<RFCavity>(&e)) {
      EXPECT_EQ(rf->phase, constants::pi);
      ++cavities;
    }
  EXPECT_EQ(cavities, 1);
}
