#pragma once
// A ring file, whichever format it is in: sextant's own ring description
// (lattice/ring_file.hpp) or a PALS lattice (interchange/pals.hpp, a document whose top
// key is `PALS`).
#include <string>

#include "sextant/interchange/pals.hpp"
#include "sextant/lattice/ring.hpp"

namespace sextant {
/// The ring in file `path` (a regular file, one YAML document: core/yaml_document.hpp).
/// `from_file`: the reference keys a PALS file may give (load_pals); a ring file of
/// sextant's own always takes the scenario's reference.
Ring load_ring_file(const std::string& path, const Reference& ref, const StepperSettings& deflector,
                    const StepperSettings& magnet, const PalsReferenceDefaults& from_file = {});
/// The same from a ring file's text (`path` names it in messages).
Ring load_ring_text(const std::string& text, const std::string& path, const Reference& ref,
                    const StepperSettings& deflector, const StepperSettings& magnet,
                    const PalsReferenceDefaults& from_file = {});
}  // namespace sextant
