#pragma once
#include <string>

#include "sextant/app/runner.hpp"

namespace sextant {
/// The run directory (README, "Run directory"): summary.json, particles.csv, timeseries.csv (per
/// controller period), run.h5 (per-turn data), scenario.yaml (resolved), provenance.json.
void write_run_outputs(const std::string& dir, const RunOutcome& run);

/// summary.json's `map` object as JSON text ("" in element mode): what Python's Run.map
/// gives too.
std::string map_summary_json(const RunOutcome& run);

/// A scan directory: scan.csv (one row per point), scan.json (fit, zero crossing),
/// scenario.yaml (the base scenario) and provenance.json.
void write_scan_outputs(const std::string& dir, const Scenario& base, const ScanResult& scan);
}  // namespace sextant
