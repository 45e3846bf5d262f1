#pragma once
// The resolved ring written for Bmad and for MAD-X (docs/interchange.md). Both are
// one-way: sextant reads PALS and its own ring files, not these.
//
// Bmad: deflectors as electric sbends -- the reference geometry g = 1/R with the
// magnetic field removed (dg = -g) and the bending field as electric multipoles
// (b0_elec = E0, b1_elec = -n E0/R at r0_elec = 1 m, Bmad's signs: E_x = -b0_elec -
// b1_elec x); quadrupoles by b1_gradient; a sextupole component as a thin multipole
// between two quadrupole halves; the RF cavity with phi0 = phi_s/(2 pi).
//
// MAD-X: it has no electrostatic bend. Each deflector becomes a magnetic SBEND of the
// same length and angle with K1 = -(n - 1)/R^2, the deflector's vertical focusing; the
// horizontal focusing then lacks 1/(gamma^2 R^2) and the electric bend's dispersion is
// not that of a magnetic one, so the file is for the geometry and the magnetic
// elements. The header of the file says so.
#include <string>

#include "sextant/lattice/ring.hpp"

namespace sextant {
/// InputError when the ring carries a misalignment or field error that the exports do not
/// write yet (a parameter the element tables mark as an alignment or a field error,
/// ParamSpec::role, away from its default): an exported file must not silently describe
/// an ideal ring.
void require_exportable(const Ring& ring, const std::string& format);
std::string write_bmad(const Ring& ring, const std::string& origin);
std::string write_madx(const Ring& ring, const std::string& origin);
}  // namespace sextant
