#include "sextant/interchange/pals.hpp"
#include "sextant/interchange/lattice_export.hpp"

#include <algorithm>
#include <charconv>
#include <cctype>
#include <cstdlib>
#include <tuple>
#include <unordered_set>
#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"
#include "sextant/core/species.hpp"
#include "sextant/core/yaml_document.hpp"
#include "sextant/lattice/element_yaml.hpp"

namespace sextant {

std::string exact_number(double x) {
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, x);
  return std::string(b, r.ptr);
}

bool is_pals_document(const YAML::Node& root) { return root.IsMap() && root["PALS"]; }

namespace {

// ---------------------------------------------------------------------------------
// What sextant reads from, and writes to, the PALS groups of one element: the values
// in sextant's units and signs, each optional (absent from the file).
struct PalsValues {
  std::optional<double> length;
  std::optional<double> radius;      // BendP: radius_ref, 1/g_ref, length/angle_ref
  std::optional<double> e0;          // -En0: the deflecting field, towards the centre > 0 (V/m)
  std::optional<double> field_index; // En1 R / E0
  std::optional<double> bfield;      // Bn0 (T)
  std::optional<double> gradient;    // Bn1 (T/m)
  std::optional<double> sextupole;   // -Bn2/2 (T/m^2)
  std::optional<double> voltage;     // RFP.voltage (V)
  std::optional<double> harmonic;    // RFP.harmon
  std::optional<double> phase;       // sextant's phi_s (rad)
  bool bn0_from_g = true;            // BendP.Kn0_from_g_ref
};

// A controller's element pattern: alternatives ('|') of names in which '.' is any
// character and '.*' any run of them, '\\' escaping the next character; matched against
// the whole name. (std::regex is not used: it recurses, and a pattern from a file must
// not be able to exhaust the stack.)
class NamePattern {
 public:
  static std::optional<NamePattern> parse(const std::string& p) {
    NamePattern out;
    out.alts_.emplace_back();
    for (std::size_t i = 0; i < p.size(); ++i) {
      const char ch = p[i];
      auto& alt = out.alts_.back();
      if (ch == '\\') {
        if (i + 1 >= p.size()) return std::nullopt;
        alt.push_back({Lit, p[++i]});
      } else if (ch == '|') {
        out.alts_.emplace_back();
      } else if (ch == '.') {
        if (i + 1 < p.size() && p[i + 1] == '*') {
          alt.push_back({Star, 0});
          ++i;
        } else {
          alt.push_back({Any, 0});
        }
      } else if (std::string("[](){}+?^$*").find(ch) != std::string::npos) {
        return std::nullopt;
      } else {
        alt.push_back({Lit, ch});
      }
    }
    // Alternatives of plain characters go into a hash set: a pattern of 1e6 names over a
    // 99 000-element line was matched element by element against every alternative
    // (minutes; a 60 MB file, hours).
    std::vector<std::vector<Tok>> wild;
    for (auto& a : out.alts_) {
      bool literal = true;
      std::string text;
      for (const Tok& t : a) {
        literal = literal && t.kind == Lit;
        text += t.c;
      }
      if (literal)
        out.literals_.insert(text);
      else
        wild.push_back(std::move(a));
    }
    out.alts_ = std::move(wild);
    return out;
  }
  bool matches(const std::string& s) const {
    if (literals_.count(s)) return true;
    for (const auto& a : alts_)
      if (match(a, s)) return true;
    return false;
  }
  /// Alternatives with a wildcard: each is tried on every element (the literal names
  /// are one hash lookup).
  std::size_t wildcard_alternatives() const { return alts_.size(); }

 private:
  enum Kind { Lit, Any, Star };
  struct Tok {
    Kind kind;
    char c;
  };
  // Iterative wildcard matching (one backtrack point: the last star).
  static bool match(const std::vector<Tok>& t, const std::string& s) {
    std::size_t i = 0, j = 0, star = std::string::npos, mark = 0;
    while (i < s.size()) {
      if (j < t.size() && t[j].kind != Star && (t[j].kind == Any || t[j].c == s[i])) {
        ++i;
        ++j;
      } else if (j < t.size() && t[j].kind == Star) {
        star = j++;
        mark = i;
      } else if (star != std::string::npos) {
        j = star + 1;
        i = ++mark;
      } else {
        return false;
      }
    }
    while (j < t.size() && t[j].kind == Star) ++j;
    return j == t.size();
  }
  std::vector<std::vector<Tok>> alts_;
  std::unordered_set<std::string> literals_;
};

// The element kinds sextant models, each with the parameter groups it reads (one table:
// the kinds accepted, the groups each takes and the message that lists them).
const std::vector<std::pair<std::string, std::set<std::string>>>& modelled_kinds() {
  static const std::vector<std::pair<std::string, std::set<std::string>>> t = {
      {"Drift", {}},
      {"Bend", {"BendP", "MagneticMultipoleP", "ElectricMultipoleP"}},
      {"Quadrupole", {"MagneticMultipoleP"}},
      {"Sextupole", {"MagneticMultipoleP"}},
      {"RFCavity", {"RFP"}},
      {"Marker", {}},
      {"Instrument", {}},
      // TwissP and FloorP are read and not used: a ring's optics are periodic (sextant
      // computes them), and its floor coordinates do not enter the tracking.
      {"BeginningEle", {"ReferenceP", "TwissP", "FloorP"}}};
  return t;
}
const std::set<std::string>* groups_of(const std::string& kind) {
  for (const auto& [k, g] : modelled_kinds())
    if (k == kind) return &g;
  return nullptr;
}
// What a file may hold: the modelled element kinds and the structural ones.
const std::string& supported_kinds() {
  static const std::string s = [] {
    std::string t;
    for (const auto& [k, g] : modelled_kinds()) t += k + ", ";
    return t + "BeamLine, Lattice, Controller";
  }();
  return s;
}

// The PALS standard's own names that sextant knows (kinds, parameter groups, structural
// keys; the standard's text at kPalsRevision): keys sextant reads or refuses by name, which
// no extension label may cover. The modelled kinds and their groups come from
// modelled_kinds(); the list below holds the rest.
const std::vector<std::string>& pals_own_names() {
  static const std::vector<std::string> names = [] {
    std::set<std::string> n = {
        "ACKicker", "BeamBeam", "Converter", "CrabCavity", "EGun", "Feedback", "Fiducial", "FloorShift", "Foil",
        "Fork", "Girder", "Kicker", "Mask", "Match", "Multipole", "NullEle", "Octupole", "Patch", "Solenoid",
        "Taylor", "UnionEle", "Wiggler", "BeamLine", "Lattice", "Controller", "ApertureP", "BodyShiftP", "FloorP",
        "MetaP", "PatchP", "ReferenceChangeP", "SolenoidP", "TrackingP", "kind", "length", "name", "description",
        "inherit", "multipass", "repeat", "direction", "line", "use", "variables", "controls", "control_type",
        "branches", "facility", "version", "extension_labels", "authors", "notes", "reminders",
        "phase_space_coordinates", "periodic", "include", "load", "set", "sets", "constants", "expand_lattice"};
    for (const auto& [kind, groups] : modelled_kinds()) {
      n.insert(kind);
      n.insert(groups.begin(), groups.end());
    }
    return std::vector<std::string>(n.begin(), n.end());
  }();
  return names;
}

struct PalsReader {
  std::string path;
  Reference ref;
  PalsReferenceDefaults from_file;  // what the scenario left to the file's BeginningEle
  std::vector<std::pair<std::string, int>> origin;  // the file and line of each line of the text read
  StepperSettings defl, mag;
  std::map<std::string, YAML::Node> defs;  // facility-level named entries
  std::set<std::string> ext_names, ext_prefixes, ext_suffixes;
  std::vector<std::pair<std::string, YAML::Node>> controllers;
  bool reference_checked = false;
  int converted = 0;  // elements converted with `ref` so far

  std::string where(const YAML::Node& n) const {
    const int line = n.Mark().line;
    if (line >= 0 && static_cast<std::size_t>(line) < origin.size())
      return origin[line].first + ":" + std::to_string(origin[line].second);
    return path + ":" + std::to_string(line + 1);
  }
  [[noreturn]] void fail(const YAML::Node& n, const std::string& msg) const { throw InputError(where(n) + ": " + msg); }
  // Said to the user on standard error each time the file is read (never an answer).
  void notice(const YAML::Node& n, const std::string& msg) const { std::cerr << "sextant: " << where(n) << ": " << msg << "\n"; }

