#pragma once
// The x86-64 instruction-set levels a build of sextant holds, and which one a run uses.
//
// A portable build (the default: CMake's SEXTANT_LEVELS) compiles the whole program once per
// level of the x86-64 psABI (x86-64 = SSE2, the baseline every x86-64 CPU runs; x86-64-v2;
// x86-64-v3 = AVX2 + FMA; x86-64-v4 = AVX-512F/BW/CD/DQ/VL), each as its own program
// (sextant-LEVEL) and Python module (_sextant_LEVEL with '-' as '_'). The `sextant` launcher
// and the Python package start the highest level the CPU and its operating system support,
// or the one the environment variable SEXTANT_LEVEL names. "native" (-march=native) is a
// level of its own: built for the build machine, taken as supported wherever it is run.
//
// Plain C linkage: the Python package calls these through ctypes (the same choice as the
// launcher's, from the same code).
extern "C" {

/// The rank of a level name (x86-64 0, x86-64-v2 1, x86-64-v3 2, x86-64-v4 3, native 4),
/// or -1 for a name that is not a level.
int sextant_level_rank(const char* level);

/// The highest rank this CPU runs: 3 when it (and the OS, which must save the AVX-512
/// state) supports x86-64-v4, 2 for v3, 1 for v2, else 0; from CPUID and XGETBV, feature by
/// feature as the psABI lists them (compilers' __builtin_cpu_supports("x86-64-v3") is GCC 12's
/// only, not clang 14's).
int sextant_cpu_rank();

/// The index into built[0..n) of the level to run on a CPU of rank cpu_rank: the level named
/// by `forced` when that is nonempty (it must be built and the CPU must run it), else the
/// highest-ranked built level the CPU runs. -1 when there is none, with the reason written
/// into why (why_size bytes, NUL-terminated).
int sextant_choose_level_for(const char* const* built, int n, const char* forced, int cpu_rank, char* why,
                             int why_size);

/// sextant_choose_level_for with this CPU's rank.
int sextant_choose_level(const char* const* built, int n, const char* forced, char* why, int why_size);
}
