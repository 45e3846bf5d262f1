#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "sextant/io/scenario.hpp"

namespace sextant {
/// Writes `text` to `path` atomically: a temporary file in the same folder, then rename,
/// so that a reader never sees half a file.
/// Every failure (disk full, permissions, a target that is a device node, a symbolic link
/// or a directory, which are never replaced) is an OutputError naming the path and the
/// reason, with the temporary removed.
void write_file_atomic(const std::string& path, const std::string& text);

/// A copy of the file `from` at `to`, written as write_file_atomic writes.
void copy_file_atomic(const std::string& from, const std::string& to);

/// The version (CMakeLists.txt's project VERSION, which pip's metadata and Python's
/// sextant.__version__ take too) and the git revision it was built from.
const char* sextant_version();
const char* sextant_git_revision();
/// The instruction-set level this program was built for (x86-64, x86-64-v3, x86-64-v4,
/// native: CMake's SEXTANT_LEVELS).
const char* sextant_build_level();

/// Version, git revision, seed, threads, host time.
nlohmann::json provenance(const Scenario& sc, int threads);

/// Creates a folder and its parents (InputError naming it when that fails).
void make_dir(const std::string& dir);

/// JSON number or null for a non-finite value.
nlohmann::json number_or_null(double v);
}  // namespace sextant