  bool is_extension(const std::string& key) const {
    // sextant's own keys are never another code's: a typo `sextant_p:` was skipped as foreign.
    if (key.rfind("sextant_", 0) == 0) return false;
    if (ext_names.count(key)) return true;
    for (const auto& p : ext_prefixes)
      if (key.rfind(p, 0) == 0) return true;
    for (const auto& s : ext_suffixes)
      if (key.size() >= s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0) return true;
    return false;
  }

  double number(const YAML::Node& v, const std::string& what) const {
    if (v.IsScalar()) {
      try {
        const double x = v.as<double>();
        if (std::isfinite(x)) return x;
      } catch (...) {
      }
    }
    fail(v, what + " expects a number, got '" + (v.IsScalar() ? v.Scalar() : std::string("a list or map")) +
                "' (sextant reads numbers; it does not evaluate PALS expressions)");
  }

  std::string text(const YAML::Node& v, const std::string& what) const {
    if (!v.IsScalar()) fail(v, what + " expects a string");
    return v.Scalar();
  }

  bool flag(const YAML::Node& v, const std::string& what) const {
    if (v.IsScalar() && (v.Scalar() == "true" || v.Scalar() == "True")) return true;
    if (v.IsScalar() && (v.Scalar() == "false" || v.Scalar() == "False")) return false;
    fail(v, what + " expects true or false");
  }

  // One element definition with its `inherit` chain resolved: the groups of the parent,
  // overridden key by key by the child's.
  YAML::Node resolve_inherit(const YAML::Node& def, int depth) const {
    if (depth > 16) fail(def, "'inherit' chain too deep");
    if (!def["inherit"]) return def;
    const std::string parent = text(def["inherit"], "'inherit'");
    auto it = defs.find(parent);
    if (it == defs.end()) fail(def["inherit"], "'inherit' names '" + parent + "', which the facility does not define");
    YAML::Node base = YAML::Clone(resolve_inherit(it->second, depth + 1));
    for (auto k = def.begin(); k != def.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (key == "inherit") continue;
      if (k->second.IsMap() && base[key] && base[key].IsMap()) {
        for (auto g = k->second.begin(); g != k->second.end(); ++g) base[key][g->first.Scalar()] = g->second;
      } else {
        base[key] = k->second;
      }
    }
    return base;
  }

  // ---- reference ---------------------------------------------------------------
  void check_reference(const YAML::Node& def) {
    const YAML::Node rp = def["ReferenceP"];
    if (!rp) return;
    if (!rp.IsMap()) fail(rp, "ReferenceP must be a map");
    for (auto k = rp.begin(); k != rp.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (key != "species_ref" && key != "pc_ref" && key != "E_tot_ref" && key != "time_ref")
        fail(k->first, "ReferenceP: unknown key '" + key + "' (species_ref, pc_ref, E_tot_ref, time_ref)");
    }
    // What the scenario left at its defaults, the file gives (before any element is
    // converted: the standard puts the BeginningEle first); what it set must agree.
    const auto adopt = [&](const YAML::Node& at, const Reference& r) {
      if (converted > 0)
        fail(at, "the BeginningEle that sets the reference must come before the elements");
      ref = r;
    };
    if (rp["species_ref"]) {
      std::string sp = text(rp["species_ref"], "species_ref");
      for (auto& ch : sp) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      if (sp != ref.species.name) {
        const Species* known = find_species(sp);
        if (!from_file.species || !known)
          fail(rp["species_ref"], "the lattice's reference species is '" + rp["species_ref"].Scalar() +
                                      "' but the scenario's is '" + ref.species.name + "' (" +
                                      (known ? "set species.name = " + sp
                                             : "sextant knows " + known_species_names(" and ") +
                                                   "; species.name = custom for another") +
                                      ")");
        adopt(rp["species_ref"], from_file.momentum ? Reference::magic(*known)
                                                    : Reference::with_momentum(*known, ref.p0_MeV));
      }
    }
    std::optional<double> file_pc;
    if (rp["pc_ref"]) file_pc = number(rp["pc_ref"], "pc_ref");
    if (rp["E_tot_ref"]) {
      const double e = number(rp["E_tot_ref"], "E_tot_ref"), m = ref.species.mass_MeV * 1e6;
      if (!(e > m)) fail(rp["E_tot_ref"], "E_tot_ref must exceed the rest energy " + exact_number(m) + " eV");
      const double p = std::sqrt(e * e - m * m);
      if (file_pc && std::fabs(*file_pc - p) > 1e-9 * p)
        fail(rp["E_tot_ref"], "pc_ref and E_tot_ref disagree");
      file_pc = p;
    }
    if (file_pc && from_file.momentum && *file_pc > 0) adopt(rp, Reference::with_momentum(ref.species, *file_pc * 1e-6));
    if (file_pc && std::fabs(*file_pc - ref.p0_MeV * 1e6) > 1e-9 * ref.p0_MeV * 1e6)
      fail(rp, "the lattice's reference momentum pc_ref = " + exact_number(*file_pc) +
                   " eV differs from the scenario's " + exact_number(ref.p0_MeV * 1e6) +
                   " eV (set reference.momentum = " + exact_number(*file_pc * 1e-6) + " MeV/c)");
    reference_checked = true;
  }

  // ---- the PALS groups of one element ------------------------------------------
  // Every key of a group must be one sextant reads, or one it accepts at its default.
  void check_keys(const YAML::Node& group, const std::string& gname, const std::set<std::string>& read,
                  const std::map<std::string, std::string>& at_default, const std::string& element,
                  const std::string& hint) const {
    if (!group.IsMap()) fail(group, "element '" + element + "': " + gname + " must be a map");
    for (auto k = group.begin(); k != group.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (read.count(key)) continue;
      auto d = at_default.find(key);
      if (d != at_default.end()) {
        const YAML::Node v = k->second;
        bool is_default = v.IsNull();
        if (!is_default && v.IsScalar()) {
          if (v.Scalar() == d->second) is_default = true;
          try {
            if (!is_default && v.as<double>() == validated_real(d->second)) is_default = true;
          } catch (...) {
          }
        }
        if (is_default) continue;
        fail(v, "element '" + element + "': " + gname + "." + key + " = " + (v.IsScalar() ? v.Scalar() : "...") +
                    " is not modelled by sextant (only its default " + d->second + " is accepted)" + hint);
      }
      // Multipole orders sextant does not model are accepted at zero.
      if ((gname == "MagneticMultipoleP" || gname == "ElectricMultipoleP") && k->second.IsScalar()) {
        bool zero = false;
        try {
          zero = k->second.as<double>() == 0.0;
        } catch (...) {
        }
        if (zero) continue;
      }
      std::string list;
      for (const auto& r : read) list += (list.empty() ? "" : ", ") + r;
      fail(k->first, "element '" + element + "': " + gname + "." + key + " is not modelled by sextant (it reads " +
                         (list.empty() ? std::string("none") : list) + ")" + hint);
    }
  }

  // A multipole component of order `n` of the group, in field units (T/m^n or V/m^(n+1)):
  // the field, normalized (K, magnetic only) or length-integrated form.
  std::optional<double> component(const YAML::Node& g, const std::string& letter, int n, double length,
                                  const std::string& element) const {
    if (!g) return std::nullopt;
    const std::string o = std::to_string(n);
    std::optional<double> v;
    int forms = 0;
    auto take = [&](const std::string& key, double scale, bool integrated) {
      if (!g[key]) return;
      ++forms;
      double x = number(g[key], element + " " + key) * scale;
      if (integrated) {
        if (!(length > 0))
          fail(g[key], "element '" + element + "': " + key + " on a zero length is a thin multipole, which sextant "
                                                             "does not model (its magnets are thick): give the element a length");
        x /= length;
      }
      v = x;
    };
    take(letter + "n" + o, 1.0, false);
    take(letter + "n" + o + "L", 1.0, true);
    if (letter == "B") {
      take("Kn" + o, ref.rigidity(), false);
      take("Kn" + o + "L", ref.rigidity(), true);
    }
    if (forms > 1) fail(g, "element '" + element + "': give one form of the order-" + o + " component");
    return v;
  }

