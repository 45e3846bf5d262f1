#include "sextant/app/run_directory.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "sextant/core/error.hpp"
#include "sextant/core/yaml_document.hpp"
#include "sextant/io/output.hpp"

namespace sextant {
namespace {
bool exists(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0;
}
}  // namespace

namespace {
// NAME.tmp.PID of a file sextant writes in a run directory (write_file_atomic), or in its
// inputs/ folder (the copies of the input files: ring-, ramp-, beam-).
bool is_own_temporary(const std::string& name, bool inputs) {
  const std::size_t at = name.rfind(".tmp.");
  if (at == std::string::npos || at == 0) return false;
  const std::string pid = name.substr(at + 5), base = name.substr(0, at);
  if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) return false;
  if (inputs) return base.rfind("ring-", 0) == 0 || base.rfind("ramp-", 0) == 0 || base.rfind("beam-", 0) == 0;
  static const char* const own[] = {"summary.json", "particles.csv",   "timeseries.csv", "run.h5",
                                    "beam.h5",      "scenario.yaml",   "provenance.json", "checkpoint.bin",
                                    "scan.csv",     "scan.json"};
  for (const char* o : own)
    if (base == o) return true;
  return false;
}
}  // namespace

RunDirectory::RunDirectory(const std::string& dir, Mode mode, const std::function<void(const std::string&)>& warn)
    : dir_(dir) {
  if (mode == Mode::Fresh) make_dir(dir);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw InputError(dir + ": not a run directory (" + std::strerror(errno) + ")");
  const std::string lock = dir + "/.lock";
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) throw OutputError(lock + ": cannot write in the run directory (" + std::strerror(errno) + ")");
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;
    throw InputError(dir + ": another sextant run is writing this directory (choose another -o)");
  }
  // A constructor that throws runs no destructor: release the lock here.
  struct Release {
    int& fd;
    bool keep = false;
    ~Release() {
      if (!keep && fd >= 0) {
        ::close(fd);
        fd = -1;
      }
    }
  } release{lock_fd_};
  // Temporaries of a writer that was killed (kill -9 mid-write leaves NAME.tmp.PID):
  // with the lock held, no other sextant writes here, so every one of them is stale. Only
  // sextant's own: NAME one of the files it writes here, PID digits; anything else that
  // has ".tmp." in its name (a user's thesis.tmp.tex in `-o .`) is not touched.
  for (const bool inputs : {false, true}) {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(inputs ? dir + "/inputs" : dir, ec)) {
      const std::string name = e.path().filename().string();
      if (is_own_temporary(name, inputs) && e.is_regular_file(ec)) std::filesystem::remove(e.path(), ec);
    }
  }
  if (mode == Mode::Fresh) {
    if (exists(dir + "/checkpoint.bin"))
      throw InputError(dir +
                       " holds an interrupted run (checkpoint.bin): continue it with `sextant run --resume " + dir +
                       "`, or remove the directory, or write elsewhere with -o");
    if (exists(dir + "/summary.json")) {
      if (warn) warn("replacing the finished run in " + dir + "/");
      if (::unlink((dir + "/summary.json").c_str()) != 0)
        throw OutputError(dir + "/summary.json: cannot remove the previous run's summary (" +
                          std::strerror(errno) + ")");
    }
  }
  release.keep = true;
}

RunDirectory::~RunDirectory() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the lock (the file stays: removing it would race)
}

namespace {
// The keys that name input files, by their fields, and the prefix of each one's copy.
struct FileKey {
  const char* prefix;
  const std::string& (*field)(const Settings&);
  std::size_t max_bytes;  // larger is refused before it is copied (the readers' own limits)
};
// A beam file of 1 GiB holds 1.3e7 particles of every record in double: beyond what a
// run holds in memory anyway (check_held_record, app/resources.hpp).
constexpr std::size_t kMaxBeamFileBytes = std::size_t(1) << 30;
const FileKey kFileKeys[] = {
    {"ring-", [](const Settings& s) -> const std::string& { return s.ring.lattice_file; }, kMaxYamlFileBytes},
    {"ramp-", [](const Settings& s) -> const std::string& { return s.control.ramp.file; }, kMaxYamlFileBytes},
    {"beam-", [](const Settings& s) -> const std::string& { return s.beam.file; }, kMaxBeamFileBytes},
};
}  // namespace

const std::vector<std::string>& file_keys() {
  static const std::vector<std::string> k = [] {
    const Scenario sc = load_scenario("", {});
    std::vector<std::string> v;
    for (const FileKey& f : kFileKeys) v.push_back(sc.key_of(&f.field(sc.settings())));
    return v;
  }();
  return k;
}

Scenario scenario_for_run_dir(const std::string& dir, const Scenario& sc) {
  Scenario out = sc;
  for (const FileKey& f : kFileKeys) {
    const std::string& key = sc.key_of(&f.field(sc.settings()));
    const std::string& value = sc.str(key);
    if (value.empty()) continue;
    const std::string from = sc.resolve(value);
    const std::string base = std::filesystem::path(value).filename().string();
    std::error_code ec;
    if (std::filesystem::equivalent(std::filesystem::path(from).parent_path(), dir + "/inputs", ec)) {
      out.set(key, "inputs/" + base, "kept in the run directory");  // already here (a resumed run)
      continue;
    }
    // Checked before the copy: a FIFO or a device would block or never end the copy, a
    // huge file fill the disk, before the reader that refuses them is reached.
    struct stat st {};
    if (::stat(from.c_str(), &st) != 0)
      throw InputError(sc.where(&f.field(sc.settings())) + ": " + from + ": cannot open (" + std::strerror(errno) + ")");
    if (!S_ISREG(st.st_mode))
      throw InputError(sc.where(&f.field(sc.settings())) + ": " + from +
                       ": not a regular file (a FIFO, device or directory cannot be an input file)");
    if (static_cast<std::size_t>(st.st_size) > f.max_bytes)
      throw InputError(sc.where(&f.field(sc.settings())) + ": " + from + ": " + std::to_string(st.st_size) +
                       " bytes, more than such an input may have (" + std::to_string(f.max_bytes) + ")");
    const std::string name = std::string("inputs/") + f.prefix + base;
    make_dir(dir + "/inputs");
    copy_file_atomic(from, dir + "/" + name);
    out.set(key, name, "kept in the run directory");
  }
  return out;
}

void save_run_scenario(const std::string& dir, const Scenario& sc) {
  write_file_atomic(dir + "/scenario.yaml", scenario_for_run_dir(dir, sc).to_yaml(true));
}
}  // namespace sextant
