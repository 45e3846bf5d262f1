#include "sextant/lattice/element_yaml.hpp"

#include <string>
#include <vector>

namespace sextant {
namespace {
using Ctx = YamlPlace;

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

}  // namespace

Element read_element_definition(const std::string& path, const std::string& name, const YAML::Node& def,
                                const StepperSettings& deflector, const StepperSettings& magnet) {
  try {
    return read_element(Ctx{path}, name, def, deflector, magnet);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": unexpected YAML structure: " + e.msg);
  }
}
}  // namespace sextant
