#include "sextant/interchange/ring_input.hpp"

#include "sextant/core/yaml_document.hpp"
#include "sextant/interchange/pals.hpp"
#include "sextant/lattice/ring_file.hpp"

namespace sextant {
Ring load_ring_file(const std::string& path, const Reference& ref, const StepperSettings& deflector,
                    const StepperSettings& magnet, const PalsReferenceDefaults& from_file) {
  return load_ring_text(read_text_file(path, "ring file"), path, ref, deflector, magnet, from_file);
}

Ring load_ring_text(const std::string& text, const std::string& path, const Reference& ref,
                    const StepperSettings& deflector, const StepperSettings& magnet,
                    const PalsReferenceDefaults& from_file) {
  const YAML::Node root = parse_yaml_document(text, path);
  try {
    if (is_pals_document(root)) return load_pals(text, path, ref, from_file, deflector, magnet);
  } catch (const YAML::Exception& e) {
    // A node of the wrong shape somewhere no rule names: still bad input, with its line.
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": unexpected YAML structure: " + e.msg);
  }
  return read_ring_document(root, path, ref, deflector, magnet);
}
}  // namespace sextant
