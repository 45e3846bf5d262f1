#pragma once
// MAD-X TFS ("Table File System") layout of sextant's linear optics: the Twiss table
// `sextant optics --tfs FILE` writes. Layout as MAD-X writes its TWISS table (MAD-X user
// guide, "Table File System"): `@ NAME %type value` header lines, a `*` line of column
// names, a `$` line of column formats, then one row per element exit, strings quoted.
#include <string>

#include "sextant/lattice/ring.hpp"
#include "sextant/optics/optics.hpp"

namespace sextant {

/// The TFS text of the Twiss table of `ring` from `o` (compute_optics with Twiss).
/// Header: NAME, TYPE, SEQUENCE, PARTICLE, MASS, CHARGE, ENERGY, PC, GAMMA (GeV, e),
/// LENGTH, ALFA (momentum compaction), GAMMATR, Q1, Q2, DQ1, DQ2, ETA (slip factor), QS,
/// ORIGIN and DISPERSION (the definition of DX, DPX). Columns: NAME S BETX ALFX MUX BETY
/// ALFY MUY DX DPX (MU in units of 2 pi, DX and DPX with respect to delta = dp/p0, DQ
/// with respect to delta). A first row "START" at s = 0, then every element's exit.
std::string tfs_twiss(const Ring& ring, const OpticsResult& o);

}  // namespace sextant
