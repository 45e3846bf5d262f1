#pragma once
#include <string>

#include <yaml-cpp/yaml.h>

#include "sextant/lattice/ring.hpp"

namespace sextant {
/// Reads sextant's own ring description (YAML), already parsed (`root`; `path` names the
/// file in messages):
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
/// elements` lists them), read by read_element_definition (lattice/element_yaml.hpp). A
/// polarimeter marker is put at s = 0. The knobs are the standard ones
/// (add_standard_knobs): the family knobs bind the quadrupoles by their `family`, and
/// start from the values the elements hold.
///
/// A ring file given to a scenario may also be a PALS lattice: load_ring_file
/// (interchange/ring_input.hpp) tells the two apart.
Ring read_ring_document(const YAML::Node& root, const std::string& path, const Reference& ref,
                        const StepperSettings& deflector, const StepperSettings& magnet);
}  // namespace sextant
