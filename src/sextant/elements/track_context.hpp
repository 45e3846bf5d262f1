#pragma once
#include <cstdint>

#include "sextant/physics/kinematics.hpp"

namespace sextant {
/// What an element's push needs besides its own constants.
struct TrackContext {
  Kinematics kin;
  bool spin = true;
  int64_t turn = 0;
};
}  // namespace sextant
