#pragma once
// Physical constants, CODATA 2018 (exact SI values where defined).
namespace sextant::constants {
inline constexpr double c = 299792458.0;      // speed of light, m/s
inline constexpr double e = 1.602176634e-19;  // elementary charge, C
inline constexpr double pi = 3.14159265358979323846;
inline constexpr double two_pi = 2.0 * pi;
// Rest energies in MeV (CODATA 2018).
inline constexpr double proton_mass_MeV = 938.27208816;
inline constexpr double hbar_c_MeV_m = 197.3269804e-15;  // hbar c, MeV m (CODATA 2018, exact to the digits given)
inline constexpr double deuteron_mass_MeV = 1875.61294257;
inline constexpr double electron_mass_MeV = 0.51099895000;
inline constexpr double fine_structure = 7.2973525693e-3;  // alpha
inline constexpr double boltzmann = 1.380649e-23;          // k_B, J/K (exact)
inline constexpr double avogadro = 6.02214076e23;          // N_A, 1/mol (exact)
// Magnetic anomalies G = (g-2)/2. The proton value is CODATA 2006's (mu_p = 2.792847356(23)
// nuclear magnetons, so G = 1.792847356); CODATA 2018 gives 1.79284734463, 1.1e-8
// relative lower. The magic momentum and every reference value in
// docs/reference-optics.md use the CODATA 2006 value.
inline constexpr double proton_anomaly = 1.792847356;
inline constexpr double deuteron_anomaly = -0.142987272;
inline constexpr double electron_anomaly = 1.15965218128e-3;  // CODATA 2018 (the positron's too)
}  // namespace sextant::constants
