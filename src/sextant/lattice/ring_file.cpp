#include "sextant/lattice/ring_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <algorithm>
#include <map>

#include "sextant/core/yaml_document.hpp"
#include "sextant/lattice/pals.hpp"

namespace sextant {
namespace {
struct Ctx {
  std::string path;
  std::string where(const YAML::Node& n) const { return path + ":" + std::to_string(n.Mark().line + 1); }
};

// One element definition, read through its type's parameter table: every key is a
// parameter of the type (unknown keys, wrong types, out-of-range and non-integer values
// are errors naming file, line, element and the rule).
Element read_element(const Ctx& c, const std::string& name, const YAML::Node& def, const StepperSettings& defl,
                     const StepperSettings& mag) {
  if (!def.IsMap() || !def["type"])
    throw InputError(c.where(def) + ": element '" + name + "' must be a map with a 'type'");
  const std::string type = def["type"].as<std::string>();
  Element e;
  try {
    e = make_element(type, name);
  } catch (const InputError& err) {
    throw InputError(c.where(def["type"]) + ": element '" + name + "': " + err.what());
  }
  const std::vector<ParamSpec> specs = element_params(e);
  auto has = [&](const std::string& p) {
    for (const auto& s : specs)
      if (s.name == p) return true;
    return false;
  };
  // The scenario's integrator settings are the defaults of the steppers.
  const bool bend = std::holds_alternative<Deflector>(e) || std::holds_alternative<SectorDipole>(e);
  const StepperSettings& st = bend ? defl : mag;
  if (has("steps")) set_param(e, "steps", st.steps);
  if (has("stages")) set_param(e, "stages", st.stages);
  for (auto it = def.begin(); it != def.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    if (k == "type") continue;
    const ParamSpec* spec = nullptr;
    for (const auto& s : specs)
      if (s.name == k) spec = &s;
    if (!spec) {
      std::string list;
      for (const auto& s : specs) list += " " + s.name;
      throw InputError(c.where(it->first) + ": element '" + name + "' (" + type + "): unknown key '" + k +
                       "' (allowed: type" + list + ")");
    }
    const YAML::Node v = it->second;  // a copy: the iterator yields a temporary
    const std::string text = v.IsScalar() ? v.Scalar() : std::string("a list or map");
    double x = 0;
    try {
      if (!v.IsScalar()) throw std::invalid_argument("not a scalar");
      if (spec->kind == ParamSpec::Boolean) {
        x = v.as<bool>() ? 1.0 : 0.0;
      } else if (spec->kind == ParamSpec::Choice) {
        x = -1;
        for (std::size_t j = 0; j < spec->choices.size(); ++j)
          if (spec->choices[j] == text) x = static_cast<double>(j);
        if (x < 0) {
          std::string list;
          for (const auto& ch : spec->choices) list += " " + ch;
          throw InputError(c.where(v) + ": element '" + name + "' key '" + k + "' expects one of" + list + ", got '" +
                           text + "'");
        }
      } else {
        x = v.as<double>();
      }
    } catch (const InputError&) {
      throw;
    } catch (...) {
      throw InputError(c.where(v) + ": element '" + name + "' key '" + k + "' expects " +
                       (spec->kind == ParamSpec::Boolean ? "true or false" : "a number") + ", got '" + text + "'");
    }
    try {
      set_param(e, k, x);
    } catch (const InputError& err) {
      throw InputError(c.where(v) + ": " + err.what());
    }
  }
  for (const auto& s : specs)
    if (s.required && !def[s.name])
      throw InputError(c.where(def) + ": element '" + name + "' (" + type + ") needs '" + s.name + "'");
  // A fringe length alone means a soft edge (the ramps have that length).
  if (auto* d = std::get_if<Deflector>(&e); d && !def["edge"] && d->fringe_length > 0) d->edge = EdgeModel::Soft;
  const std::string why = element_problem(e);
  if (!why.empty()) throw InputError(c.where(def) + ": " + why);
  return e;
}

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

Element read_element_definition(const std::string& path, const std::string& name, const YAML::Node& def,
                                const StepperSettings& deflector, const StepperSettings& magnet) {
  try {
    return read_element(Ctx{path}, name, def, deflector, magnet);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": unexpected YAML structure: " + e.msg);
  }
}

Ring load_ring_file(const std::string& path, const Reference& ref, const StepperSettings& deflector,
                    const StepperSettings& magnet) {
  return load_ring_text(read_text_file(path, "ring file"), path, ref, deflector, magnet);
}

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
                 read_element(c, it->first.as<std::string>(), it->second, deflector, magnet));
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

Ring load_ring_text(const std::string& text, const std::string& path, const Reference& ref,
                    const StepperSettings& deflector, const StepperSettings& magnet) {
  const Ctx c{path};
  const YAML::Node root = parse_yaml_document(text, path);
  try {
    if (is_pals_document(root)) return load_pals(root, path, ref, deflector, magnet);
    return ring_from_root(c, root, path, ref, deflector, magnet);
  } catch (const YAML::Exception& e) {
    // A node of the wrong shape somewhere no rule above names (e.g. a list as a type):
    // still bad input, with the line yaml-cpp gives.
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": unexpected YAML structure: " + e.msg);
  }
}
}  // namespace sextant