  PalsValues values(const std::string& kind, const YAML::Node& def, const std::string& element) const {
    PalsValues v;
    double length = 0.0;
    if (def["length"]) {
      length = number(def["length"], "element '" + element + "' length");
      v.length = length;
    }
    const YAML::Node bend = def["BendP"], mm = def["MagneticMultipoleP"], em = def["ElectricMultipoleP"],
                     rf = def["RFP"];
    const std::string nofield = " (sextant's quadrupole has Bn1 and Bn2; its bends En0, En1 or Bn0)";
    if (kind == "Bend") {
      if (bend) {
        check_keys(bend, "BendP", {"angle_ref", "g_ref", "radius_ref", "Kn0_from_g_ref", "Bn0_ref"},
                   {{"e1", "0"},
                    {"e2", "0"},
                    {"tilt_ref", "0"},
                    {"h1", "0"},
                    {"h2", "0"},
                    {"edge1_int", "0"},
                    {"edge2_int", "0"},
                    {"ref_geometry", "ARC"},
                    {"multipole_geometry", "FOLLOWS_REF_GEOMETRY"}},
                   element, " (sextant's bends are sector bends on an arc)");
        if (bend["radius_ref"]) v.radius = number(bend["radius_ref"], element + " radius_ref");
        if (bend["g_ref"]) {
          const double g = number(bend["g_ref"], element + " g_ref");
          if (g == 0) fail(bend["g_ref"], "element '" + element + "': a Bend with g_ref = 0 (use a Drift)");
          if (v.radius && std::fabs(*v.radius - 1 / g) > 1e-12 * std::fabs(*v.radius))
            fail(bend["g_ref"], "element '" + element + "': g_ref and radius_ref disagree");
          if (!v.radius) v.radius = 1 / g;
        }
        if (bend["Bn0_ref"]) {
          const double b = number(bend["Bn0_ref"], element + " Bn0_ref");
          if (b == 0) fail(bend["Bn0_ref"], "element '" + element + "': Bn0_ref = 0");
          if (!v.radius) v.radius = ref.rigidity() / b;
        }
        if (bend["angle_ref"]) {
          const double a = number(bend["angle_ref"], element + " angle_ref");
          if (!(a > 0))
            fail(bend["angle_ref"], "element '" + element + "': sextant bends towards -x only (angle_ref > 0)");
          if (v.radius && v.length) {
            if (std::fabs(*v.length / *v.radius - a) > 1e-12 * a)
              fail(bend["angle_ref"], "element '" + element + "': angle_ref, length and radius disagree");
          } else if (v.radius) {
            v.length = a * *v.radius;
          } else if (v.length) {
            v.radius = *v.length / a;
          }
        }
        if (bend["Kn0_from_g_ref"]) {
          try {
            v.bn0_from_g = bend["Kn0_from_g_ref"].as<bool>();
          } catch (...) {
            fail(bend["Kn0_from_g_ref"], "Kn0_from_g_ref expects true or false");
          }
        }
      }
      if (v.radius && !(*v.radius > 0))
        fail(def, "element '" + element + "': sextant bends towards -x only (radius > 0)");
      if (mm) {
        check_keys(mm, "MagneticMultipoleP", {"Bn0", "Kn0", "Bn0L", "Kn0L"}, {}, element, nofield);
        v.bfield = component(mm, "B", 0, length, element);
      }
      if (!v.bfield && v.bn0_from_g && v.radius) v.bfield = ref.rigidity() / *v.radius;
      if (em) {
        check_keys(em, "ElectricMultipoleP", {"En0", "En0L", "En1", "En1L"}, {}, element, nofield);
        if (auto e = component(em, "E", 0, length, element)) v.e0 = -*e;
        if (auto e1 = component(em, "E", 1, length, element)) {
          if (!v.e0 || *v.e0 == 0 || !v.radius)
            fail(em, "element '" + element + "': En1 needs En0 and the bend radius (n = En1 R / E0)");
          v.field_index = *e1 * *v.radius / *v.e0;
        } else if (v.e0) {
          v.field_index = 0.0;
        }
      }
    } else if (kind == "Quadrupole" || kind == "Sextupole") {
      if (mm) {
        check_keys(mm, "MagneticMultipoleP", {"Bn1", "Kn1", "Bn1L", "Kn1L", "Bn2", "Kn2", "Bn2L", "Kn2L"}, {}, element,
                   nofield);
        v.gradient = component(mm, "B", 1, length, element);
        if (auto b2 = component(mm, "B", 2, length, element)) v.sextupole = -0.5 * *b2;
      }
    } else if (kind == "RFCavity") {
      if (rf) {
        check_keys(rf, "RFP", {"voltage", "harmon", "phase", "zero_phase"},
                   {{"gradient", "0"},
                    {"multipass_phase", "0"},
                    {"cavity_type", "STANDING_WAVE"},
                    {"num_cells", "null"},
                    {"L_active", "L"},
                    {"dE_ref", "0"},
                    {"frequency", "null"}},
                   element, " (sextant's cavity is thin: voltage, harmon, phase)");
        if (rf["voltage"]) v.voltage = number(rf["voltage"], element + " voltage");
        if (rf["harmon"]) v.harmonic = number(rf["harmon"], element + " harmon");
        std::string zero = "ACCELERATING";
        if (rf["zero_phase"]) zero = text(rf["zero_phase"], "zero_phase");
        double offset = 0;
        if (zero == "BELOW_TRANSITION") {
          offset = 0.0;
        } else if (zero == "ABOVE_TRANSITION") {
          offset = constants::pi;
        } else if (zero == "ACCELERATING") {
          offset = 0.5 * constants::pi;
        } else {
          fail(rf["zero_phase"], "zero_phase expects ACCELERATING, BELOW_TRANSITION or ABOVE_TRANSITION");
        }
        if (rf["phase"]) v.phase = offset + constants::two_pi * number(rf["phase"], element + " phase");
      }
    }
    return v;
  }

  // ---- one element --------------------------------------------------------------
  // nullopt for a BeginningEle (it only checks the reference).
  std::optional<Element> element(const std::string& name, const YAML::Node& raw) {
    if (!raw.IsMap()) fail(raw, "element '" + name + "' must be a map with a 'kind'");
    const YAML::Node def = resolve_inherit(raw, 0);
    if (!def["kind"]) fail(raw, "element '" + name + "' has no 'kind'");
    const std::string kind = text(def["kind"], "kind");
    if (kind == "Lattice" || kind == "Controller")
      fail(def["kind"], "'" + name + "' is a " + kind + ", not an element: a BeamLine's line holds elements and BeamLines (" +
                            (kind == "Lattice" ? "a Lattice is chosen with 'use: " + name + "'"
                                               : "a Controller sets element parameters from the facility list") +
                            ")");
    const std::set<std::string>* groups = groups_of(kind);
    if (!groups) {
      if (is_extension(kind)) fail(def["kind"], "element '" + name + "': kind '" + kind +
                                                    "' is an extension sextant cannot model (it models " +
                                                    supported_kinds() + ")");
      fail(def["kind"], "element '" + name + "': kind '" + kind + "' is not supported (sextant models " +
                            supported_kinds() + ")");
    }
    for (auto k = def.begin(); k != def.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (key == "kind" || key == "length" || key == "sextant_P" || key == "name" || key == "description") continue;
      if ((*groups).count(key)) continue;
      if (is_extension(key)) continue;  // another code's data: not ours to read
      std::string list = "length";
      for (const auto& g : (*groups)) list += ", " + g;
      fail(k->first, "element '" + name + "' (" + kind + "): '" + key + "' is not modelled by sextant (" + kind +
                         " reads " + list + ")");
    }
    if (kind == "BeginningEle") {
      check_reference(def);
      return std::nullopt;
    }
    ++converted;
    const PalsValues v = values(kind, def, name);
    if (const YAML::Node ext = def["sextant_P"]) {
      Element e = read_element_definition(path, name, ext, defl, mag);
      check_agreement(name, kind, def, v, e);
      return e;
    }
    return from_values(name, kind, def, v);
  }

