#pragma once
// PALS, the Particle Accelerator Lattice Standard (YAML), read and written. The revision
// implemented is the standard's text at pals-project/pals commit e6e4437 (2026-08-03;
// the standard has no numbered release yet, and its files say `version: null`).
// docs/interchange.md has the mapping of every kind and parameter, with the signs.
//
// Read: `PALS: {facility: [...]}` with `use:` naming a Lattice (one branch) or a
// BeamLine (without it, the last Lattice); the root keys authors, notes, reminders,
// phase_space_coordinates; `include` lines spliced in. Kinds: Drift, Bend (electric: a
// deflector; magnetic: a sector dipole), Quadrupole and Sextupole (Bn1, Bn2, their K and
// L-integrated forms), RFCavity (thin), Marker, Instrument (a monitor), BeginningEle (its
// ReferenceP gives or checks the reference), BeamLine (`repeat`, negative in reverse
// order, nesting, inline definitions, `inherit`, `periodic`), Controller (a knob: one
// variable, ABSOLUTE, expressions `c * var`). Anything sextant
// cannot model -- another kind, a parameter away from its default that sextant has no
// physics for (tilts, skew components, pole-face angles, thick RF...), an expression --
// is an InputError naming file, line, element and what is supported. Groups under a
// registered extension label (`extension_labels`) are other codes' data and are not
// read, as the standard asks.
//
// Written: the resolved ring, each element with its PALS groups and a `sextant_P`
// group (a registered extension) holding sextant's own element model exactly, so that
// reading the file back gives the same elements, bit for bit. On reading, a `sextant_P`
// group decides the element and the PALS values present must agree with it (1e-12
// relative), so an edit of one without the other is an error, never a silent choice.
#include <yaml-cpp/yaml.h>

#include <string>

#include "sextant/lattice/ring.hpp"

namespace sextant {

/// The reference keys a scenario left at their defaults (the PALS file may give them).
struct PalsReferenceDefaults {
  bool species = false;   // species.name (and its EDM keys) at the default
  bool momentum = false;  // reference.momentum at the default (the magic momentum)
};

/// The revision of the standard implemented (written into exported files).
inline constexpr const char* kPalsRevision = "pals-project/pals commit e6e4437 (2026-08-03)";

/// Whether a YAML document is a PALS lattice (its top-level map has the key `PALS`).
bool is_pals_document(const YAML::Node& root);

/// The ring a PALS document describes; `path` names the file in messages. The reference
/// comes from the scenario (`ref`); steppers default to the scenario's integrator
/// settings. A polarimeter marker is put at s = 0 unless the line starts with a Marker
/// named `polarimeter`. Knobs: the standard ones (add_standard_knobs), then one per
/// Controller (replacing a standard one of the same name).
///
/// `text` is the file's text; its `include` lines are replaced by the files they name
/// (relative to the including file) before it is read. `from_file`: the reference keys
/// the scenario left at their defaults, which the file's BeginningEle then gives (its
/// species_ref, its pc_ref or E_tot_ref); the others must agree with the file.
/// Reminders and notes about the reading (a line not marked periodic) go to stderr.
Ring load_pals(const std::string& text, const std::string& path, const Reference& ref,
               const PalsReferenceDefaults& from_file, const StepperSettings& deflector, const StepperSettings& magnet);

/// The PALS text of `ring`. Steps and stages equal to the scenario's integrator settings
/// (`deflector`, `magnet`) are left to the scenario; `origin` goes into the header
/// comment. InputError if two elements share a name but not their parameters (PALS
/// names one definition per name).
std::string write_pals(const Ring& ring, const StepperSettings& deflector, const StepperSettings& magnet,
                       const std::string& origin);

/// Shortest decimal text that reads back as exactly `x` (std::to_chars).
std::string exact_number(double x);
}  // namespace sextant
