#include "sextant/app/resources.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "sextant/control/control_system.hpp"
#include "sextant/core/error.hpp"
#include "sextant/diagnostics/turn_record.hpp"

namespace sextant {
namespace {
std::string gib(double b) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g GiB", b / (1024.0 * 1024.0 * 1024.0));
  return buf;
}
}  // namespace

double default_memory_limit_bytes() {
  double phys = static_cast<double>(::sysconf(_SC_PHYS_PAGES)) * static_cast<double>(::sysconf(_SC_PAGESIZE));
  std::ifstream cg("/sys/fs/cgroup/memory.max");  // cgroup v2; "max" when unlimited
  std::string v;
  if (cg >> v && v != "max") {
    try {
      phys = std::min(phys, std::stod(v));
    } catch (const std::exception&) {
    }
  }
  return 0.8 * phys;
}

ResourceEstimate estimate_resources(const Scenario& sc, const Ring& ring, int64_t turns, int threads) {
  const Settings& s = sc.settings();
  const double n = static_cast<double>(s.beam.particles);
  const double t = static_cast<double>(turns);
  double b = 64.0 * (1 << 20);                                 // the program and its libraries
  b += n * 2048.0;                                             // beam, lanes, fits, results
  b += static_cast<double>(ring.elements.size()) * 4096.0;     // elements, caches, fingerprints
  b += std::min(t + 1.0, static_cast<double>(kMaxTurnSamples)) * 80.0;  // beam means, kept (strided) and written
  if (s.output.hdf5) {
    const double stride = s.output.record_stride > 0 ? static_cast<double>(s.output.record_stride)
                                                     : std::max(1.0, std::ceil(t / 20000.0));
    b += 2.0 * (std::floor(t / stride) + 1.0) * n * 4.0 * 8.0;  // the record and its HDF5 image
  }
  const double periods = s.control.pid.period > 0 ? s.tracking.duration / s.control.pid.period : 0.0;
  b += std::min(periods, static_cast<double>(kMaxControlSamples)) * 600.0;  // control samples, timeseries.csv
  std::size_t monitors = 0;
  for (const auto& e : ring.elements) monitors += std::holds_alternative<Monitor>(e) ? 1 : 0;
  b += static_cast<double>(monitors) * t * 160.0;              // monitor series and their output
  ResourceEstimate e;
  e.memory_bytes = b;
  if (s.tracking.memory_limit > 0) {
    e.limit_bytes = s.tracking.memory_limit * 1024.0 * 1024.0 * 1024.0;
    e.limit_source = sc.key_of(&s.tracking.memory_limit);
  } else {
    e.limit_bytes = default_memory_limit_bytes();
    e.limit_source = "80 % of this machine's memory";
  }
  e.particle_turns = n * t;
  // (map mode was estimated at the element-mode rate: 1e6 s of storage read 1.6e8 s)
  e.rate = s.tracking.mode == "map" ? kPlanningRateMap : kPlanningRate;
  e.seconds = e.particle_turns / (e.rate * std::max(1, threads));
  return e;
}

std::string ResourceEstimate::describe() const {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%.3g particle-turns (about %.3g s at %.0e particle-turns/s per thread); memory about %s (limit %s, %s)",
                particle_turns, seconds, rate, gib(memory_bytes).c_str(), gib(limit_bytes).c_str(),
                limit_source.c_str());
  return buf;
}

void check_held_record(double records, std::size_t particles, double bytes_per_particle, const std::string& where,
                       const std::string& what, const std::string& advice) {
  if (records * static_cast<double>(particles) * bytes_per_particle <= kMaxHeldRecordBytes) return;
  throw InputError(where + ": " + std::to_string(static_cast<long long>(records)) + " " + what + " of " +
                   std::to_string(particles) + " particles would hold more than " + gib(kMaxHeldRecordBytes) +
                   " until they are written: " + advice);
}

void check_resources(const ResourceEstimate& e, const Scenario& sc) {
  if (e.memory_bytes <= e.limit_bytes) return;
  const Settings& s = sc.settings();
  throw InputError("the run would need about " + gib(e.memory_bytes) + " of memory, more than its limit of " +
                   gib(e.limit_bytes) + " (" + e.limit_source + "): " + std::to_string(s.beam.particles) +
                   " particles over " + std::to_string(static_cast<long long>(e.particle_turns / std::max(1.0, static_cast<double>(s.beam.particles)))) +
                   " turns; shorten tracking.duration, use fewer particles, a larger output.record_stride, or raise "
                   "tracking.memory_limit");
}
}  // namespace sextant
