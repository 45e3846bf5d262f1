#pragma once
// The residual gas of the vacuum chamber (docs/theory.md, "Residual gas"): its density
// from pressure and temperature, its radiation length and mean ionisation energy from
// its elements (PDG, "Passage of particles through matter", and the PDG tables of atomic
// and nuclear properties), the multiple Coulomb scattering angle (Highland's formula),
// the mean energy loss (Bethe's formula) and the cross-section for a single scattering
// beyond an angle (Rutherford's, on the nuclei and on the electrons).
#include <string>
#include <vector>

namespace sextant {

/// A gas of molecules by molecular (partial-pressure) fraction, e.g. "H2" or
/// "H2:0.9,CO:0.1"; the molecules known: residual_gas_molecules().
struct GasComponent {
  std::string molecule;
  double fraction = 1.0;
};
std::vector<GasComponent> parse_gas(const std::string& spec);
std::vector<std::string> residual_gas_molecules();

struct GasProperties {
  double molar_mass = 0;         // g/mol, of the mixture's mean molecule
  double radiation_length = 0;   // X0, g/cm^2 (1/X0 = sum of w_j / X0_j over the elements, by mass)
  double z_over_a = 0;           // <Z/A>, mol/g
  double mean_excitation = 0;    // I, eV (Bragg additivity: ln I = sum w_j (Z/A)_j ln I_j / <Z/A>)
  double nuclei_z2 = 0;          // per molecule: sum of Z^2 over its nuclei (Rutherford on nuclei)
  double electrons = 0;          // per molecule: Z summed (Rutherford on electrons)
};
GasProperties gas_properties(const std::vector<GasComponent>& gas);

/// Mass density (kg/m^3) and molecule density (1/m^3) of an ideal gas at pressure (Pa) and
/// temperature (K).
double gas_mass_density(const GasProperties& g, double pressure, double temperature);
double gas_number_density(double pressure, double temperature);

/// Highland's rms plane angle (rad) after a thickness x/X0 for a particle of charge z
/// (units of e), velocity beta and momentum p c (MeV): 13.6 MeV/(beta c p) z sqrt(x/X0)
/// (1 + 0.038 ln(x z^2/(X0 beta^2))); PDG's accuracy statement: 11 % for
/// 1e-5 < x/X0 < 100.
double highland_angle(double x_over_x0, double beta, double p_MeV, double z);
/// The same without its logarithm, 13.6 MeV/(beta c p) z sqrt(x/X0): the Rossi-Greisen
/// angle, whose mean square adds over layers (the residual gas's kick per turn).
double rossi_greisen_angle(double x_over_x0, double beta, double p_MeV, double z);

/// Bethe's mean energy loss, MeV cm^2/g, without the density effect (a gas) and the
/// shell corrections: K z^2 <Z/A> / beta^2 (ln(2 m_e c^2 beta^2 gamma^2 W_max / I^2)/2 - beta^2),
/// W_max the largest energy transfer to an electron, for a particle of mass M (MeV).
double bethe_stopping_power(const GasProperties& g, double beta, double gamma, double mass_MeV, double z);

/// Cross-section (m^2 per molecule) for one scattering beyond the plane-independent polar
/// angle theta (small angles): Rutherford, 4 pi (z r_c)^2 (sum Z^2 + Z) / theta^2 with
/// r_c = e^2/(4 pi eps0)/(p v) (the electrons' Z as the nuclei's Z^2).
double single_scattering_cross_section(const GasProperties& g, double beta, double p_MeV, double z, double theta);
}  // namespace sextant
