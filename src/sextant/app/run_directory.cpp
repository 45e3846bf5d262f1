#include "sextant/app/run_directory.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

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
                                    "scan.csv",     "scan.json",       "manifest.txt"};
  for (const char* o : own)
    if (base == o) return true;
  // output.openpmd_encoding = file: beam_TURN.h5
  return base.size() > 8 && base.rfind("beam_", 0) == 0 && base.ends_with(".h5") &&
         base.find_first_not_of("0123456789", 5) == base.size() - 3;
}
}  // namespace

RunDirectory::RunDirectory(const std::string& dir, Mode mode, const std::function<void(const std::string&)>& warn)
    : dir_(dir) {
  if (mode == Mode::Fresh) make_dir(dir);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw InputError(dir + ": not a run directory (" + std::strerror(errno) + ")");
  const std::string lock = dir + "/.lock";
  // The holder removes the lock file at exit, so a lock taken on a file that is no longer
  // DIR/.lock (removed between our open and our flock) is no lock: take it again.
  for (int attempt = 0;; ++attempt) {
    lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (lock_fd_ < 0) throw OutputError(lock + ": cannot write in the run directory (" + std::strerror(errno) + ")");
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(lock_fd_);
      lock_fd_ = -1;
      throw InputError(dir + ": another sextant run is writing this directory (choose another -o)");
    }
    struct stat held {}, named {};
    if (::fstat(lock_fd_, &held) == 0 && ::lstat(lock.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
        held.st_dev == named.st_dev)
      break;
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (attempt == 10) throw InputError(dir + ": another sextant run is writing this directory (choose another -o)");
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
    // The last run's files go first (its manifest names them), so that nothing of it is
    // read as this run's: a scan of 10 points followed by one of 3 leaves no points/003.
    const bool finished = exists(dir + "/summary.json");
    const std::size_t removed = remove_listed_files(dir);
    if (warn && finished)
      warn("replacing the finished run in " + dir + "/ (" + std::to_string(removed) + " files it wrote removed)");
    else if (warn && removed > 0)
      warn("removed the " + std::to_string(removed) + " files the last run wrote in " + dir + "/");
    if (exists(dir + "/summary.json") && ::unlink((dir + "/summary.json").c_str()) != 0)
      throw OutputError(dir + "/summary.json: cannot remove the previous run's summary (" + std::strerror(errno) +
                        ")");
  } else {
    previous_ = read_manifest(dir);  // a resumed run lists what the interrupted one wrote too
  }
  before_ = stamps(dir);
  release.keep = true;
}

RunDirectory::~RunDirectory() {
  if (lock_fd_ < 0) return;
  try {
    write_manifest();
  } catch (const std::exception&) {
    // A full disk: the next run then replaces only summary.json and the files it writes.
  }
  ::unlink((dir_ + "/.lock").c_str());  // while still held: see the constructor
  ::close(lock_fd_);
}

namespace {
constexpr const char* kManifest = "manifest.txt";

// The folders a run writes below DIR; nothing else is walked (`-o .` in a home folder).
bool own_folder(const std::string& rel) { return rel == "inputs" || rel == "points" || rel.rfind("points/", 0) == 0; }

void walk(const std::string& dir, const std::string& rel, std::map<std::string, RunDirectory::Stamp>& out) {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(rel.empty() ? dir : dir + "/" + rel, ec)) {
    const std::string name = e.path().filename().string();
    const std::string r = rel.empty() ? name : rel + "/" + name;
    struct stat st {};
    if (::lstat(e.path().c_str(), &st) != 0) continue;
    if (S_ISDIR(st.st_mode)) {
      if (own_folder(r)) walk(dir, r, out);
    } else if (S_ISREG(st.st_mode) && r != kManifest && r != ".lock") {
      out[r] = {st.st_ino, st.st_size, st.st_mtim.tv_sec * 1000000000LL + st.st_mtim.tv_nsec};
    }
  }
}
}  // namespace

std::map<std::string, RunDirectory::Stamp> RunDirectory::stamps(const std::string& dir) {
  std::map<std::string, Stamp> out;
  walk(dir, "", out);
  return out;
}

std::set<std::string> RunDirectory::read_manifest(const std::string& dir) {
  std::set<std::string> out;
  std::ifstream in(dir + "/" + kManifest);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') out.insert(line);
  return out;
}

std::size_t RunDirectory::remove_listed_files(const std::string& dir) {
  std::size_t removed = 0;
  std::set<std::string> folders;
  for (const std::string& rel : read_manifest(dir)) {
    // Only a plain relative path inside DIR's own folders, through real folders (no
    // symbolic link), to a regular file: a hand-edited or corrupt manifest removes nothing else.
    const std::filesystem::path p(rel);
    if (p.is_absolute() || rel.find("..") != std::string::npos) continue;
    const std::string parent = p.parent_path().string();
    if (!parent.empty() && !own_folder(parent)) continue;
    bool plain = true;
    std::string at = dir;
    for (const auto& part : p.parent_path()) {
      at += "/" + part.string();
      struct stat st {};
      if (::lstat(at.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) plain = false;
    }
    struct stat st {};
    const std::string path = dir + "/" + rel;
    if (!plain || ::lstat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (::unlink(path.c_str()) != 0)
      throw OutputError(path + ": cannot remove the last run's file (" + std::strerror(errno) + ")");
    ++removed;
    for (std::filesystem::path f = p.parent_path(); !f.empty(); f = f.parent_path()) folders.insert(f.string());
  }
  // Folders it leaves empty, deepest first (rmdir refuses one that still holds anything).
  for (auto f = folders.rbegin(); f != folders.rend(); ++f) ::rmdir((dir + "/" + *f).c_str());
  ::unlink((dir + "/" + kManifest).c_str());
  return removed;
}

void RunDirectory::write_manifest() const {
  std::set<std::string> wrote;
  for (const auto& [rel, now] : stamps(dir_)) {
    const auto was = before_.find(rel);
    if (was == before_.end() || !(was->second == now) || previous_.count(rel)) wrote.insert(rel);
  }
  std::ostringstream o;
  o << "# The files the last sextant run wrote in this folder; the next run into it removes them first.\n";
  for (const std::string& rel : wrote) o << rel << "\n";
  write_file_atomic(dir_ + "/" + kManifest, o.str());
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
