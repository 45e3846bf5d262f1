#pragma once
// The map mode's proof: the same scenario run element by element and with maps, and
// their differences (sextant bench --set tracking.mode=map, tests).
#include <cstddef>
#include <string>
#include <vector>

#include "sextant/io/scenario.hpp"

namespace sextant {

struct MapAccuracy {
  double duration = 0;                   // storage time compared, s
  std::size_t particles = 0;
  double element_wall_seconds = 0, map_wall_seconds = 0;
  double map_build_seconds = 0;
  // Per-particle spin rates: the largest difference, and those of the parts of the
  // rate-vs-delta fit c0 + c1 delta + c2 delta^2 (even: c0 and c2 delta_rms^2; odd:
  // c1 delta_rms), rad/s.
  double spin_rate_max_error = 0;
  // Per-particle vertical spin rates (particles.csv vertical_spin_rate): the largest
  // difference, rad/s.
  double vertical_rate_max_error = 0;
  double even_part_error = 0, odd_part_error = 0;
  double delta_rms = 0;
  double spin_rate_mean_element = 0, spin_rate_mean_map = 0;
  // Final k_s of the first loop (T/m^2) and its relative difference.
  double final_ks_element = 0, final_ks_map = 0, final_ks_relative_error = 0;
  // The controller's per-period <s_x>: largest difference (rad) and largest value.
  double mean_sx_max_error = 0, mean_sx_max = 0;
  // Linear Courant-Snyder actions at the polarimeter (dispersion removed) of the final
  // beam: largest relative difference over the particles, horizontal and vertical.
  double action_x_max_relative_error = 0, action_y_max_relative_error = 0;
  // Losses in each mode.
  std::size_t lost_element = 0, lost_map = 0;
  // The map run's shadow check (MapDomain): its verdict and its largest spin-rate error.
  bool shadow_passed = true;
  double shadow_spin_rate_error = 0;
  int64_t outside_domain = 0;
};

/// Runs `sc` (its own tracking.mode ignored) for `duration` s of storage in both modes,
/// the map mode with the scenario's tracking.map.* settings, on `threads` threads.
MapAccuracy compare_map_to_elements(const Scenario& sc, double duration, int threads);
}  // namespace sextant
