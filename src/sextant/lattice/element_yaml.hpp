#pragma once
// One element from its YAML definition: the reader that sextant's ring files
// (lattice/ring_file.hpp) and the sextant_P groups of PALS files (interchange/pals.hpp)
// share, so that both validate an element the same way, through its type's parameter
// table (elements/params.hpp).
#include <yaml-cpp/yaml.h>

#include <string>

#include "sextant/lattice/ring.hpp"

namespace sextant {

/// A file and a node's line in it, as messages name them ("ring.yaml:12").
struct YamlPlace {
  std::string path;
  std::string where(const YAML::Node& n) const { return path + ":" + std::to_string(n.Mark().line + 1); }
};

/// One element from its definition `def` (a map with `type` and the type's parameters):
/// every key a parameter of the type; unknown keys, wrong types, out-of-range and
/// non-integer values are InputErrors naming file, line, element and the rule. The
/// scenario's integrator settings (`deflector` for bends, `magnet` otherwise) are the
/// steppers' defaults. `path` and `name` name it in messages.
Element read_element_definition(const std::string& path, const std::string& name, const YAML::Node& def,
                                const StepperSettings& deflector, const StepperSettings& magnet);
}  // namespace sextant
