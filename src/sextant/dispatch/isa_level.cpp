#include "sextant/dispatch/isa_level.hpp"

#include <cpuid.h>

#include <cstdio>
#include <cstring>
#include <string>

namespace {
const char* const kLevels[] = {"x86-64", "x86-64-v2", "x86-64-v3", "x86-64-v4", "native"};
constexpr int kNative = 4;

std::string built_list(const char* const* built, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + std::string(built[i]);
  return s.empty() ? "none" : s;
}

struct Regs {
  unsigned a = 0, b = 0, c = 0, d = 0;
};
bool leaf(unsigned l, Regs& r) { return __get_cpuid_count(l, 0, &r.a, &r.b, &r.c, &r.d) != 0; }
bool bit(unsigned reg, int n) { return ((reg >> n) & 1u) != 0; }
unsigned long long xgetbv0() {
  unsigned lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  return (static_cast<unsigned long long>(hi) << 32) | lo;
}

void say(char* why, int why_size, const std::string& text) {
  if (why && why_size > 0) std::snprintf(why, static_cast<std::size_t>(why_size), "%s", text.c_str());
}
}  // namespace

extern "C" {

int sextant_level_rank(const char* level) {
  if (!level) return -1;
  for (int r = 0; r <= kNative; ++r)
    if (std::strcmp(level, kLevels[r]) == 0) return r;
  return -1;
}

int sextant_cpu_rank() {
  // The psABI's levels, feature by feature from CPUID; AVX and AVX-512 count only when the
  // OS saves their registers (OSXSAVE, then XCR0's SSE/AVX and opmask/ZMM state bits).
  Regs l1, l7, e1;
  if (!leaf(1, l1)) return 0;
  if (!leaf(7, l7)) l7 = {};
  if (!leaf(0x80000001u, e1)) e1 = {};
  const bool v2 = bit(l1.c, 0) && bit(l1.c, 9) && bit(l1.c, 13) && bit(l1.c, 19) && bit(l1.c, 20) &&
                  bit(l1.c, 23) && bit(e1.c, 0);  // SSE3 SSSE3 CMPXCHG16B SSE4.1 SSE4.2 POPCNT LAHF
  if (!v2) return 0;
  const bool osxsave = bit(l1.c, 27);
  const unsigned long long xcr0 = osxsave ? xgetbv0() : 0;
  const bool avx_state = (xcr0 & 0x6) == 0x6;
  const bool v3 = avx_state && bit(l1.c, 12) && bit(l1.c, 22) && bit(l1.c, 28) && bit(l1.c, 29) &&
                  bit(l7.b, 3) && bit(l7.b, 5) && bit(l7.b, 8) &&
                  bit(e1.c, 5);  // FMA MOVBE AVX F16C BMI1 AVX2 BMI2 LZCNT
  if (!v3) return 1;
  const bool zmm_state = (xcr0 & 0xe6) == 0xe6;
  const bool v4 = zmm_state && bit(l7.b, 16) && bit(l7.b, 17) && bit(l7.b, 28) && bit(l7.b, 30) &&
                  bit(l7.b, 31);  // AVX512F DQ CD BW VL
  return v4 ? 3 : 2;
}

int sextant_choose_level_for(const char* const* built, int n, const char* forced, int cpu_rank, char* why,
                             int why_size) {
  const auto runs = [&](int rank) { return rank == kNative || (rank >= 0 && rank <= cpu_rank); };
  if (forced && *forced) {
    const int rank = sextant_level_rank(forced);
    int index = -1;
    for (int i = 0; i < n; ++i)
      if (std::strcmp(built[i], forced) == 0) index = i;
    if (rank < 0 || index < 0) {
      say(why, why_size,
          "SEXTANT_LEVEL=" + std::string(forced) + " is not a level of this build (built: " + built_list(built, n) +
              ")");
      return -1;
    }
    if (!runs(rank)) {
      say(why, why_size,
          "SEXTANT_LEVEL=" + std::string(forced) + ": this CPU runs levels up to " + kLevels[cpu_rank] +
              " only (built: " + built_list(built, n) + ")");
      return -1;
    }
    return index;
  }
  int best = -1;
  for (int i = 0; i < n; ++i) {
    const int rank = sextant_level_rank(built[i]);
    if (runs(rank) && (best < 0 || rank > sextant_level_rank(built[best]))) best = i;
  }
  if (best < 0)
    say(why, why_size,
        std::string("no level of this build runs on this CPU (it runs up to ") + kLevels[cpu_rank] +
            "; built: " + built_list(built, n) + ")");
  return best;
}

int sextant_choose_level(const char* const* built, int n, const char* forced, char* why, int why_size) {
  return sextant_choose_level_for(built, n, forced, sextant_cpu_rank(), why, why_size);
}
}