  Element from_values(const std::string& name, const std::string& kind, const YAML::Node& def,
                      const PalsValues& v) const {
    auto need = [&](const std::optional<double>& x, const std::string& what) {
      if (!x) fail(def, "element '" + name + "' (" + kind + ") needs " + what);
      return *x;
    };
    auto set = [&](Element& e, const std::string& p, double x) {
      try {
        set_param(e, p, x);
      } catch (const InputError& err) {
        fail(def, err.what());
      }
    };
    Element e;
    if (kind == "Drift") {
      e = make_element("drift", name);
      set(e, "steps", mag.steps);
      set(e, "stages", mag.stages);
      set(e, "length", need(v.length, "a length > 0"));
    } else if (kind == "Bend") {
      const double length = need(v.length, "a length (or angle_ref with the radius)");
      const double radius = need(v.radius, "BendP.radius_ref, g_ref, Bn0_ref or angle_ref");
      const bool magnetic = v.bfield && *v.bfield != 0.0;
      if (magnetic) {
        e = make_element("sector_dipole", name);
        set(e, "steps", defl.steps);
        set(e, "stages", defl.stages);
        set(e, "length", length);
        set(e, "radius", radius);
        set(e, "field", *v.bfield);
        if (v.e0) {
          if (v.field_index && std::fabs(*v.field_index - 1.0) > 1e-12)
            fail(def, "element '" + name + "': a magnetic Bend's electric field is cylindrical in sextant (En1 = E0/R, "
                                           "field index 1)");
          set(e, "electric_field", *v.e0);
        }
      } else {
        if (!v.e0 || *v.e0 == 0.0)
          fail(def, "element '" + name + "': a Bend needs a bending field: MagneticMultipoleP.Bn0 (or Kn0_from_g_ref) "
                                         "or ElectricMultipoleP.En0");
        e = make_element("deflector", name);
        set(e, "steps", defl.steps);
        set(e, "stages", defl.stages);
        set(e, "length", length);
        set(e, "radius", radius);
        set(e, "field", *v.e0);
        set(e, "field_index", *v.field_index);
      }
    } else if (kind == "Quadrupole" || kind == "Sextupole") {
      e = make_element("quadrupole", name);
      set(e, "steps", mag.steps);
      set(e, "stages", mag.stages);
      set(e, "length", need(v.length, "a length > 0 (sextant's multipoles are thick)"));
      set(e, "gradient", v.gradient.value_or(0.0));
      set(e, "sextupole", v.sextupole.value_or(0.0));
    } else if (kind == "RFCavity") {
      if (v.length && *v.length != 0.0)
        fail(def, "element '" + name + "': sextant's RF cavity is thin (length 0); put drifts around it");
      e = make_element("rf_cavity", name);
      set(e, "voltage", need(v.voltage, "RFP.voltage"));
      set(e, "harmonic", need(v.harmonic, "RFP.harmon (RFP.frequency is not read: give the harmonic number)"));
      if (v.phase) set(e, "phase", *v.phase);
    } else if (kind == "Marker" || kind == "Instrument") {
      if (v.length && *v.length != 0.0) fail(def, "element '" + name + "': a " + kind + " has length 0 in sextant");
      e = make_element(kind == "Marker" ? "marker" : "monitor", name);
    }
    const std::string why = element_problem(e);
    if (!why.empty()) fail(def, why);
    return e;
  }

  // With a sextant_P group the element is sextant's; the PALS values given must say the same.
  void check_agreement(const std::string& name, const std::string& kind, const YAML::Node& def, const PalsValues& v,
                       const Element& e) const {
    // The PALS kinds a sextant_P type may be given as (one handler per type).
    using Kinds = std::set<std::string>;
    const Kinds kinds = std::visit(ElementVisitor{
                                       [](const Drift&) { return Kinds{"Drift"}; },
                                       [](const Deflector&) { return Kinds{"Bend"}; },
                                       [](const SectorDipole&) { return Kinds{"Bend"}; },
                                       [](const Quadrupole&) { return Kinds{"Quadrupole", "Sextupole"}; },
                                       [](const RFCavity&) { return Kinds{"RFCavity"}; },
                                       [](const Marker&) { return Kinds{"Marker"}; },
                                       [](const Monitor&) { return Kinds{"Instrument"}; },
                                   },
                                   e);
    const std::string type = element_kind(e);
    if (!kinds.count(kind))
      fail(def["kind"], "element '" + name + "': kind " + kind + " does not match sextant_P.type " + type);
    auto agree = [&](const std::optional<double>& pals, double ours, const std::string& what) {
      if (!pals) return;
      const double tol = 1e-12 * std::max(std::fabs(ours), std::fabs(*pals)) + 1e-300;
      if (!(std::fabs(*pals - ours) <= tol))
        fail(def, "element '" + name + "': the PALS value of " + what + " (" + exact_number(*pals) +
                      ") disagrees with sextant_P (" + exact_number(ours) +
                      "): edit both, or remove sextant_P to read the PALS groups alone");
    };
    agree(v.length, element_length(e) - (type == "deflector" && std::get<Deflector>(e).edge == EdgeModel::Soft
                                             ? std::get<Deflector>(e).fringe_length
                                             : 0.0),
          "the length");
    // One handler per type (no catch-all: a new type must say what its PALS groups hold).
    std::visit(ElementVisitor{
                   [&](const Deflector& d) {
                     agree(v.radius, d.radius, "the radius");
                     agree(v.e0, std::isnan(d.field) ? ref.electric_rigidity() / d.radius : d.field,
                           "-En0 (the field E0)");
                     agree(v.field_index, d.field_index, "the field index En1 R/E0");
                     if (v.bfield && *v.bfield != 0.0)
                       fail(def, "element '" + name +
                                     "': a deflector has no magnetic field (set BendP.Kn0_from_g_ref: false)");
                   },
                   [&](const SectorDipole& s) {
                     agree(v.radius, s.radius, "the radius");
                     agree(v.bfield, std::isnan(s.field) ? ref.rigidity() / s.radius : s.field, "Bn0");
                     agree(v.e0, s.electric_field, "-En0");
                   },
                   [&](const Quadrupole& q) {
                     agree(v.gradient, q.gradient, "Bn1 (the gradient)");
                     agree(v.sextupole, q.sextupole, "-Bn2/2 (the sextupole strength)");
                   },
                   [&](const RFCavity& r) {
                     agree(v.voltage, r.voltage, "the voltage");
                     agree(v.harmonic, r.harmonic, "harmon");
                     if (v.phase && !std::isnan(r.phase) && std::fabs(*v.phase - r.phase) > 1e-12)
                       fail(def, "element '" + name + "': RFP.phase disagrees with sextant_P.phase");
                   },
                   [](const Drift&) {},  // the length alone, above
                   [](const Marker&) {},
                   [](const Monitor&) {},
               },
               e);
  }

