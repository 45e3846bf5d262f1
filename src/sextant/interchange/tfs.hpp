#pragma once
// MAD-X TFS ("Table File System") layout of sextant's linear optics: the Twiss table
// `sextant optics --tfs FILE` writes. Layout as MAD-X writes its TWISS table (MAD-X user
// guide, "Table File System"): `@ NAME %type value` header lines, a `*` line of column
// names, a `$` line of column formats, then one row per element exit, strings quoted.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "sextant/lattice/ring.hpp"
#include "sextant/optics/optics.hpp"

namespace sextant {

/// The Twiss rows' names made unique as MAD-X's tables make them: a name that occurs more
/// than once gets its occurrence, "QF0:1", "QF0:2"; an unnamed element is "ELEMENT<row>".
std::vector<std::string> unique_row_names(const std::vector<TwissPoint>& rows);

/// The TFS text of the Twiss table of `ring` from `o` (compute_optics with Twiss), with
/// MAD-X's names and meanings: DX, DPX, DY, DPY, DQ1, DQ2 are derivatives by PT = Delta E
/// / (p0 c), as MAD-X's (1/beta0 times the derivative by delta); the same by delta = dp/p0
/// are DX_DELTA, DPX_DELTA, DY_DELTA, DPY_DELTA, DQ1_DELTA, DQ2_DELTA. X, PX, Y, PY: the
/// closed orbit (m, P/p0) in the beam's own frame. Header: MAD-X's TWISS summary (NAME,
/// TYPE, SEQUENCE, PARTICLE, MASS, CHARGE, ENERGY, PC, GAMMA in GeV and e; LENGTH, ALFA,
/// GAMMATR, Q1, Q2, DQ1, DQ2, DXMAX ... DYRMS, DELTAP) and ETA (slip factor), QS,
/// DISPERSION, ORIGIN. Rows: RING$START at s = 0, every element's exit (NAME unique,
/// KEYWORD, L), RING$END.
/// The spin part (`sextant optics --spin --tfs`): header numbers and strings after the
/// Twiss summary, and per row the closed spin solution n0 in the beam's frame as columns
/// SPIN_X (radial), SPIN_Y (vertical), SPIN_Z (along s) — Xsuite's twiss(spin=True)
/// names; MAD-X has no spin. `n0` is one per Twiss row, or empty (n0 has no direction:
/// no SPIN columns).
struct TfsSpin {
  std::vector<std::pair<std::string, double>> numbers;
  std::vector<std::pair<std::string, std::string>> strings;
  std::vector<std::array<double, 3>> n0;
};
std::string tfs_twiss(const Ring& ring, const OpticsResult& o, const TfsSpin* spin = nullptr);

}  // namespace sextant
