#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "sextant/io/scenario.hpp"
#include "sextant/tracking/beam_run.hpp"

namespace sextant {
struct RunOutcome;
struct ScanResult;
}  // namespace sextant

namespace sextant {
/// Writes `text` to `path` atomically: a temporary file in the same folder, then rename,
/// so that a reader never sees half a file.
void write_file_atomic(const std::string& path, const std::string& text);

/// Version, git revision, seed, threads, host time.
nlohmann::json provenance(const Scenario& sc, int threads);

/// The run directory of SPEC 3: summary.json, particles.csv, timeseries.csv (per
/// controller period), run.h5 (per-turn data), scenario.yaml (resolved), provenance.json.
void write_run_outputs(const std::string& dir, const RunOutcome& run);

/// A scan directory: scan.csv (one row per point), scan.json (fit, zero crossing),
/// scenario.yaml (the base scenario) and provenance.json.
void write_scan_outputs(const std::string& dir, const Scenario& base, const ScanResult& scan);

/// JSON number or null for a non-finite value.
nlohmann::json number_or_null(double v);
}  // namespace sextant
