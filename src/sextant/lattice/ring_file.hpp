#pragma once
#include <string>

#include "sextant/lattice/ring.hpp"

namespace sextant {
/// Reads a ring description (YAML):
///   elements:                         # named element definitions, SI units
///     D:  {type: deflector, length: 6.85, radius: 52.33, field_index: 1}
///     QF: {type: quadrupole, length: 0.4, gradient: 0.05, sextupole: 0}
///     O:  {type: drift, length: 3.625}
///     RF: {type: rf_cavity, voltage: 1890, harmonic: 80}
///     B:  {type: sector_dipole, length: 2, radius: 10}
///   sequence:                         # names, or {repeat: N, sequence: [...]}
///     - {repeat: 24, sequence: [D, O, QF, O, D, O, QD, O]}
/// A polarimeter marker is put at s = 0. Knobs quadrupole.gradient (|g|, keeping each
/// quad's sign) and sextupole.strength (k_s times the sign of each quad's gradient).
Ring load_ring_file(const std::string& path, const Reference& ref, const StepperSettings& deflector,
                    const StepperSettings& magnet);
}  // namespace sextant
