#pragma once
#include <cmath>

#include "sextant/core/error.hpp"
#include "sextant/core/species.hpp"

namespace sextant {
/// The reference particle: species and design momentum p0. All phase-space momenta
/// are normalised by p0; energies by p0 c.
struct Reference {
  Species species;
  double p0_MeV = 0.0;  // design momentum p0 c in MeV
  double gamma0 = 1.0;
  double beta0 = 0.0;

  static Reference with_momentum(const Species& sp, double p0_MeV) {
    Reference r;
    r.species = sp;
    r.p0_MeV = p0_MeV;
    const double bg = p0_MeV / sp.mass_MeV;
    r.gamma0 = std::sqrt(1.0 + bg * bg);
    r.beta0 = bg / r.gamma0;
    return r;
  }
  /// Magic momentum of an all-electric ring, where G gamma - (G+1)/gamma = 0,
  /// i.e. p0 = m c / sqrt(G). Exists only for G > 0.
  static Reference magic(const Species& sp) {
    if (!(sp.anomaly > 0.0))
      throw InputError("species '" + sp.name + "' has G <= 0: no magic momentum exists; set reference.momentum");
    return with_momentum(sp, sp.mass_MeV / std::sqrt(sp.anomaly));
  }
  double beta_gamma() const { return beta0 * gamma0; }
  /// Magnetic rigidity B rho = p0 / q in T m.
  double rigidity() const { return p0_MeV * 1e6 / (constants::c * species.charge); }
  double velocity() const { return beta0 * constants::c; }
  double kinetic_MeV() const { return (gamma0 - 1.0) * species.mass_MeV; }
  /// p0 v0 / q in V: the field-radius product E0 R that bends the reference.
  double electric_rigidity() const { return p0_MeV * 1e6 * beta0 / species.charge; }
};
}  // namespace sextant
