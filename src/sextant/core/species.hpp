#pragma once
#include <string>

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
}  // namespace sextant