  // ---- lines --------------------------------------------------------------------
  void expand(const YAML::Node& line_def, const std::string& line_name, std::vector<Element>& out, int depth) {
    if (depth > 16) fail(line_def, "BeamLine '" + line_name + "' nested too deeply");
    const YAML::Node line = line_def["line"];
    if (!line || !line.IsSequence()) fail(line_def, "BeamLine '" + line_name + "' needs 'line' (a list)");
    for (auto k = line_def.begin(); k != line_def.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (key == "multipass")
        fail(k->first, "BeamLine '" + line_name + "': multipass lines are not modelled by sextant (one pass per turn)");
      if (key != "kind" && key != "line" && key != "periodic" && !is_extension(key))
        fail(k->first, "BeamLine '" + line_name + "': '" + key +
                           "' is not supported (a BeamLine has kind, line and periodic)");
    }
    if (line_def["periodic"]) flag(line_def["periodic"], "'periodic'");
    for (const auto& item : line) {
      std::string name;
      YAML::Node body;
      long repeat = 1;
      if (item.IsScalar()) {
        name = item.Scalar();
      } else if (item.IsMap() && item.size() == 1) {
        name = item.begin()->first.Scalar();
        body = item.begin()->second;
        if (!body.IsMap()) fail(item, "line entry '" + name + "' must be a name or NAME: {...}");
        if (body["repeat"]) {
          // A negative count repeats the item in reverse order (the standard's
          // "Repetition"; the elements' own orientation is kept, not reversed).
          const double r = number(body["repeat"], "'repeat'");
          if (r != std::floor(r) || r == 0 || std::fabs(r) > static_cast<double>(kMaxRingElements))
            fail(body["repeat"], "'repeat' expects a non-zero integer from -" + std::to_string(kMaxRingElements) +
                                     " to " + std::to_string(kMaxRingElements));
          repeat = static_cast<long>(r);
        }
        if (body["direction"] && number(body["direction"], "'direction'") != 1.0)
          fail(body["direction"], "line entry '" + name + "': sextant tracks lines forward only (direction 1)");
      } else {
        fail(item, "a line entry is an element name or NAME: {...}");
      }
      // What the entry is: an inline definition, or a reference (possibly repeated).
      YAML::Node def;
      if (body && (body["kind"] || body["inherit"])) {
        def = YAML::Node(YAML::NodeType::Map);
        for (auto k = body.begin(); k != body.end(); ++k)
          if (k->first.Scalar() != "repeat" && k->first.Scalar() != "direction") def[k->first.Scalar()] = k->second;
        def = resolve_inherit(def, 0);
      } else {
        if (body)
          for (auto k = body.begin(); k != body.end(); ++k)
            if (k->first.Scalar() != "repeat" && k->first.Scalar() != "direction")
              fail(k->first, "line entry '" + name + "': '" + k->first.Scalar() +
                                 "' (a reference takes repeat; a definition needs kind)");
        auto it = defs.find(name);
        if (it == defs.end()) fail(item, "line entry '" + name + "' is not defined in the facility");
        def = resolve_inherit(it->second, 0);
      }
      const std::string kind = def["kind"] && def["kind"].IsScalar() ? def["kind"].Scalar() : "";
      std::vector<Element> one;
      if (kind == "BeamLine") {
        expand(def, name, one, depth + 1);
      } else {
        if (auto e = element(name, def)) one.push_back(*e);
      }
      // (out already holds what this line expanded so far: counting it twice refused a
      // 150 001-element ring as "more than 200000")
      if (repeat < 0) {
        std::reverse(one.begin(), one.end());
        repeat = -repeat;
      }
      if (static_cast<double>(out.size()) + static_cast<double>(repeat) * static_cast<double>(one.size()) >
          static_cast<double>(kMaxRingElements))
        fail(item, "the ring would have more than " + std::to_string(kMaxRingElements) + " elements");
      for (long r = 0; r < repeat; ++r) out.insert(out.end(), one.begin(), one.end());
    }
  }

  // ---- controllers ----------------------------------------------------------------
  // "c * var", "var * c", "var", "-var", "-c * var" -> c
  std::optional<double> coefficient(std::string ex, const std::string& var) const {
    std::string s;
    for (char ch : ex)
      if (!std::isspace(static_cast<unsigned char>(ch))) s += ch;
    double sign = 1;
    if (!s.empty() && s[0] == '-') {
      sign = -1;
      s = s.substr(1);
    } else if (!s.empty() && s[0] == '+') {
      s = s.substr(1);
    }
    if (s == var) return sign;
    const auto star = s.find('*');
    if (star == std::string::npos || s.find('*', star + 1) != std::string::npos) return std::nullopt;
    std::string a = s.substr(0, star), b = s.substr(star + 1);
    if (b != var) std::swap(a, b);
    if (b != var) return std::nullopt;
    char* end = nullptr;
    const double c = std::strtod(a.c_str(), &end);
    if (a.empty() || end != a.c_str() + a.size() || !std::isfinite(c)) return std::nullopt;
    return sign * c;
  }

  void add_controller(Ring& ring, const std::string& name, const YAML::Node& def) const {
    for (auto k = def.begin(); k != def.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (key != "kind" && key != "variables" && key != "controls" && key != "control_type" && !is_extension(key))
        fail(k->first, "Controller '" + name + "': '" + key + "' is not supported (kind, variables, controls, "
                                                              "control_type)");
    }
    if (def["control_type"] && text(def["control_type"], "control_type") != "ABSOLUTE")
      fail(def["control_type"], "Controller '" + name + "': sextant reads ABSOLUTE controllers only");
    const YAML::Node vars = def["variables"];
    if (!vars || !vars.IsMap() || vars.size() != 1)
      fail(def, "Controller '" + name + "': sextant reads controllers of one variable (variables: {NAME: value})");
    const std::string var = vars.begin()->first.Scalar();
    const double value = number(vars.begin()->second, "Controller '" + name + "' variable '" + var + "'");
    const YAML::Node controls = def["controls"];
    if (!controls || !controls.IsSequence() || controls.size() == 0)
      fail(def, "Controller '" + name + "' needs 'controls' (a list of {parameter, expression})");
    std::vector<KnobBinding> bindings;
    std::string unit;
    for (const auto& c : controls) {
      if (!c.IsMap() || !c["parameter"] || !c["expression"])
        fail(c, "Controller '" + name + "': a control is {parameter: PATTERN>Group.param, expression: ...}");
      const std::string param = text(c["parameter"], "parameter");
      const auto gt = param.rfind('>');
      const auto dot = param.rfind('.');
      if (gt == std::string::npos || dot == std::string::npos || dot < gt)
        fail(c["parameter"], "Controller '" + name + "': parameter '" + param + "' is not PATTERN>Group.param");
      const std::string pattern = param.substr(0, gt), group = param.substr(gt + 1, dot - gt - 1),
                        key = param.substr(dot + 1);
      const auto coef = coefficient(text(c["expression"], "expression"), var);
      if (!coef)
        fail(c["expression"], "Controller '" + name + "': sextant reads expressions 'c * " + var + "' (got '" +
                                  c["expression"].Scalar() + "')");
      // The sextant parameter and its factor per unit of the PALS parameter.
      std::string target;
      double scale = 1;
      bool integrated = false;
      const double brho = ref.rigidity();
      const std::map<std::string, std::tuple<std::string, double, bool>> map = {
          {"MagneticMultipoleP.Bn1", {"gradient", 1.0, false}},   {"MagneticMultipoleP.Kn1", {"gradient", brho, false}},
          {"MagneticMultipoleP.Bn1L", {"gradient", 1.0, true}},   {"MagneticMultipoleP.Kn1L", {"gradient", brho, true}},
          {"MagneticMultipoleP.Bn2", {"sextupole", -0.5, false}}, {"MagneticMultipoleP.Kn2", {"sextupole", -0.5 * brho, false}},
          {"MagneticMultipoleP.Bn2L", {"sextupole", -0.5, true}}, {"MagneticMultipoleP.Kn2L", {"sextupole", -0.5 * brho, true}},
          {"RFP.voltage", {"voltage", 1.0, false}}};
      auto m = map.find(group + "." + key);
      if (m == map.end()) {
        std::string list;
        for (const auto& [k, _] : map) list += (list.empty() ? "" : ", ") + k;
        fail(c["parameter"], "Controller '" + name + "': sextant cannot drive " + group + "." + key + " (it drives " +
                                 list + ")");
      }
      std::tie(target, scale, integrated) = m->second;
      const std::optional<NamePattern> re = NamePattern::parse(pattern);
      if (!re)
        fail(c["parameter"], "Controller '" + name + "': pattern '" + pattern +
                                 "': sextant reads patterns of names with '.', '.*', '|' and '\\' escapes");
      // Wildcard alternatives cost (alternatives x elements x name length): bounded.
      if (static_cast<double>(re->wildcard_alternatives()) * static_cast<double>(ring.elements.size()) > 1e8)
        fail(c["parameter"], "Controller '" + name + "': pattern with " + std::to_string(re->wildcard_alternatives()) +
                                 " wildcard alternatives over " + std::to_string(ring.elements.size()) +
                                 " elements: more than 1e8 matches to try (list the names, or use fewer wildcards)");
      std::size_t matched = 0;
      for (std::size_t i = 0; i < ring.elements.size(); ++i) {
        const Element& e = ring.elements[i];
        if (!re->matches(element_name(e))) continue;
        bool has = false;
        for (const auto& s : element_params(e))
          if (s.name == target) {
            has = true;
            if (unit.empty()) unit = s.unit;
          }
        if (!has)
          fail(c["parameter"], "Controller '" + name + "': element '" + element_name(e) + "' (" + element_kind(e) +
                                   ") has no " + group + "." + key);
        double f = *coef * scale;
        if (integrated) f /= element_length(e);
        bindings.push_back({i, target, f});
        ++matched;
      }
      if (matched == 0) fail(c["parameter"], "Controller '" + name + "': pattern '" + pattern + "' matches no element");
    }
    // ABSOLUTE: the controller sets what it drives.
    for (const auto& b : bindings) {
      try {
        set_param(ring.elements[b.element], b.param, b.factor * value);
      } catch (const InputError& err) {
        fail(def, "Controller '" + name + "': " + err.what());
      }
    }
    // A built-in knob's name is taken only by a Controller that drives what it drives (the
    // family knobs sextant's own export writes); one called imperfections.vertical_field
    // turned --set ring.imperfections.vertical_field into a quadrupole gradient.
    for (const auto& k : ring.knobs()) {
      if (k.name != name) continue;
      std::set<std::string> built_in, own;
      for (const auto& b : k.bindings) built_in.insert(b.element == kRingParameter ? "the ring's " + b.param : b.param);
      for (const auto& b : bindings) own.insert(b.param);
      if (built_in != own) {
        std::string what;
        for (const auto& w : built_in) what += (what.empty() ? "" : ", ") + w;
        fail(def, "Controller '" + name + "' has the name of a built-in knob of sextant (which sets " + what +
                      "): name it otherwise");
      }
    }
    ring.add_knob(name, unit, bindings);
  }

