#pragma once
#include <string>
#include <vector>

#include "sextant/core/constants.hpp"

namespace sextant {
/// A particle species: rest energy in MeV, charge in units of e, anomaly G = (g-2)/2,
/// and the EDM coefficient eta of the Thomas-BMT equation (d = eta q hbar / (4 m c)).
struct Species {
  std::string name = "proton";
  double mass_MeV = constants::proton_mass_MeV;
  double charge = 1.0;  // in units of e
  double anomaly = constants::proton_anomaly;
  double edm_eta = 0.0;

  static Species proton() { return {}; }
  static Species deuteron() {
    return {"deuteron", constants::deuteron_mass_MeV, 1.0, constants::deuteron_anomaly, 0.0};
  }
};

/// The species sextant knows by name, the one table that species.name, a PALS file's
/// species_ref and Python's Ring(species) read (openPMD's SpeciesType names; CODATA 2018
/// masses and the anomalies of constants.hpp). species.name's choices are these and
/// "custom" (a unit test checks the two lists agree).
inline const std::vector<Species>& known_species() {
  static const std::vector<Species> table = {
      Species::proton(),
      Species::deuteron(),
      {"electron", constants::electron_mass_MeV, -1.0, constants::electron_anomaly, 0.0},
      {"positron", constants::electron_mass_MeV, 1.0, constants::electron_anomaly, 0.0},
  };
  return table;
}
/// nullptr for a name not in known_species().
inline const Species* find_species(const std::string& name) {
  for (const Species& s : known_species())
    if (s.name == name) return &s;
  return nullptr;
}
/// The known names for a message: "proton, deuteron, electron or positron".
inline std::string known_species_names(const std::string& last_joiner = " or ") {
  std::string out;
  const auto& t = known_species();
  for (std::size_t k = 0; k < t.size(); ++k)
    out += (k == 0 ? "" : k + 1 == t.size() ? last_joiner : ", ") + t[k].name;
  return out;
}

/// The Thomas-BMT EDM coefficient eta of a dipole moment d (in e cm) of a particle of rest
/// energy mass_MeV and charge Z e: d = eta Z e hbar/(4 m c), so eta = 4 (d/e)/(Z lambda_C)
/// with lambda_C = hbar c/(m c^2) the reduced Compton wavelength (d/e in m: 1 e cm =
/// 1e-2 e m).
inline double edm_eta_from_edm(double d_e_cm, double mass_MeV, double charge) {
  const double lambda_c = constants::hbar_c_MeV_m / mass_MeV;
  return 4.0 * d_e_cm * 1e-2 / (charge * lambda_c);
}
}  // namespace sextant
