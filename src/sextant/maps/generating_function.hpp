#pragma once
// The symplectic form of a segment map (tracking.map.form = symplectic; docs/theory.md,
// "Map mode"). A truncated Taylor map is symplectic only to its truncation: at a 1 cm
// amplitude its Jacobian misses M^T J M = J by 1e-6 per map at order 3, and the betatron
// actions drift over a long fill. Here the map M is factored as M = L o N: L its linear
// part, made symplectic to round-off, and N = L^-1 o M, a map near the identity,
// represented by a mixed-variable generating function of the second kind,
//
//   F2(x, Px, y, Py, ptau) + tau Ptau,      px = dF2/dx,  X = dF2/dPx,
//                                           py = dF2/dy,  Y = dF2/dPy,  T - tau = dF2/dptau,
//
// (lower case at N's entrance, upper case at its exit; Goldstein, Classical Mechanics,
// 3rd ed., sec. 9.1; for maps, Berz, "Modern Map Methods in Particle Beam Physics",
// 1999, ch. 6), a polynomial of degree order + 1 derived from the Taylor map by partial
// inversion in TPSA. Any such F2 generates an exactly symplectic map, so a particle that
// goes through it (solving the first two equations for Px, Py at each pass) and then
// through L keeps the phase-space structure to round-off, and its actions do not drift;
// the price is the solve. The map agrees with the Taylor map to the truncation order.
// (The factoring keeps N's generating function small: one of the whole map carries
// the inverse of d(Px, Py)/d(px, py), large where a segment's phase advance makes that
// small, and so does its error beyond the truncation; measured on the default ring,
// order 3, 256 turns: an orbit error of 5e-8 relative without the factoring.)
#include <vector>

#include "sextant/maps/ring_map.hpp"

namespace sextant {

/// Rows of the generating function's gradient, in w = (x, Px, y, Py, ptau) (the TPSA's
/// five variables in that order): dF2/dx = px, dF2/dPx = X, dF2/dy = py, dF2/dPy = Y,
/// dF2/dptau = T - tau.
inline constexpr int kMixedOutputs = 5;

/// L of a segment map (SymplecticLinear, maps/ring_map.hpp).
SymplecticLinear symplectic_linear_part(const SegmentMap& map);

struct GeneratingFunction {
  // kMixedOutputs rows of `monomials` coefficients in w, monomial-major like SegmentMap::coef:
  // the exact gradient of one polynomial F2 (so any linear combination of such rows, a
  // knob interpolation, is again one).
  std::vector<double> coef;
  // How far the mixed-variable rows of N = L^-1 o map were from a gradient, before they
  // were made one (largest coefficient difference, weighted by tpsa::kNormRadius^degree).
  // A map symplectic to its truncation has rows that are a gradient to that order, so
  // this is the build's round-off (5e-16 on the default ring): a check of the inversion.
  // What the form gains is beyond the truncation: the map it generates is symplectic at
  // every amplitude, where the Taylor map's Jacobian is off by 2e-6 at 1 cm (order 3).
  double asymmetry = 0.0;
};

/// The generating function of N = L^-1 o map. InputError if N has no generating
/// function of this kind (d(Px, Py)/d(px, py) singular: not for L near the map's own
/// linear part) or the partial inversion does not converge.
GeneratingFunction generating_function(const SegmentMap& map, const SymplecticLinear& L);

/// The chord solve's fixed Jacobian: the inverse of the 2x2 block d(px, py)/d(Px, Py) of
/// the rows' linear part (row-major), for gradient rows `coef`.
void chord_inverse(const double* coef, double (&inv)[4]);
}  // namespace sextant