  Ring read(const YAML::Node& root) {
    for (auto k = root.begin(); k != root.end(); ++k)
      if (k->first.Scalar() != "PALS") fail(k->first, "unknown top-level key '" + k->first.Scalar() + "' (a PALS file has PALS)");
    const YAML::Node pals = root["PALS"];
    if (!pals.IsMap()) fail(pals, "PALS must be a map with 'facility'");
    for (auto k = pals.begin(); k != pals.end(); ++k) {
      const std::string key = k->first.Scalar();
      if (key == "load")
        fail(k->first, "PALS: 'load' (joining several PALS documents) is not read by sextant: give one file, "
                       "which may 'include' others");
      if (key == "include")
        fail(k->first, "PALS: 'include' must stand on a line of its own in block-style YAML (sextant splices "
                       "the file there)");
      if (key == "authors" || key == "notes" || key == "reminders") {
        // Prose: lists. Reminders are printed each time the file is read, as the standard asks.
        const YAML::Node list = k->second;  // (the iterator's pair is a temporary: hold the node)
        if (!list.IsSequence()) fail(list, "PALS: '" + key + "' expects a list");
        if (key == "reminders")
          for (const auto& r : list) notice(r, "PALS reminder: " + (r.IsScalar() ? r.Scalar() : "(not text)"));
        continue;
      }
      if (key == "phase_space_coordinates") {
        // The coordinates of particle data, which a lattice sextant reads does not hold.
        const std::string c = text(k->second, "phase_space_coordinates");
        if (c != "ANGLE_AND_ENERGY" && c != "ANGLE_AND_MOMENTUM" && c != "KINETIC_AND_ENERGY" &&
            c != "KINETIC_AND_MOMENTUM" && c != "standard")
          fail(k->second, "phase_space_coordinates expects ANGLE_AND_ENERGY, ANGLE_AND_MOMENTUM, "
                          "KINETIC_AND_ENERGY or KINETIC_AND_MOMENTUM");
        continue;
      }
      if (key != "version" && key != "facility" && key != "extension_labels")
        fail(k->first, "PALS: '" + key + "' is not supported (version, authors, notes, reminders, "
                       "phase_space_coordinates, extension_labels, facility)");
    }
    if (const YAML::Node labels = pals["extension_labels"]) {
      if (!labels.IsMap()) fail(labels, "extension_labels must be a map");
      for (auto k = labels.begin(); k != labels.end(); ++k) {
        const std::string key = k->first.Scalar();
        std::set<std::string>* into = key == "names" ? &ext_names
                                      : key == "prefixes" ? &ext_prefixes
                                      : key == "suffixes" ? &ext_suffixes
                                                          : nullptr;
        if (!into) fail(k->first, "extension_labels: '" + key + "' (names, prefixes, suffixes)");
        if (!k->second.IsMap()) fail(k->second, "extension_labels." + key + " must be a map");
        for (auto l = k->second.begin(); l != k->second.end(); ++l) {
          const std::string label = l->first.Scalar();
          // A label must not cover the standard's own names: prefix "" made ApertureP,
          // SolenoidP and multipass vanish, suffix P every group (all with exit 0).
          if (label.empty()) fail(l->first, "extension_labels." + key + ": an empty label would cover every key");
          for (const std::string& n : pals_own_names()) {
            const bool covers = key == "names"      ? n == label
                                : key == "prefixes" ? n.rfind(label, 0) == 0
                                                    : n.size() >= label.size() &&
                                                          n.compare(n.size() - label.size(), label.size(), label) == 0;
            if (covers)
              fail(l->first, "extension_labels." + key + ": '" + label + "' would cover PALS's own '" + n +
                                 "' (an extension label marks another code's keys only)");
          }
          into->insert(label);
        }
      }
    }
    const YAML::Node facility = pals["facility"];
    if (!facility || !facility.IsSequence()) fail(pals, "PALS needs 'facility' (a list)");
    std::optional<YAML::Node> use;
    std::vector<std::string> order;
    for (const auto& item : facility) {
      if (!item.IsMap() || item.size() != 1) {
        if (item.IsMap() && item["extension"]) continue;  // facility-level extension data
        fail(item, "a facility entry is NAME: {...} or use: NAME");
      }
      const std::string key = item.begin()->first.Scalar();
      if (key == "use") {
        if (use) fail(item, "more than one 'use' (several root lattices): sextant builds one ring");
        use = item.begin()->second;
        continue;
      }
      if (key == "include")
        fail(item, "'include' must stand on a line of its own in block-style YAML (sextant splices the file there)");
      // Commands that would change what sextant reads: refused, never skipped.
      if (key == "set" || key == "sets")
        fail(item, "'" + key + "' (a parameter set command) is not applied by sextant: write the value into the "
                                "element's definition");
      if (key == "constants" || key == "variables")
        fail(item, "'" + key + "' (names for expressions) is not read: sextant reads numbers, not PALS expressions");
      if (key == "expand_lattice") fail(item, "'expand_lattice' is not supported (sextant expands once, at the end)");
      if (defs.count(key)) fail(item, "'" + key + "' is defined twice");
      defs[key] = item.begin()->second;
      order.push_back(key);
    }
    // Without `use`, the last Lattice is the one built (the standard's "use Statement").
    std::string top;
    if (use) {
      top = text(*use, "use");
    } else {
      for (const auto& name : order)
        if (defs[name].IsMap() && defs[name]["kind"] && defs[name]["kind"].IsScalar() &&
            defs[name]["kind"].Scalar() == "Lattice")
          top = name;
      if (top.empty()) fail(facility, "the facility has no Lattice and no 'use: NAME' (the lattice or line to build)");
    }
    auto it = defs.find(top);
    if (it == defs.end()) fail(*use, "'use' names '" + top + "', which the facility does not define");
    YAML::Node line_def = it->second;
    std::string line_name = top;
    std::optional<YAML::Node> branch_periodic;  // a branch's own periodic overrides its root BeamLine's
    const std::string kind = line_def["kind"] && line_def["kind"].IsScalar() ? line_def["kind"].Scalar() : "";
    if (kind == "Lattice") {
      const YAML::Node br = line_def["branches"];
      if (!br || !br.IsSequence() || br.size() != 1)
        fail(line_def, "Lattice '" + top + "': sextant tracks one ring (exactly one branch)");
      const YAML::Node b = br[0];
      if (b.IsScalar()) {
        line_name = b.Scalar();
        auto l = defs.find(line_name);
        if (l == defs.end()) fail(b, "branch '" + line_name + "' is not defined in the facility");
        line_def = l->second;
      } else if (b.IsMap() && b.size() == 1 && b.begin()->second.IsMap() && !b.begin()->second["kind"]) {
        // A named branch with its parameters: its root BeamLine is `inherit` or its name.
        line_name = b.begin()->first.Scalar();
        const YAML::Node p = b.begin()->second;
        for (auto k = p.begin(); k != p.end(); ++k)
          if (k->first.Scalar() != "inherit" && k->first.Scalar() != "periodic" && !is_extension(k->first.Scalar()))
            fail(k->first, "branch '" + line_name + "': '" + k->first.Scalar() +
                               "' is not supported (a branch has inherit and periodic)");
        const std::string root_line = p["inherit"] ? text(p["inherit"], "'inherit'") : line_name;
        auto l = defs.find(root_line);
        if (l == defs.end()) fail(p["inherit"] ? p["inherit"] : b, "branch '" + line_name + "': BeamLine '" +
                                                                       root_line + "' is not defined in the facility");
        line_def = l->second;
        if (p["periodic"]) branch_periodic = p["periodic"];
      } else if (b.IsMap() && b.size() == 1) {
        line_name = b.begin()->first.Scalar();
        line_def = b.begin()->second;
      } else {
        fail(b, "a branch is a BeamLine name, NAME: {inherit: LINE, periodic: true} or "
                "NAME: {kind: BeamLine, line: [...]}");
      }
    } else if (kind != "BeamLine") {
      fail(*use, "'use' must name a Lattice or a BeamLine ('" + top + "' is " + (kind.empty() ? "no kind" : kind) + ")");
    }
    if (!line_def.IsMap() || !line_def["kind"] || line_def["kind"].Scalar() != "BeamLine")
      fail(line_def, "branch '" + line_name + "' must be a BeamLine");
    // PALS's default is a single-pass line; sextant always closes the line into a ring.
    const YAML::Node periodic_at = branch_periodic ? *branch_periodic : line_def["periodic"];
    if (!periodic_at || !flag(periodic_at, "'periodic'"))
      notice(periodic_at ? periodic_at : line_def,
             "branch '" + line_name + "' is not marked 'periodic: true' (PALS's default is a single-pass line); "
             "sextant tracks it as one turn of a ring");
    Ring ring;
    std::vector<Element> els;
    expand(line_def, line_name, els, 0);
    ring.reference = ref;  // the scenario's, or where it left them, the file's
    const bool has_polarimeter =
        !els.empty() && std::holds_alternative<Marker>(els.front()) && element_name(els.front()) == "polarimeter";
    if (!has_polarimeter) ring.elements.push_back(Marker{"polarimeter"});
    ring.elements.insert(ring.elements.end(), els.begin(), els.end());
    if (ring.circumference() <= 0) throw InputError(path + ": the ring has zero length");
    add_standard_knobs(ring);
    for (const auto& name : order) {
      const YAML::Node d = defs[name];
      if (d.IsMap() && d["kind"] && d["kind"].IsScalar() && d["kind"].Scalar() == "Controller")
        add_controller(ring, name, d);
    }
    ring.prepare();
    return ring;
  }
};

// ---------------------------------------------------------------------------------
// Writing.
std::string key_text(const std::string& s) {
  bool plain = !s.empty() && !std::isdigit(static_cast<unsigned char>(s[0]));
  for (char ch : s)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '-')) plain = false;
  if (plain && s != "true" && s != "false" && s != "null" && s != "yes" && s != "no") return s;
  std::string q = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') q += '\\';
    q += ch;
  }
  return q + "\"";
}

