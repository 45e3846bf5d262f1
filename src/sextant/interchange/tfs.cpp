#include "sextant/interchange/tfs.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>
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

std::string tfs_twiss(const Ring& ring, const OpticsResult& o) {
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
  num("DQ1", o.chromaticity_x);
  num("DQ2", o.chromaticity_y);
  num("ETA", o.slip_factor);
  num("QS", o.synchrotron_tune);
  str("DISPERSION", "DX, DPX, DQ1, DQ2 with respect to delta = dp/p0");
  str("ORIGIN", "sextant");
  t << "* NAME S BETX ALFX MUX BETY ALFY MUY DX DPX\n";
  t << "$ %s %le %le %le %le %le %le %le %le %le\n";
  for (std::size_t i = 0; i < o.twiss.size(); ++i) {
    const TwissPoint& p = o.twiss[i];
    std::string name = i == 0 ? "START" : (p.name.empty() ? "ELEMENT" + std::to_string(i) : p.name);
    t << quoted(name);
    for (double v : {p.s, p.beta_x, p.alpha_x, p.mu_x, p.beta_y, p.alpha_y, p.mu_y, p.dx, p.dpx}) t << ' ' << number(v);
    t << '\n';
  }
  return t.str();
}
}  // namespace sextant
