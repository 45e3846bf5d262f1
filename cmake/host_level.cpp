// Prints the highest x86-64 level this machine runs (CMake's SEXTANT_LEVELS=host), with the
// launcher's own code.
#include <cstdio>

#include "sextant/dispatch/isa_level.cpp"

int main() {
  const char* const names[] = {"x86-64", "x86-64-v2", "x86-64-v3", "x86-64-v4"};
  std::printf("%s", names[sextant_cpu_rank()]);
}