std::string pattern_escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    if (std::string("\\^$.|?*+()[]{}").find(ch) != std::string::npos) out += '\\';
    out += ch;
  }
  return out;
}

// The PALS groups of one element, as lines at the element's indentation + 2.
void write_groups(std::ostringstream& o, const Element& e, const Reference& ref, const std::string& ind) {
  auto num = [](double x) { return exact_number(x); };
  std::visit(
      ElementVisitor{
          [&](const Drift& d) { o << ind << "kind: Drift\n" << ind << "length: " << num(d.length) << "\n"; },
          [&](const Deflector& d) {
            const double e0 = std::isnan(d.field) ? ref.electric_rigidity() / d.radius : d.field;
            o << ind << "kind: Bend\n"
              << ind << "length: " << num(d.length) << "  # angle " << num(d.length / d.radius) << " rad\n"
              << ind << "BendP:\n"
              << ind << "  radius_ref: " << num(d.radius) << "\n"
              << ind << "  Kn0_from_g_ref: false  # electric: no magnetic bend field\n"
              << ind << "ElectricMultipoleP:\n"
              << ind << "  En0: " << num(-e0) << "  # E_x on the reference orbit (V/m)\n"
              << ind << "  En1: " << num(d.field_index * e0 / d.radius)
              << "  # dE_x/dx = n E0/R (V/m^2); the field is E_r = -E0 (R/r)^n exactly (sextant_P)\n";
            if (d.edge == EdgeModel::Soft)
              o << ind << "# soft edges: sin^2 ramps of " << num(d.fringe_length)
                << " m centred on the body's ends reach half that into each neighbour (sextant_P);\n"
                << ind << "# a code reading the PALS groups alone sees hard edges and a ring shorter by the ramps\n";
          },
          [&](const SectorDipole& s) {
            const double b = std::isnan(s.field) ? ref.rigidity() / s.radius : s.field;
            o << ind << "kind: Bend\n"
              << ind << "length: " << num(s.length) << "\n"
              << ind << "BendP:\n"
              << ind << "  radius_ref: " << num(s.radius) << "\n"
              << ind << "  Kn0_from_g_ref: false\n"
              << ind << "MagneticMultipoleP:\n"
              << ind << "  Bn0: " << num(b) << "\n";
            if (s.electric_field != 0.0)
              o << ind << "ElectricMultipoleP:\n"
                << ind << "  En0: " << num(-s.electric_field) << "\n"
                << ind << "  En1: " << num(s.electric_field / s.radius) << "\n";
          },
          [&](const Quadrupole& q) {
            o << ind << "kind: Quadrupole\n"
              << ind << "length: " << num(q.length) << "\n"
              << ind << "MagneticMultipoleP:\n"
              << ind << "  Bn1: " << num(q.gradient) << "  # T/m\n"
              << ind << "  Bn2: " << num(q.sextupole == 0.0 ? 0.0 : -2.0 * q.sextupole)
              << "  # T/m^2: B_y = Bn2 (x^2 - y^2)/2\n";
          },
          [&](const RFCavity& r) {
            o << ind << "kind: RFCavity\n" << ind << "length: 0\n" << ind << "RFP:\n";
            o << ind << "  voltage: " << num(r.voltage) << "\n" << ind << "  harmon: " << num(r.harmonic) << "\n";
            // sextant's stable phase is pi above transition (0 below): PALS's own zero
            // for it, so a reader sees phase 0 at the stable crossing on either side.
            if (r.phase == constants::pi)
              o << ind << "  zero_phase: ABOVE_TRANSITION\n" << ind << "  phase: 0  # rad/2pi\n";
            else if (!std::isnan(r.phase))
              o << ind << "  zero_phase: BELOW_TRANSITION\n"
                << ind << "  phase: " << num(r.phase / constants::two_pi) << "  # rad/2pi\n";
          },
          [&](const Marker&) { o << ind << "kind: Marker\n"; },
          [&](const Monitor&) { o << ind << "kind: Instrument\n"; },
      },
      e);
}

void write_sextant_group(std::ostringstream& o, const Element& e, const StepperSettings& defl,
                         const StepperSettings& mag, const std::string& ind) {
  o << ind << "sextant_P:\n" << ind << "  type: " << element_kind(e) << "\n";
  const bool bend = std::holds_alternative<Deflector>(e) || std::holds_alternative<SectorDipole>(e);
  const StepperSettings& st = bend ? defl : mag;
  for (const auto& p : element_params(e)) {
    const double v = get_param(e, p.name);
    if (std::isnan(v)) continue;  // automatic: the reader computes it again
    if (p.name == "fringe_steps") continue;  // the scenario's integrator.fringe_steps
    if (p.name == "steps" && v == st.steps) continue;
    if (p.name == "stages" && v == st.stages) continue;
    o << ind << "  " << p.name << ": ";
    if (p.kind == ParamSpec::Choice)
      o << p.choices.at(static_cast<std::size_t>(v));
    else if (p.kind == ParamSpec::Boolean)
      o << (v != 0 ? "true" : "false");
    else
      o << exact_number(v);
    o << "\n";
  }
}
}  // namespace

