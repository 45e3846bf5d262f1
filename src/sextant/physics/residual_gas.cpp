#include "sextant/physics/residual_gas.hpp"

#include <cmath>
#include <map>
#include <optional>

#include "sextant/core/constants.hpp"
#include "sextant/core/error.hpp"
#include "sextant/core/parse.hpp"

namespace sextant {

namespace {
// Per element: Z, A (g/mol), X0 (g/cm^2), I (eV): the PDG tables of atomic and nuclear
// properties (pdg.lbl.gov/AtomicNuclearProperties; I of the gas phase where listed).
struct Atom {
  int z;
  double a, x0, i;
};
const Atom H{1, 1.008, 63.04, 19.2}, He{2, 4.002602, 94.32, 41.8}, C{6, 12.011, 42.70, 78.0},
    N{7, 14.007, 37.99, 82.0}, O{8, 15.999, 34.24, 95.0}, Ar{18, 39.948, 19.55, 188.0};
const std::map<std::string, std::vector<std::pair<Atom, int>>>& molecules() {
  static const std::map<std::string, std::vector<std::pair<Atom, int>>> m = {
      {"H2", {{H, 2}}},         {"He", {{He, 1}}},          {"N2", {{N, 2}}},
      {"O2", {{O, 2}}},         {"CO", {{C, 1}, {O, 1}}},   {"CO2", {{C, 1}, {O, 2}}},
      {"H2O", {{H, 2}, {O, 1}}}, {"CH4", {{C, 1}, {H, 4}}}, {"Ar", {{Ar, 1}}},
  };
  return m;
}
}  // namespace

std::vector<std::string> residual_gas_molecules() {
  std::vector<std::string> v;
  for (const auto& [k, _] : molecules()) v.push_back(k);
  return v;
}

std::vector<GasComponent> parse_gas(const std::string& spec) {
  std::vector<GasComponent> out;
  std::string list;
  for (const auto& k : residual_gas_molecules()) list += (list.empty() ? "" : ", ") + k;
  double sum = 0;
  std::size_t at = 0;
  while (at <= spec.size()) {
    const std::size_t comma = spec.find(',', at);
    std::string item = spec.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    at = comma == std::string::npos ? spec.size() + 1 : comma + 1;
    const auto trim = [](std::string s) {
      const auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
      return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
    };
    item = trim(item);
    GasComponent c;
    const std::size_t colon = item.find(':');
    c.molecule = trim(item.substr(0, colon));
    if (colon != std::string::npos) {
      const std::string f = trim(item.substr(colon + 1));
      const std::optional<double> x = parse_finite(f);
      if (!x) throw InputError("gas '" + spec + "': the fraction of " + c.molecule + " is not a number");
      c.fraction = *x;
    } else if (spec.find(',') != std::string::npos) {
      throw InputError("gas '" + spec + "': give each molecule its fraction (H2:0.9,CO:0.1)");
    }
    if (!molecules().count(c.molecule))
      throw InputError("gas '" + spec + "': unknown molecule '" + c.molecule + "' (known: " + list + ")");
    if (!(c.fraction > 0 && c.fraction <= 1))
      throw InputError("gas '" + spec + "': the fraction of " + c.molecule + " must be in (0, 1]");
    for (const auto& o : out)
      if (o.molecule == c.molecule) throw InputError("gas '" + spec + "': " + c.molecule + " is given twice");
    sum += c.fraction;
    out.push_back(c);
  }
  if (std::abs(sum - 1.0) > 1e-9) throw InputError("gas '" + spec + "': the fractions must add up to 1");
  return out;
}

GasProperties gas_properties(const std::vector<GasComponent>& gas) {
  GasProperties g;
  // Per molecule of the mixture: mass, and each element's mass share.
  std::vector<std::pair<Atom, double>> mass;  // element, grams per mole of mixture
  for (const auto& c : gas)
    for (const auto& [atom, n] : molecules().at(c.molecule)) {
      mass.push_back({atom, c.fraction * n * atom.a});
      g.nuclei_z2 += c.fraction * n * atom.z * atom.z;
      g.electrons += c.fraction * n * atom.z;
    }
  for (const auto& [atom, m] : mass) g.molar_mass += m;
  double inv_x0 = 0, za = 0, za_ln_i = 0;
  for (const auto& [atom, m] : mass) {
    const double w = m / g.molar_mass;
    inv_x0 += w / atom.x0;
    za += w * atom.z / atom.a;
    za_ln_i += w * atom.z / atom.a * std::log(atom.i);
  }
  g.radiation_length = 1.0 / inv_x0;
  g.z_over_a = za;
  g.mean_excitation = std::exp(za_ln_i / za);
  return g;
}

double gas_number_density(double pressure, double temperature) {
  return pressure / (constants::boltzmann * temperature);
}

double gas_mass_density(const GasProperties& g, double pressure, double temperature) {
  return gas_number_density(pressure, temperature) * g.molar_mass * 1e-3 / constants::avogadro;
}

double rossi_greisen_angle(double x, double beta, double p_MeV, double z) {
  return 13.6 / (beta * p_MeV) * std::abs(z) * std::sqrt(x);
}

double highland_angle(double x, double beta, double p_MeV, double z) {
  return rossi_greisen_angle(x, beta, p_MeV, z) * (1.0 + 0.038 * std::log(x * z * z / (beta * beta)));
}

double bethe_stopping_power(const GasProperties& g, double beta, double gamma, double mass_MeV, double z) {
  constexpr double K = 0.307075;  // 4 pi N_A r_e^2 m_e c^2, MeV cm^2/mol (PDG)
  const double me = constants::electron_mass_MeV, bg2 = beta * beta * gamma * gamma, r = me / mass_MeV;
  const double w_max = 2.0 * me * bg2 / (1.0 + 2.0 * gamma * r + r * r);
  const double i = g.mean_excitation * 1e-6;
  return K * z * z * g.z_over_a / (beta * beta) * (0.5 * std::log(2.0 * me * bg2 * w_max / (i * i)) - beta * beta);
}

double single_scattering_cross_section(const GasProperties& g, double beta, double p_MeV, double z, double theta) {
  // e^2/(4 pi eps0) = alpha hbar c = 1.439964 MeV fm; over p v = p c beta (MeV): m.
  const double rc = constants::fine_structure * constants::hbar_c_MeV_m / (p_MeV * beta) * std::abs(z);
  return 4.0 * constants::pi * rc * rc * (g.nuclei_z2 + g.electrons) / (theta * theta);
}
}  // namespace sextant
