#include "sextant/interchange/tfs.hpp"

#include <cctype>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <map>
#include <sstream>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"

namespace sextant {
namespace {
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\' || c == '\n' || c == '\r')
      throw InputError("tfs: element name '" + s + "' has a character TFS cannot quote");
    q += c;
  }
  return q + "\"";
}
std::string number(double v) {
  if (!std::isfinite(v)) throw InputError("tfs: a value is not finite (" + std::to_string(v) + ")");
  char b[40];
  std::snprintf(b, sizeof b, "%.15g", v);
  return b;
}
std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}
}  // namespace

std::vector<std::string> unique_row_names(const std::vector<TwissPoint>& rows) {
  std::map<std::string, std::size_t> count, seen;
  auto base = [&](std::size_t i) { return rows[i].name.empty() ? "ELEMENT" + std::to_string(i) : rows[i].name; };
  for (std::size_t i = 0; i < rows.size(); ++i) ++count[base(i)];
  std::vector<std::string> out;
  out.reserve(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::string b = base(i);
    out.push_back(count[b] > 1 ? b + ":" + std::to_string(++seen[b]) : b);
  }
  return out;
}

std::string tfs_twiss(const Ring& ring, const OpticsResult& o, const TfsSpin* spin) {
  if (o.twiss.size() != ring.elements.size() + 1)
    throw InputError("tfs: the Twiss table has " + std::to_string(o.twiss.size()) + " rows for " +
                     std::to_string(ring.elements.size()) + " elements (compute_optics with Twiss)");
  std::ostringstream t;
  auto str = [&](const char* key, const std::string& v) {
    char fmt[16];
    std::snprintf(fmt, sizeof fmt, "%%%02zus", v.size());
    char line[256];
    std::snprintf(line, sizeof line, "@ %-16s %-5s ", key, fmt);
    t << line << quoted(v) << "\n";
  };
  auto num = [&](const char* key, double v) {
    char line[64];
    std::snprintf(line, sizeof line, "@ %-16s %-5s ", key, "%le");
    t << line << number(v) << "\n";
  };
  const Reference& ref = ring.reference;
  const double mass = ref.species.mass_MeV * 1e-3;  // GeV
  // MAD-X's fifth and sixth variables are T and PT = Delta E / (p0 c), so its dispersion
  // and chromaticity are derivatives by PT; d(delta)/d(PT) = 1/beta0 at PT = 0 (from
  // delta = sqrt(1 + 2 PT/beta0 + PT^2) - 1), so d/dPT = (1/beta0) d/d(delta).
  const double per_pt = 1.0 / ref.beta0;
  double dxmax = 0, dymax = 0, xmax = 0, ymax = 0, bxmax = 0, bymax = 0, xrms = 0, yrms = 0, dxrms = 0, dyrms = 0;
  for (const TwissPoint& p : o.twiss) {
    dxmax = std::max(dxmax, std::abs(p.dx * per_pt));
    dymax = std::max(dymax, std::abs(p.dy * per_pt));
    xmax = std::max(xmax, std::abs(p.x_co));
    ymax = std::max(ymax, std::abs(p.y_co));
    bxmax = std::max(bxmax, p.beta_x);
    bymax = std::max(bymax, p.beta_y);
    xrms += p.x_co * p.x_co;
    yrms += p.y_co * p.y_co;
    dxrms += p.dx * p.dx * per_pt * per_pt;
    dyrms += p.dy * p.dy * per_pt * per_pt;
  }
  const double n = static_cast<double>(o.twiss.size());
  str("NAME", "TWISS");
  str("TYPE", "TWISS");
  str("SEQUENCE", "RING");
  str("PARTICLE", upper(ref.species.name.empty() ? "custom" : ref.species.name));
  num("MASS", mass);
  num("CHARGE", ref.species.charge);
  num("ENERGY", ref.gamma0 * mass);
  num("PC", ref.p0_MeV * 1e-3);
  num("GAMMA", ref.gamma0);
  num("LENGTH", o.circumference);
  num("ALFA", o.slip_factor + 1.0 / (ref.gamma0 * ref.gamma0));
  num("GAMMATR", o.gamma_transition);
  num("Q1", o.qx);
  num("Q2", o.qy);
  num("DQ1", o.chromaticity_x * per_pt);
  num("DQ2", o.chromaticity_y * per_pt);
  num("DXMAX", dxmax);
  num("DYMAX", dymax);
  num("XCOMAX", xmax);
  num("YCOMAX", ymax);
  num("BETXMAX", bxmax);
  num("BETYMAX", bymax);
  num("XCORMS", std::sqrt(xrms / n));
  num("YCORMS", std::sqrt(yrms / n));
  num("DXRMS", std::sqrt(dxrms / n));
  num("DYRMS", std::sqrt(dyrms / n));
  num("DELTAP", 0.0);
  num("DQ1_DELTA", o.chromaticity_x);
  num("DQ2_DELTA", o.chromaticity_y);
  num("ETA", o.slip_factor);
  num("QS", o.synchrotron_tune);
  str("DISPERSION", "DX DPX DY DPY DQ1 DQ2 per PT as MAD-X; the _DELTA columns and DQ1_DELTA DQ2_DELTA per dp/p0");
  str("ORIGIN", "sextant");
  const bool spin_rows = spin && !spin->n0.empty();
  if (spin) {
    if (spin_rows && spin->n0.size() != o.twiss.size())
      throw InputError("tfs: the spin solution has " + std::to_string(spin->n0.size()) + " rows for " +
                       std::to_string(o.twiss.size()) + " Twiss rows");
    for (const auto& [key, v] : spin->numbers) num(key.c_str(), v);
    for (const auto& [key, v] : spin->strings) str(key.c_str(), v);
  }
  t << "* NAME KEYWORD S L BETX ALFX MUX BETY ALFY MUY X PX Y PY DX DPX DY DPY DX_DELTA DPX_DELTA DY_DELTA DPY_DELTA"
    << (spin_rows ? " SPIN_X SPIN_Y SPIN_Z" : "") << "\n";
  t << "$ %s %s";
  for (int i = 0; i < (spin_rows ? 23 : 20); ++i) t << " %le";
  t << "\n";
  auto row = [&](const std::string& name, const char* keyword, double length, std::size_t i, double s) {
    const TwissPoint& p = o.twiss[i];
    t << quoted(name) << ' ' << quoted(keyword);
    for (double v : {s, length, p.beta_x, p.alpha_x, p.mu_x, p.beta_y, p.alpha_y, p.mu_y, p.x_co, p.px_co, p.y_co,
                     p.py_co, p.dx * per_pt, p.dpx * per_pt, p.dy * per_pt, p.dpy * per_pt, p.dx, p.dpx, p.dy, p.dpy})
      t << ' ' << number(v);
    if (spin_rows)
      for (double v : spin->n0[i]) t << ' ' << number(v);
    t << '\n';
  };
  // MAD-X's own first and last rows: the sequence's $START and $END markers.
  const std::vector<std::string> names = unique_row_names(o.twiss);
  row("RING$START", "MARKER", 0.0, 0, 0.0);
  for (std::size_t i = 1; i < o.twiss.size(); ++i) {
    const Element& e = ring.elements[i - 1];
    row(names[i], element_madx_keyword(e), element_length(e), i, o.twiss[i].s);
  }
  row("RING$END", "MARKER", 0.0, o.twiss.size() - 1, o.twiss.back().s);
  return t.str();
}
}  // namespace sextant
