#include "sextant/lattice/ring_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <map>
#include <set>

namespace sextant {
namespace {
struct Ctx {
  std::string path;
  std::string where(const YAML::Node& n) const { return path + ":" + std::to_string(n.Mark().line + 1); }
};

double num(const Ctx& c, const YAML::Node& def, const std::string& name, const std::string& key, double fallback,
           bool required, bool positive) {
  const YAML::Node v = def[key];
  if (!v) {
    if (required) throw InputError(c.where(def) + ": element '" + name + "' needs '" + key + "'");
    return fallback;
  }
  double x;
  try {
    x = v.as<double>();
  } catch (...) {
    throw InputError(c.where(v) + ": element '" + name + "' key '" + key + "' expects a number, got '" +
                     (v.IsScalar() ? v.Scalar() : std::string("a list or map")) + "'");
  }
  if (!std::isfinite(x) || (positive && !(x > 0.0)))
    throw InputError(c.where(v) + ": element '" + name + "' key '" + key + "' expects " +
                     (positive ? "a positive number" : "a finite number") + ", got '" + v.Scalar() + "'");
  return x;
}

void check_keys(const Ctx& c, const YAML::Node& def, const std::string& name, const std::set<std::string>& allowed) {
  for (auto it = def.begin(); it != def.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    if (!allowed.count(k)) {
      std::string list;
      for (const auto& a : allowed) list += " " + a;
      throw InputError(c.where(it->first) + ": element '" + name + "': unknown key '" + k + "' (allowed:" + list + ")");
    }
  }
}

Element make_element(const Ctx& c, const std::string& name, const YAML::Node& def, const StepperSettings& defl,
                     const StepperSettings& mag) {
  if (!def.IsMap() || !def["type"])
    throw InputError(c.where(def) + ": element '" + name + "' must be a map with a 'type'");
  const std::string type = def["type"].as<std::string>();
  auto steps = [&](StepperSettings s) {
    s.steps = static_cast<int>(num(c, def, name, "steps", s.steps, false, true));
    return s;
  };
  if (type == "drift") {
    check_keys(c, def, name, {"type", "length", "steps"});
    return Drift{name, num(c, def, name, "length", 0, true, true), steps(mag), {}};
  }
  if (type == "quadrupole") {
    check_keys(c, def, name, {"type", "length", "gradient", "sextupole", "steps"});
    Quadrupole q;
    q.name = name;
    q.length = num(c, def, name, "length", 0, true, true);
    q.gradient = num(c, def, name, "gradient", 0, false, false);
    q.sextupole = num(c, def, name, "sextupole", 0, false, false);
    q.stepper = steps(mag);
    return q;
  }
  if (type == "deflector") {
    check_keys(c, def, name, {"type", "length", "radius", "field", "field_index", "steps", "fringe_length"});
    Deflector d;
    d.name = name;
    d.length = num(c, def, name, "length", 0, true, true);
    d.radius = num(c, def, name, "radius", 0, true, true);
    d.field = num(c, def, name, "field", std::nan(""), false, false);
    d.field_index = num(c, def, name, "field_index", 1.0, false, false);
    d.fringe_length = num(c, def, name, "fringe_length", 0.0, false, false);
    if (d.fringe_length > 0) {
      d.edge = EdgeModel::Soft;
      if (d.fringe_length >= d.length)
        throw InputError(c.where(def) + ": element '" + name + "': fringe_length must be below length");
    }
    d.stepper = steps(defl);
    return d;
  }
  if (type == "sector_dipole") {
    check_keys(c, def, name, {"type", "length", "radius", "field", "electric_field", "steps"});
    SectorDipole d;
    d.name = name;
    d.length = num(c, def, name, "length", 0, true, true);
    d.radius = num(c, def, name, "radius", 0, true, true);
    d.field = num(c, def, name, "field", std::nan(""), false, false);
    d.electric_field = num(c, def, name, "electric_field", 0.0, false, false);
    d.stepper = steps(defl);
    return d;
  }
  if (type == "rf_cavity") {
    check_keys(c, def, name, {"type", "voltage", "harmonic", "frequency_offset"});
    RFCavity rf;
    rf.name = name;
    rf.voltage = num(c, def, name, "voltage", 0, true, false);
    rf.harmonic = num(c, def, name, "harmonic", 1, true, true);
    rf.frequency_offset = num(c, def, name, "frequency_offset", 0, false, false);
    return rf;
  }
  if (type == "marker") {
    check_keys(c, def, name, {"type"});
    return Marker{name};
  }
  throw InputError(c.where(def["type"]) + ": element '" + name + "': unknown type '" + type +
                   "' (drift, quadrupole, deflector, sector_dipole, rf_cavity, marker)");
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
      long n = 1;
      if (item["repeat"]) {
        try {
          n = item["repeat"].as<long>();
        } catch (...) {
          n = -1;
        }
        if (n < 1) throw InputError(c.where(item["repeat"]) + ": 'repeat' expects a positive integer");
      }
      for (long r = 0; r < n; ++r) expand(c, item["sequence"], defs, ring, depth + 1);
    } else {
      throw InputError(c.where(item) + ": a sequence entry is an element name or {repeat: N, sequence: [...]}");
    }
  }
}
}  // namespace

Ring load_ring_file(const std::string& path, const Reference& ref, const StepperSettings& deflector,
                    const StepperSettings& magnet) {
  Ctx c{path};
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot open ring file");
  } catch (const YAML::Exception& e) {
    throw InputError(path + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  if (!root.IsMap() || !root["elements"] || !root["sequence"])
    throw InputError(path + ":1: a ring file needs 'elements' (a map) and 'sequence' (a list)");
  for (auto it = root.begin(); it != root.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    if (k != "elements" && k != "sequence")
      throw InputError(c.where(it->first) + ": unknown key '" + k + "' (a ring file has 'elements' and 'sequence')");
  }
  std::map<std::string, Element> defs;
  for (auto it = root["elements"].begin(); it != root["elements"].end(); ++it)
    defs.emplace(it->first.as<std::string>(),
                 make_element(c, it->first.as<std::string>(), it->second, deflector, magnet));
  Ring ring;
  ring.reference = ref;
  ring.elements.push_back(Marker{"polarimeter"});
  expand(c, root["sequence"], defs, ring, 0);
  if (ring.circumference() <= 0) throw InputError(path + ": the ring has zero length");
  add_common_knobs(ring);
  double g0 = 0;
  for (const auto& el : ring.elements)
    if (const auto* q = std::get_if<Quadrupole>(&el)) g0 = std::max(g0, std::abs(q->gradient));
  ring.add_knob({"quadrupole.gradient", "T/m", g0, [](Ring& r, double v) {
                   for (auto& el : r.elements)
                     if (auto* q = std::get_if<Quadrupole>(&el)) q->gradient = (q->gradient < 0 ? -v : v);
                 }});
  ring.add_knob({"sextupole.strength", "T/m^2", 0.0, [](Ring& r, double v) {
                   for (auto& el : r.elements)
                     if (auto* q = std::get_if<Quadrupole>(&el)) q->sextupole = (q->gradient < 0 ? -v : v);
                 }});
  ring.prepare();
  return ring;
}
}  // namespace sextant
