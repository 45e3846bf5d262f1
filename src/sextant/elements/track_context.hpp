#pragma once
#include <cstdint>

#include "sextant/integrators/kinematics.hpp"

namespace sextant {
/// What an element's push needs besides its own constants.
struct TrackContext {
  Kinematics kin;
  bool spin = true;
  int64_t turn = 0;
};

/// Uniform magnetic field over the ring (the paper's stray vertical field B_V and an
/// optional radial one), normalised q B/p0 in 1/m; every element adds it.
struct UniformField {
  double bx = 0.0, by = 0.0;
  bool zero() const { return bx == 0.0 && by == 0.0; }
};
}  // namespace sextant
