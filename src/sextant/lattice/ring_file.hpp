#pragma once
#include <string>

#include <yaml-cpp/yaml.h>

#include "sextant/lattice/ring.hpp"

namespace sextant {
/// Reads a ring description (YAML):
///   elements:                         # named element definitions, SI units
///     D:  {type: deflector, length: 6.85, radius: 52.33, field_index: 1}
///     QF: {type: quadrupole, length: 0.4, gradient: 0.05, sextupole: 0, family: F}
///     O:  {type: drift, length: 3.625}
///     RF: {type: rf_cavity, voltage: 1890, harmonic: 80}
///     B:  {type: sector_dipole, length: 2, radius: 10}
///     BPM: {type: monitor}
///   sequence:                         # names, or {repeat: N, sequence: [...]}
///     - {repeat: 24, sequence: [D, O, QF, O, D, O, QD, O]}
/// Each element's keys are its type's parameters (elements/*.hpp params(); `sextant
/// elements` lists them). A polarimeter marker is put at s = 0. The knobs are the
/// standard ones (add_standard_knobs): the family knobs bind the quadrupoles by their
/// `family`, and start from the values the elements hold.
Ring load_ring_file(const std::string& path, const Reference& ref, const StepperSettings& deflector,
                    const StepperSettings& magnet);

/// A ring file also may be a PALS lattice (a document whose top key is `PALS`): it is
/// read by load_pals (lattice/pals.hpp).
///
/// The same from a ring file's text (`path` names it in messages).
Ring load_ring_text(const std::string& text, const std::string& path, const Reference& ref,
                    const StepperSettings& deflector, const StepperSettings& magnet);

/// One element from its ring-file definition `def` (a map with `type` and the type's
/// parameters), validated as a ring file's are; `path` and `name` name it in messages.
Element read_element_definition(const std::string& path, const std::string& name, const YAML::Node& def,
                                const StepperSettings& deflector, const StepperSettings& magnet);
}  // namespace sextant
