#include "sextant/io/output.hpp"

#include "sextant_git_revision.h"  // generated at build time (cmake/git_revision.cmake)

#include "sextant/core/simd.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sextant/core/error.hpp"

namespace sextant {

namespace {
std::string reason() { return std::strerror(errno); }

// What is at `path`, if not a regular file ("" for a regular file or nothing).
std::string not_regular(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return "";
  if (S_ISREG(st.st_mode)) return "";
  if (S_ISLNK(st.st_mode)) return "a symbolic link";
  if (S_ISDIR(st.st_mode)) return "a directory";
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) return "a device";
  return "not a regular file";
}
}  // namespace

void write_file_atomic(const std::string& path, const std::string& text) {
  // Never replace what is not a plain file: as root a rename would put a regular file
  // in place of a device node (/dev/full) or a symbolic link.
  if (const std::string what = not_regular(path); !what.empty())
    throw OutputError(path + ": is " + what + "; sextant replaces only regular files (choose another path)");
  // NAME.tmp.PID, NAME cut so that the temporary's name fits NAME_MAX (255 bytes) when
  // NAME itself does (a 250-character name failed "File name too long").
  const std::string suffix = ".tmp." + std::to_string(::getpid());
  const std::size_t slash = path.rfind('/');
  const std::size_t base = slash == std::string::npos ? 0 : slash + 1;
  std::string tmp = path;
  if (tmp.size() - base + suffix.size() > 255 && tmp.size() - base <= 255) tmp.resize(base + 255 - suffix.size());
  tmp += suffix;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw OutputError(path + ": cannot write (" + reason() + ")");
  auto fail = [&](const char* what) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw OutputError(path + ": " + what + " (" + std::strerror(e) + ")" +
                      (e == ENOSPC || e == EFBIG ? ": the disk is full or the file-size limit reached" : ""));
  };
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 && errno != EINVAL) fail("write failed at sync");
  if (::close(fd) != 0) {
    const std::string why = reason();
    ::unlink(tmp.c_str());
    throw OutputError(path + ": write failed at close (" + why + ")");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = reason();
    ::unlink(tmp.c_str());
    throw OutputError(path + ": cannot rename into place (" + why + ")");
  }
}

void copy_file_atomic(const std::string& from, const std::string& to) {
  std::ifstream in(from, std::ios::binary);
  if (!in) throw InputError(from + ": cannot open (" + reason() + ")");
  std::ostringstream b;
  b << in.rdbuf();
  if (in.bad()) throw InputError(from + ": cannot read (" + reason() + ")");
  write_file_atomic(to, b.str());
}

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

const char* sextant_version() { return SEXTANT_VERSION; }
const char* sextant_git_revision() { return SEXTANT_GIT_REVISION; }
const char* sextant_build_level() { return SEXTANT_BUILD_LEVEL; }

nlohmann::json provenance(const Scenario& sc, int threads) {
  const std::time_t now = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return {{"program", "sextant"},
          {"version", sextant_version()},
          {"git_revision", sextant_git_revision()},
          {"build_level", sextant_build_level()},
          {"simd_lanes", kLanes},
          {"seed", sc.settings().beam.seed},
          {"threads", threads},
          {"scenario_file", sc.source_file},
          {"created", buf}};
}

void make_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError(dir + ": cannot create output folder (" + ec.message() + ")");
}
}  // namespace sextant