// ---------------------------------------------------------------------------------
// include: the standard's "Including Other Files Within PALS files": the named file's
// data inserted verbatim at the include point's level of nesting, the file's own overall
// indentation ignored. Done on the text of block-style YAML (a line `include: FILE` or
// `- include: FILE` inside the PALS node), so that every line keeps the file and line it
// came from for messages. A path is relative to the file that names it.
namespace {
struct SplicedText {
  std::string text;
  std::vector<std::pair<std::string, int>> origin;  // per line of `text`: file, line (1-based)
};

std::size_t indentation(const std::string& l) {
  const std::size_t f = l.find_first_not_of(' ');
  return f == std::string::npos ? l.size() : f;
}

// The file an include line names, or "" when the line is not one. `column`: where the
// included text goes (the key's column, or the list dash's).
std::string include_target(const std::string& l, std::size_t& column) {
  std::size_t i = indentation(l);
  column = i;
  if (i == 0) return "";  // outside the PALS node
  if (l.compare(i, 2, "- ") == 0) i = l.find_first_not_of(' ', i + 2);
  if (i == std::string::npos || l.compare(i, 8, "include:") != 0) return "";
  std::string v = l.substr(i + 8);
  const std::size_t hash = v.find(" #");
  if (hash != std::string::npos) v.resize(hash);
  const std::size_t a = v.find_first_not_of(" \t"), b = v.find_last_not_of(" \t\r");
  if (a == std::string::npos) return "";
  v = v.substr(a, b - a + 1);
  if (v.size() >= 2 && (v.front() == '"' || v.front() == '\'') && v.back() == v.front()) v = v.substr(1, v.size() - 2);
  return v;
}

void splice(const std::string& text, const std::string& file, std::size_t column, std::vector<std::string>& stack,
            SplicedText& out) {
  std::vector<std::string> lines;
  for (std::size_t pos = 0; pos <= text.size();) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    lines.push_back(text.substr(pos, end - pos));
    pos = end + 1;
  }
  // The file's own indentation: that of its least indented content line (the root
  // file's is kept as it is).
  std::size_t strip = std::string::npos;
  for (const auto& l : lines) {
    const std::size_t f = indentation(l);
    if (f < l.size() && l[f] != '#' && l[f] != '\r') strip = std::min(strip, f);
  }
  if (stack.size() == 1 || strip == std::string::npos) strip = 0;
  for (std::size_t n = 0; n < lines.size(); ++n) {
    const std::string& raw = lines[n];
    const std::string l = std::string(column, ' ') + raw.substr(std::min(strip, indentation(raw)));
    std::size_t at = 0;
    const std::string target = include_target(l, at);
    if (target.empty()) {
      out.text += l + "\n";
      out.origin.emplace_back(file, static_cast<int>(n + 1));
      continue;
    }
    const std::string where = file + ":" + std::to_string(n + 1);
    const std::size_t slash = file.rfind('/');
    const std::string inc = target[0] == '/' || slash == std::string::npos ? target : file.substr(0, slash + 1) + target;
    if (std::find(stack.begin(), stack.end(), inc) != stack.end())
      throw InputError(where + ": 'include' of " + inc + " includes itself");
    if (stack.size() > 16) throw InputError(where + ": 'include' nested more than 16 deep");
    const std::string sub = read_text_file(inc, "PALS include");
    // Files included many times over (each twice, 16 deep) must not grow without bound.
    if (out.text.size() + sub.size() > kMaxYamlFileBytes)
      throw InputError(where + ": with its includes the lattice is larger than a ring file may be (" +
                       std::to_string(kMaxYamlFileBytes >> 20) + " MiB)");
    parse_yaml_document(sub, inc);  // its own syntax errors, with its own lines
    stack.push_back(inc);
    splice(sub, inc, at, stack, out);
    stack.pop_back();
  }
}
}  // namespace

Ring load_pals(const std::string& text, const std::string& path, const Reference& ref,
               const PalsReferenceDefaults& from_file, const StepperSettings& deflector, const StepperSettings& magnet) {
  SplicedText spliced;
  std::vector<std::string> stack{path};
  splice(text, path, 0, stack, spliced);
  PalsReader r{path, ref, from_file, spliced.origin, deflector, magnet, {}, {}, {}, {}, {}, false, 0};
  YAML::Node root;
  try {
    root = parse_yaml_document(spliced.text, path);
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()) + " (in the text with its includes spliced in)");
  }
  return r.read(root);
}

std::string write_pals(const Ring& ring, const StepperSettings& deflector, const StepperSettings& magnet,
                       const std::string& origin) {
  require_exportable(ring, "pals");
  const Reference& ref = ring.reference;
  // One definition per name.
  std::map<std::string, std::size_t> first;
  std::vector<std::size_t> defs;
  std::vector<double> a, b;
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    const Element& e = ring.elements[i];
    const std::string& n = element_name(e);
    if (n.empty()) throw InputError("PALS export: element " + std::to_string(i) + " has no name");
    if (n == "sextant_begin" || n == "sextant_ring" || n == "sextant_lattice")
      throw InputError("PALS export: element name '" + n + "' is reserved for the file's own entries");
    auto it = first.find(n);
    if (it == first.end()) {
      first[n] = i;
      defs.push_back(i);
      continue;
    }
    const Element& f = ring.elements[it->second];
    a.clear();
    b.clear();
    param_values(f, a);
    param_values(e, b);
    bool same = element_kind(f) == element_kind(e) && a.size() == b.size();
    for (std::size_t j = 0; same && j < a.size(); ++j)
      same = a[j] == b[j] || (std::isnan(a[j]) && std::isnan(b[j]));
    if (!same)
      throw InputError("PALS export: elements " + std::to_string(it->second) + " and " + std::to_string(i) +
                       " are both named '" + n + "' but differ (PALS names one definition per name)");
  }
  std::ostringstream o;
  o << "# PALS lattice written by sextant from " << origin << "\n"
    << "# Standard: " << kPalsRevision << ".\n"
    << "# Conventions (docs/interchange.md): x outward, y up, s along the beam; a positive bend angle\n"
    << "# bends towards -x. A deflector is a Bend with Kn0_from_g_ref: false and En0 = -E0 (E0 > 0\n"
    << "# towards the centre). sextant_P (a registered extension) holds sextant's own element model;\n"
    << "# sextant reads it back exactly and checks that the PALS groups agree with it.\n"
    << "# Circumference " << exact_number(ring.circumference()) << " m, " << ring.elements.size() << " elements.\n"
    << "PALS:\n"
    << "  version: null  # the standard has no numbered release yet\n"
    << "  extension_labels:\n"
    << "    prefixes:\n"
    << "      sextant_: \"sextant's exact element model (type and parameter table)\"\n"
    << "  facility:\n"
    << "    - sextant_begin:\n"
    << "        kind: BeginningEle\n"
    << "        ReferenceP:\n"
    << "          species_ref: " << key_text(ref.species.name) << "\n"
    << "          pc_ref: " << exact_number(ref.p0_MeV * 1e6) << "  # eV\n";
  for (std::size_t i : defs) {
    const Element& e = ring.elements[i];
    o << "    - " << key_text(element_name(e)) << ":\n";
    write_groups(o, e, ref, "        ");
    write_sextant_group(o, e, deflector, magnet, "        ");
  }
  o << "    - sextant_ring:\n        kind: BeamLine\n        periodic: true  # a ring\n        line:\n          - sextant_begin\n";
  for (const auto& e : ring.elements) o << "          - " << key_text(element_name(e)) << "\n";
  // The family knobs as Controllers (a knob binding element parameters PALS names).
  for (const auto& k : ring.knobs()) {
    if (k.name != "quadrupole.gradient" && k.name != "sextupole.strength") continue;
    if (!k.consistent) continue;
    std::map<double, std::vector<std::string>> by_factor;  // PALS factor -> names
    std::string target;
    bool ok = true;
    for (const auto& bd : k.bindings) {
      if (bd.element == kRingParameter) {
        ok = false;
        break;
      }
      double f = bd.factor;
      if (bd.param == "gradient") {
        target = "MagneticMultipoleP.Bn1";
      } else if (bd.param == "sextupole") {
        target = "MagneticMultipoleP.Bn2";
        f *= -2.0;
      } else {
        ok = false;
        break;
      }
      auto& names = by_factor[f];
      const std::string& n = element_name(ring.elements[bd.element]);
      if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    }
    if (!ok || by_factor.empty()) continue;
    o << "    - " << k.name << ":\n        kind: Controller\n        variables:\n          value: "
      << exact_number(k.value) << "  # " << k.unit << "\n        controls:\n";
    for (const auto& [f, names] : by_factor) {
      std::string pat;
      for (const auto& n : names) pat += (pat.empty() ? "" : "|") + pattern_escape(n);
      o << "          - parameter: " << key_text(pat + ">" + target) << "\n"
        << "            expression: \"" << exact_number(f) << " * value\"\n";
    }
  }
  o << "    - sextant_lattice:\n        kind: Lattice\n        branches:\n          - sextant_ring\n"
    << "    - use: sextant_lattice\n";
  return o.str();
}
}  // namespace sextant
