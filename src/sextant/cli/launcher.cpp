// `sextant`: starts the build of sextant made for this CPU (src/sextant/dispatch/isa_level.hpp).
// It replaces itself (execv) with sextant-LEVEL from its own folder, so the program runs
// as the same process: arguments, environment, signals and exit status are its own. Built
// for the x86-64 baseline, whatever the levels. Exit 2 with the reason when no level can
// start (SEXTANT_LEVEL naming a level not built or beyond this CPU, a program missing).
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "sextant/dispatch/isa_level.hpp"

int main(int argc, char** argv) {
  (void)argc;
  std::vector<std::string> levels;
  for (const char *p = SEXTANT_BUILT_LEVELS, *q; *p; p = *q ? q + 1 : q) {
    q = std::strchr(p, ',');
    if (!q) q = p + std::strlen(p);
    levels.emplace_back(p, q);
  }
  std::vector<const char*> names;
  for (const auto& l : levels) names.push_back(l.c_str());
  char why[512] = "";
  const int i = sextant_choose_level(names.data(), static_cast<int>(names.size()), std::getenv("SEXTANT_LEVEL"), why,
                                     sizeof why);
  if (i < 0) {
    std::fprintf(stderr, "sextant: %s\n", why);
    return 2;
  }
  char self[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) {
    std::fprintf(stderr, "sextant: cannot find its own folder (/proc/self/exe: %s)\n", std::strerror(errno));
    return 2;
  }
  self[n] = '\0';
  std::string dir(self);
  dir.erase(dir.rfind('/') + 1);
  const std::string program = dir + "sextant-" + levels[static_cast<std::size_t>(i)];
  execv(program.c_str(), argv);
  std::fprintf(stderr, "sextant: cannot start %s (the build for this CPU): %s\n", program.c_str(),
               std::strerror(errno));
  return 2;
}
