#pragma once
// What a run will need, estimated from its scenario before anything is allocated: a run
// that cannot fit is refused (exit 2, with the estimate) instead of growing until the
// kernel kills it; `sextant check` prints the same estimate.
#include <cstdint>
#include <string>

#include "sextant/io/scenario.hpp"
#include "sextant/lattice/ring.hpp"

namespace sextant {
struct ResourceEstimate {
  double memory_bytes = 0;  // peak resident memory, a deliberate over-estimate
  double limit_bytes = 0;   // what the run may use
  std::string limit_source; // where the limit comes from
  double particle_turns = 0;
  double seconds = 0;       // rough wall time at kPlanningRate (map mode: kPlanningRateMap) per thread
  double rate = 0;          // the planning rate used, particle-turns/s per thread
  std::string describe() const;
};

/// Particle-turns per second per thread assumed by the time estimate (the element-mode
/// tracker does 1.2e5 to 2.4e5 on one core of the development machine; half of the lower).
inline constexpr double kPlanningRate = 6e4;
/// The same for map mode: on one core of the development machine (AMD EPYC, hybrid696,
/// 74 particles, PID on, run.h5 off) 0.25 s of storage took 0.56 s more than 0.05 s, i.e.
/// 6.8e6 particle-turns/s; a third of that, for rings of more stretches and the output.
inline constexpr double kPlanningRateMap = 2e6;
/// A run estimated to take longer than this (wall seconds) says so as it starts.
inline constexpr double kLongRunSeconds = 3600.0;

/// The machine's memory that a run may use by default: 80 % of the smaller of the
/// physical memory and the control group's limit.
double default_memory_limit_bytes();

ResourceEstimate estimate_resources(const Scenario& sc, const Ring& ring, int64_t turns, int threads);

/// InputError with the estimate when it exceeds the limit.
void check_resources(const ResourceEstimate& e, const Scenario& sc);

/// The most a record held in memory until the end of a run, when it is written, may take
/// (beam.h5's snapshots, the record of sextant.track): 1 GiB.
inline constexpr double kMaxHeldRecordBytes = 1024.0 * 1024.0 * 1024.0;
/// InputError "WHERE: R WHAT of N particles would hold more than 1 GiB until ...: ADVICE"
/// when `records` records of `particles` particles at `bytes_per_particle` each exceed
/// kMaxHeldRecordBytes.
void check_held_record(double records, std::size_t particles, double bytes_per_particle, const std::string& where,
                       const std::string& what, const std::string& advice);
}  // namespace sextant
