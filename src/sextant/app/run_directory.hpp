#pragma once
// The run directory: one run at a time writes it (a lock released when the process ends,
// kill -9 included), an interrupted run's checkpoint is never overwritten by a new run,
// its files are checked writable before any tracking, and the files a scenario names
// are kept inside it so that DIR/scenario.yaml re-runs and resumes from DIR alone.
#include <functional>
#include <map>
#include <set>
#include <string>

#include "sextant/io/scenario.hpp"

namespace sextant {
class RunDirectory {
 public:
  enum class Mode { Fresh, Resume };
  /// Creates (Fresh) or opens (Resume) `dir`, locks it and removes the temporaries a
  /// killed writer left (NAME.tmp.PID). Fresh refuses a directory that holds an
  /// interrupted run (checkpoint.bin), removes every file the last run wrote (its
  /// manifest.txt lists them) and a finished run's summary.json (with a warning), so that
  /// nothing reads as complete, and nothing of the last run as this run's, until this run
  /// is. OutputError when it cannot be created or written, InputError when in use. At
  /// exit it writes manifest.txt (the files written here since it opened: DIR and its
  /// inputs/ and points/ folders) and removes the lock file.
  RunDirectory(const std::string& dir, Mode mode, const std::function<void(const std::string&)>& warn = {});
  ~RunDirectory();
  RunDirectory(const RunDirectory&) = delete;
  RunDirectory& operator=(const RunDirectory&) = delete;
  const std::string& path() const { return dir_; }

  /// A file as the manifest compares it: a rewrite (write_file_atomic renames a new
  /// inode into place) or an edit changes it.
  struct Stamp {
    unsigned long long inode;
    long long size, mtime_ns;
    bool operator==(const Stamp&) const = default;
  };

 private:
  static std::map<std::string, Stamp> stamps(const std::string& dir);
  static std::set<std::string> read_manifest(const std::string& dir);
  static std::size_t remove_listed_files(const std::string& dir);
  void write_manifest() const;

  std::string dir_;
  int lock_fd_ = -1;
  std::map<std::string, Stamp> before_;
  std::set<std::string> previous_;
};

/// The scenario keys that name files (resolved from the scenario's folder).
const std::vector<std::string>& file_keys();

/// Copies the files `sc` names into DIR/inputs/ and returns the scenario naming them
/// there (relative to DIR): the scenario.yaml a run directory keeps.
Scenario scenario_for_run_dir(const std::string& dir, const Scenario& sc);

/// scenario_for_run_dir, written to DIR/scenario.yaml (atomically).
void save_run_scenario(const std::string& dir, const Scenario& sc);
}  // namespace sextant
