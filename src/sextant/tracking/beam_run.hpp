#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sextant/core/particles.hpp"
#include "sextant/lattice/ring.hpp"

namespace sextant {

struct RunSettings {
  int64_t turns = 0;
  double fit_start = 0.0;                // s: samples before this time are not fitted
  int threads = 0;                       // 0 = OpenMP default
  int64_t turns_per_sample = 1;          // timeseries: one row per this many turns (averaged)
  std::function<void(double)> progress;  // fraction done, called from the main thread
};

struct ParticleResult {
  double delta = 0, x0 = 0, px0 = 0, y0 = 0, py0 = 0;
  double spin_rate = 0;        // d(theta)/dt, theta = atan2(s_x, s_s) unwrapped, rad/s
  double spin_rate_error = 0;  // standard error of that fit
  double sx_rate = 0;          // d(s_x)/dt, least squares, 1/s
  double sx = 0, sy = 0, ss = 1;
  bool lost = false;
  int64_t lost_turn = -1;
  std::string lost_element;
};

struct TimeSample {
  double time, mean_sx, mean_sy, mean_ss, polarization;
};

struct RunResult {
  std::vector<ParticleResult> particles;
  std::vector<TimeSample> series;
  int64_t turns = 0;
  double duration = 0, wall_seconds = 0;
  int threads = 1;
  double spin_rate_mean = 0, spin_rate_rms = 0, spin_coherence_time = 0;  // SCT = 1 rad / rms (inf if rms = 0)
  double polarization = 0, inplane_polarization = 0;
  double final_sextupole_strength = 0;
  std::size_t lost = 0;
};

/// Tracks the beam for settings.turns turns, observing every particle at the
/// polarimeter (s = 0) after every turn at the particle's own arrival time
/// t = n T0 - tau/c. Threads over particles; results do not depend on the thread count
/// (each particle is independent, the beam sums are made in a fixed order).
RunResult run_beam(Ring& ring, Particles& beam, const std::vector<double>& deltas, const RunSettings& settings);

/// Spin coherence time from a set of rates: 1 rad over their rms spread (s).
double spin_coherence_time(const std::vector<double>& rates);
}  // namespace sextant
