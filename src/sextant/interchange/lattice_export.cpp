#include "sextant/interchange/lattice_export.hpp"

#include <cctype>
#include <cmath>
#include <map>
#include <sstream>
#include <vector>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/interchange/pals.hpp"

namespace sextant {
namespace {
std::string num(double x) { return exact_number(x); }

std::string upper(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

// Bmad and MAD-X names: letters, digits, '_' and '.', case-insensitive, one definition
// each. The names the export makes must not clash with the ring's: the line's own (ring),
// a split quadrupole's halves and multipole (NAME_H, NAME_K2); and elements of one name
// must be one element (the export defines a name once: the second's values would be the
// first's). Each was written with exit 0.
void check_names(const Ring& ring, const char* code) {
  std::map<std::string, std::string> seen;                  // upper-case name -> name
  std::map<std::string, std::size_t> first;                 // name -> its first element
  std::map<std::string, std::string> made = {{"RING", "the exported line"}};  // upper -> what made it
  for (std::size_t i = 0; i < ring.elements.size(); ++i) {
    const Element& e = ring.elements[i];
    const std::string& n = element_name(e);
    bool ok = !n.empty() && std::isalpha(static_cast<unsigned char>(n[0]));
    for (char c : n)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.')) ok = false;
    if (!ok)
      throw InputError(std::string(code) + " export: element name '" + n +
                       "' is not a valid name there (a letter, then letters, digits, '_' or '.')");
    auto it = seen.find(upper(n));
    if (it != seen.end() && it->second != n)
      throw InputError(std::string(code) + " export: names '" + it->second + "' and '" + n +
                       "' are the same name there (names are case-insensitive)");
    seen[upper(n)] = n;
    if (auto f = first.find(n); f != first.end()) {
      std::vector<double> a, b;
      param_values(ring.elements[f->second], a);
      param_values(e, b);
      if (a != b || e.index() != ring.elements[f->second].index())
        throw InputError(std::string(code) + " export: elements " + std::to_string(f->second) + " and " +
                         std::to_string(i) + " are both named '" + n +
                         "' but differ (an error or setting applied to one): the export would give both the "
                         "first's values; give them their own names");
    } else {
      first[n] = i;
    }
    if (const auto* q = std::get_if<Quadrupole>(&e); q && q->sextupole != 0.0) {
      made[upper(n + "_H")] = "the halves of quadrupole '" + n + "'";
      made[upper(n + "_K2")] = "the sextupole of quadrupole '" + n + "'";
    }
  }
  for (const auto& [u, what] : made)
    if (auto it = seen.find(u); it != seen.end())
      throw InputError(std::string(code) + " export: element name '" + it->second + "' is also the name of " + what +
                       " in the exported file: rename it");
}

// The elements of a line: each ring element by name, a quadrupole with a sextupole
// component as half, thin multipole, half.
template <class Def>
std::vector<std::string> definitions_and_line(const Ring& ring, std::ostringstream& o, Def def) {
  std::map<std::string, bool> written;
  std::vector<std::string> line;
  for (const auto& e : ring.elements) {
    const std::string& n = element_name(e);
    const auto* q = std::get_if<Quadrupole>(&e);
    const bool split = q && q->sextupole != 0.0;
    if (!written[n]) {
      def(o, e);
      written[n] = true;
    }
    if (split) {
      line.push_back(n + "_H");
      line.push_back(n + "_K2");
      line.push_back(n + "_H");
    } else {
      line.push_back(n);
    }
  }
  return line;
}

void write_line(std::ostringstream& o, const std::vector<std::string>& line, const char* cont, const char* end) {
  for (std::size_t i = 0; i < line.size(); ++i) {
    o << line[i];
    if (i + 1 < line.size()) {
      o << ", ";
      if (i % 8 == 7) o << cont << "\n  ";
    }
  }
  o << end;
}
}  // namespace

void require_exportable(const Ring& ring, const std::string& format) {
  // Every parameter the tables mark as an alignment or a field error (ParamSpec::role),
  // whatever the element's type: none away from its default.
  for (const auto& e : ring.elements)
    std::visit(
        [&](const auto& x) {
          for (const auto& p : std::decay_t<decltype(x)>::params()) {
            if (p.spec.role == ParamSpec::Body || p.get(x) == p.spec.def) continue;
            throw InputError("lattice export --format " + format + ": element '" + x.name + "' has " +
                             (p.spec.role == ParamSpec::Alignment ? "an alignment" : "a field error") + " (" +
                             p.spec.name + " = " + num(p.get(x)) +
                             "), which this export does not write yet (it would describe the ideal ring): export the "
                             "ring without ring.errors.* and apply them to the file's ring in the scenario");
          }
        },
        e);
}

std::string write_bmad(const Ring& ring, const std::string& origin) {
  require_exportable(ring, "bmad");
  check_names(ring, "Bmad");
  const Reference& ref = ring.reference;
  const double brho = ref.rigidity();
  std::ostringstream o;
  o << "! Bmad lattice written by sextant from " << origin << "\n"
    << "! Conventions (sextant docs/interchange.md): x outward, y up; SI units, eV.\n"
    << "! Deflectors are electric sbends: g = 1/R sets the reference geometry, dg = -g removes\n"
    << "! the magnetic field, and the bending field is electric: b0_elec = E0, b1_elec = -n E0/R\n"
    << "! at r0_elec = 1 m (E_x = -b0_elec - b1_elec x). sextant's deflector field is\n"
    << "! E_r = -E0 (R/r)^n exactly; these two terms are its linear part.\n"
    << "! A quadrupole with a sextupole component is written as half, thin multipole, half.\n"
    << "! Spin: set bmad_com[spin_tracking_on] = T; the anomaly is Bmad's own for the species.\n"
    << "! Circumference " << num(ring.circumference()) << " m.\n\n"
    << "parameter[geometry] = closed\n"
    << "parameter[particle] = " << ref.species.name << "\n"
    << "parameter[p0c] = " << num(ref.p0_MeV * 1e6) << "\n\n";
  if (ref.species.name == "custom")
    throw InputError("Bmad export: a custom species has no Bmad name (use a species.name sextant knows)");
  const auto line = definitions_and_line(ring, o, [&](std::ostringstream& s, const Element& e) {
    const std::string& n = element_name(e);
    std::visit(
        ElementVisitor{
            [&](const Drift& d) { s << n << ": drift, l = " << num(d.length) << "\n"; },
            [&](const Deflector& d) {
              const double e0 = std::isnan(d.field) ? ref.electric_rigidity() / d.radius : d.field;
              const double g = 1.0 / d.radius;
              s << n << ": sbend, l = " << num(d.length) << ", g = " << num(g) << ", dg = " << num(-g)
                << ", r0_elec = 1, b0_elec = " << num(e0) << ", b1_elec = " << num(-d.field_index * e0 / d.radius)
                << "\n";
            },
            [&](const SectorDipole& b) {
              const double field = std::isnan(b.field) ? brho / b.radius : b.field;
              const double g = 1.0 / b.radius;
              s << n << ": sbend, l = " << num(b.length) << ", g = " << num(g) << ", dg = " << num(field / brho - g);
              if (b.electric_field != 0.0)
                s << ", r0_elec = 1, b0_elec = " << num(b.electric_field)
                  << ", b1_elec = " << num(-b.electric_field / b.radius);
              s << "\n";
            },
            [&](const Quadrupole& q) {
              if (q.sextupole == 0.0) {
                s << n << ": quadrupole, l = " << num(q.length) << ", b1_gradient = " << num(q.gradient) << "\n";
              } else {
                s << n << "_H: quadrupole, l = " << num(0.5 * q.length) << ", b1_gradient = " << num(q.gradient)
                  << "\n"
                  << n << "_K2: multipole, k2l = " << num(-2.0 * q.sextupole * q.length / brho) << "\n";
              }
            },
            [&](const RFCavity& r) {
              const double phase = std::isnan(r.phase) ? constants::pi : r.phase;
              s << n << ": rfcavity, l = 0, voltage = " << num(r.enabled ? r.voltage : 0.0)
                << ", harmon = " << num(r.harmonic) << ", phi0 = " << num(phase / constants::two_pi) << "\n";
            },
            [&](const Monitor&) { s << n << ": monitor\n"; },
            [&](const Marker&) { s << n << ": marker\n"; },
        },
        e);
  });
  o << "\nring: line = (";
  write_line(o, line, " &", ")\n\nuse, ring\n");
  return o.str();
}

std::string write_madx(const Ring& ring, const std::string& origin) {
  require_exportable(ring, "madx");
  check_names(ring, "MAD-X");
  const Reference& ref = ring.reference;
  const double brho = ref.rigidity();
  std::ostringstream o;
  std::size_t deflectors = 0;
  for (const auto& e : ring.elements) deflectors += std::holds_alternative<Deflector>(e);
  o << "! MAD-X sequence written by sextant from " << origin << "\n"
    << "! MAD-X HAS NO ELECTROSTATIC BEND. The " << deflectors << " deflectors are replaced by magnetic\n"
    << "! SBENDs of the same length and angle with K1 = -(n - 1)/R^2, which gives them the\n"
    << "! deflector's vertical focusing. The horizontal focusing then lacks 1/(gamma^2 R^2),\n"
    << "! and the dispersion, momentum compaction and spin of an electric bend are not a magnetic\n"
    << "! one's (on the paper's ring the stand-in's Q1 is 1.530 against 1.925 and its slip factor\n"
    << "! has the other sign: docs/interchange.md). Use this file for the geometry and the\n"
    << "! magnetic elements only.\n"
    << "! A quadrupole with a sextupole component is written as half, thin multipole, half.\n"
    << "! Circumference " << num(ring.circumference()) << " m.\n\n";
  std::string particle = upper(ref.species.name);
  if (ref.species.name == "custom")
    throw InputError("MAD-X export: a custom species has no MAD-X name (use a species.name sextant knows)");
  if (ref.species.name == "deuteron")
    o << "BEAM, MASS = " << num(ref.species.mass_MeV * 1e-3) << ", CHARGE = " << num(ref.species.charge)
      << ", PC = " << num(ref.p0_MeV * 1e-3) << ";\n\n";
  else
    o << "BEAM, PARTICLE = " << particle << ", PC = " << num(ref.p0_MeV * 1e-3) << ";\n\n";
  const auto line = definitions_and_line(ring, o, [&](std::ostringstream& s, const Element& e) {
    const std::string& n = element_name(e);
    std::visit(
        ElementVisitor{
            [&](const Drift& d) { s << n << ": DRIFT, L = " << num(d.length) << ";\n"; },
            [&](const Deflector& d) {
              s << n << ": SBEND, L = " << num(d.length) << ", ANGLE = " << num(d.length / d.radius) << ", K1 = "
                << num(d.field_index == 1.0 ? 0.0 : -(d.field_index - 1.0) / (d.radius * d.radius))
                << ";  ! replaces an electrostatic deflector\n";
            },
            [&](const SectorDipole& b) {
              const double field = std::isnan(b.field) ? brho / b.radius : b.field;
              s << n << ": SBEND, L = " << num(b.length) << ", ANGLE = " << num(b.length / b.radius)
                << ", K0 = " << num(field / brho) << ";";
              if (b.electric_field != 0.0) s << "  ! its superposed electric field is left out";
              s << "\n";
            },
            [&](const Quadrupole& q) {
              if (q.sextupole == 0.0) {
                s << n << ": QUADRUPOLE, L = " << num(q.length) << ", K1 = " << num(q.gradient / brho) << ";\n";
              } else {
                s << n << "_H: QUADRUPOLE, L = " << num(0.5 * q.length) << ", K1 = " << num(q.gradient / brho)
                  << ";\n"
                  << n << "_K2: MULTIPOLE, KNL = {0, 0, " << num(-2.0 * q.sextupole * q.length / brho) << "};\n";
              }
            },
            [&](const RFCavity& r) {
              const double phase = std::isnan(r.phase) ? constants::pi : r.phase;
              s << n << ": RFCAVITY, L = 0, VOLT = " << num((r.enabled ? r.voltage : 0.0) * 1e-6)
                << ", HARMON = " << num(r.harmonic) << ", LAG = " << num(phase / constants::two_pi) << ";\n";
            },
            [&](const Monitor&) { s << n << ": MONITOR;\n"; },
            [&](const Marker&) { s << n << ": MARKER;\n"; },
        },
        e);
  });
  o << "\nRING: LINE = (";
  write_line(o, line, "", ");\n\nUSE, PERIOD = RING;\n");
  return o.str();
}
}  // namespace sextant
