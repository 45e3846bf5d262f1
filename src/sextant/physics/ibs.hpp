#pragma once
// Intrabeam scattering growth rates (docs/theory.md, "Intrabeam scattering"): the
// Bjorken-Mtingwa theory (J. D. Bjorken and S. K. Mtingwa, Part. Accel. 13, 115 (1983)) in
// Nagaitsev's closed form with Carlson's elliptic integral R_D (S. Nagaitsev, Phys. Rev.
// ST Accel. Beams 8, 064403 (2005), Eqs. 18-35), for a Gaussian bunch in a ring with
// horizontal dispersion only; and the Coulomb logarithm from the beam's own Debye length
// and closest approach (the impact-parameter bounds MAD-X's IBS module uses).
//
// Rates are those of the emittances and of the momentum spread squared:
//   T_x = (1/eps_x) d eps_x/dt,  T_y = (1/eps_y) d eps_y/dt,  T_z = (1/sigma_d^2) d sigma_d^2/dt,
// ring averages over the Twiss table (trapezoids over the element ends). Negative rates
// (heat flowing out of a plane) are possible: at low energy the beam-frame transverse
// temperature usually exceeds the longitudinal one.
#include <vector>

namespace sextant {

/// The linear optics at one point of the ring, as the rates need them (from the Twiss
/// table: setup/build.hpp's ibs_lattice), and the closed orbit there for the kicks.
struct IbsPoint {
  double s = 0;
  double beta_x = 0, alpha_x = 0, beta_y = 0, alpha_y = 0;
  double dx = 0, dpx = 0;  // dispersion dx/d(delta), dpx/d(delta)
  double x_co = 0, px_co = 0, y_co = 0, py_co = 0;
};
/// The points round the ring, s from 0 to the circumference.
struct IbsLattice {
  std::vector<IbsPoint> points;
  double circumference = 0;
};

/// Carlson's symmetric elliptic integral of the second kind,
/// R_D(x, y, z) = (3/2) int_0^inf dt / ((t + x)^(1/2) (t + y)^(1/2) (t + z)^(3/2)),
/// x, y >= 0 (at most one zero), z > 0 (B. C. Carlson, Numer. Algorithms 10, 13 (1995):
/// duplication to relative 1e-15).
double carlson_rd(double x, double y, double z);

struct IbsBeam {
  double particles = 0;          // N in the bunch
  double emittance_x = 0;        // rms geometric, m rad
  double emittance_y = 0;
  double sigma_delta = 0;        // rms momentum spread
  double bunch_length = 0;       // rms, m
  double beta = 0, gamma = 0;    // the reference particle's
  double mass_MeV = 0, charge = 1;
};

struct IbsRates {
  double x = 0, y = 0, z = 0;  // 1/s
};

/// The Coulomb logarithm ln(b_max/b_min) of the bunch at the ring-mean optics: b_max the
/// smaller of the rms horizontal size and the beam-frame Debye length, b_min the larger of
/// the classical distance of closest approach and the quantum diffraction limit, at a
/// beam-frame temperature of twice the transverse kinetic energy (gamma^2 - 1) m c^2 eps_x / (2 <beta_x>).
double ibs_coulomb_log(const IbsLattice& o, const IbsBeam& b);

/// The local integrands of Nagaitsev's Eqs. 30-32 at one Twiss point (per m^2 of the beam's
/// cross-section; the rates are their ring averages times the common constant).
struct IbsLocal {
  double x = 0, y = 0, z = 0;
};
IbsLocal ibs_nagaitsev_local(const IbsPoint& t, const IbsBeam& b);

/// The ring-averaged rates (trapezoids over the points), with coulomb_log (> 0).
IbsRates ibs_rates(const IbsLattice& o, const IbsBeam& b, double coulomb_log);
}  // namespace sextant
