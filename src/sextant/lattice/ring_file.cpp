#include "sextant/lattice/ring_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <algorithm>
#include <map>

#include "sextant/lattice/element_yaml.hpp"

namespace sextant {
namespace {
using Ctx = YamlPlace;

// Elements a sequence expands to (saturating well above the limit; 0 for what expand rejects).
double count_elements(const YAML::Node& seq, int depth) {
  if (depth > 16 || !seq.IsSequence()) return 0;
  double n = 0;
  for (const auto& item : seq) {
    if (item.IsScalar()) {
      n += 1;
    } else if (item.IsMap() && item["sequence"]) {
      double r = 1;
      if (item["repeat"]) {
        try {
          r = static_cast<double>(item["repeat"].as<long>());
        } catch (...) {
          r = 0;
        }
      }
      n += std::max(0.0, r) * count_elements(item["sequence"], depth + 1);
    }
    if (n > 1e18) return 1e18;
  }
  return n;
}

void expand(const Ctx& c, const YAML::Node& seq, const std::map<std::string, Element>& defs, Ring& ring, int depth) {
  if (depth > 16) throw InputError(c.where(seq) + ": sequence nested too deeply");
  if (!seq.IsSequence()) throw InputError(c.where(seq) + ": 'sequence' must be a list");
  for (const auto& item : seq) {
    if (item.IsScalar()) {
      auto it = defs.find(item.Scalar());
      if (it == defs.end()) throw InputError(c.where(item) + ": unknown element '" + item.Scalar() + "' in sequence");
      ring.elements.push_back(it->second);
    } else if (item.IsMap() && item["sequence"]) {
      for (auto k = item.begin(); k != item.end(); ++k)
        if (k->first.Scalar() != "repeat" && k->first.Scalar() != "sequence")
          throw InputError(c.where(k->first) + ": unknown key '" + k->first.Scalar() +
                           "' in a sequence entry (it has 'repeat' and 'sequence')");
      long n = 1;
      if (item["repeat"]) {
        try {
          n = item["repeat"].as<long>();
        } catch (...) {
          n = -1;
        }
        if (n < 1 || n > static_cast<long>(kMaxRingElements))
          throw InputError(c.where(item["repeat"]) + ": 'repeat' expects an integer from 1 to " +
                           std::to_string(kMaxRingElements));
      }
      // The count before the copies: a ring beyond the limit is refused, not built.
      const double total = static_cast<double>(ring.elements.size()) +
                           static_cast<double>(n) * static_cast<double>(count_elements(item["sequence"], 0));
      if (total > static_cast<double>(kMaxRingElements))
        throw InputError(c.where(item) + ": the ring would have more than " + std::to_string(kMaxRingElements) +
                         " elements");
      for (long r = 0; r < n; ++r) expand(c, item["sequence"], defs, ring, depth + 1);
    } else {
      throw InputError(c.where(item) + ": a sequence entry is an element name or {repeat: N, sequence: [...]}");
    }
  }
}
}  // namespace

namespace {
Ring ring_from_root(const Ctx& c, const YAML::Node& root, const std::string& path, const Reference& ref,
                    const StepperSettings& deflector, const StepperSettings& magnet) {
  if (!root.IsMap() || !root["elements"] || !root["sequence"])
    throw InputError(path + ":1: a ring file needs 'elements' (a map) and 'sequence' (a list)");
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    if (k != "elements" && k != "sequence")
      throw InputError(c.where(it->first) + ": unknown key '" + k + "' (a ring file has 'elements' and 'sequence')");
  }
  if (!root["elements"].IsMap())
    throw InputError(c.where(root["elements"]) + ": 'elements' must be a map of NAME: {type: ..., ...}");
  std::map<std::string, Element> defs;
  for (auto it = root["elements"].begin(); it != root["elements"].end(); ++it)
    defs.emplace(it->first.as<std::string>(),
                 read_element_definition(path, it->first.as<std::string>(), it->second, deflector, magnet));
  Ring ring;
  ring.reference = ref;
  ring.elements.push_back(Marker{"polarimeter"});
  expand(c, root["sequence"], defs, ring, 0);
  if (ring.circumference() <= 0) throw InputError(path + ": the ring has zero length");
  add_standard_knobs(ring);
  ring.prepare();
  return ring;
}
}  // namespace

Ring read_ring_document(const YAML::Node& root, const std::string& path, const Reference& ref,
                        const StepperSettings& deflector, const StepperSettings& magnet) {
  try {
    return ring_from_root(Ctx{path}, root, path, ref, deflector, magnet);
  } catch (const YAML::Exception& e) {
    // A node of the wrong shape somewhere no rule above names (e.g. a list as a type):
    // still bad input, with the line yaml-cpp gives.
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": unexpected YAML structure: " + e.msg);
  }
}
}  // namespace sextant
