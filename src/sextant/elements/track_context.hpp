#pragma once
#include <cstdint>

#include "sextant/physics/kinematics.hpp"

namespace sextant {
/// What an element's push needs besides its own constants.
struct TrackContext {
  Kinematics kin;
  bool spin = true;
  int64_t turn = 0;
  // The RF system's noise this turn (tracking/rf_noise.hpp): added to every cavity's
  // phase (rad); every cavity's voltage times (1 + rf_amplitude_noise); the sum of the
  // frequency noise's df/f over the turns before (a cavity's phase moves by 2 pi h times it).
  double rf_phase_noise = 0.0;
  double rf_amplitude_noise = 0.0;
  double rf_frequency_sum = 0.0;
};
}  // namespace sextant
