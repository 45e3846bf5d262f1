#!/usr/bin/env bash
# The sanitizer half of the test command: sextant built with clang 14, AddressSanitizer and
# UndefinedBehaviorSanitizer (any report fails the test) into build-san/, then the unit,
# CLI and Python tests under it and the five libFuzzer harnesses for SEXTANT_FUZZ_SECONDS
# each (default 45). The physics tests and the examples run in the main build only (under
# the sanitizers they would take most of an hour; they exercise the same code as the unit
# tests with longer runs). The x86-64 baseline (SEXTANT_LEVELS=x86-64: SSE2, 2 SIMD lanes): see
# docs/reliability.md.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${SEXTANT_FUZZ_SECONDS:-45}
CC=clang-14 CXX=clang++-14 cmake -S . -B build-san -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" -DSEXTANT_SANITIZE=ON -DSEXTANT_MPI=OFF \
  -DSEXTANT_LEVELS=x86-64 -DSEXTANT_FUZZ_SECONDS="$seconds" > /dev/null
cmake --build build-san -j2
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# Left out here: the gtest suites of tests/physics (the optimiser's physics test among
# them, its refusals run; the residual gas's tracked diffusion, its formulas run; the RF
# noise's and intrabeam scattering's tracked growth, their generators and formulas run; the
# two-family loop's tracked runs and the lock-in's resume (79 s there); its refusals and
# warnings run), map
# mode's accuracy over 0.2 s (element tracking of 74 particles: minutes here; the map
# code runs under the sanitizers in the unit tests) and the convergence study of
# test_numerics (physics, run in the main build), and checkpoint_resume (three full runs
# compared bit for bit, 6 minutes under the sanitizers; the resume paths run here in the
# faults test and the Robustness checkpoint tests), and install and pip_install (an installed sanitizer
# binary loses the rpath of its sanitizer runtime). Three kill -9 rounds instead of six.
skip='^(ControlLoop|Convergence|DeflectorEdge|Examples|Fields|Hybrid696|Optics|RF|RateFit|SpinOptics|SpinTune)\.'
skip+='|^SeveralFamilies\.(TheMeasured|TheLockIn|TwoFamilies|TheRecorded|EachFamily)|^SpinOptimize\.(OneFamily|TwoFamilies)|^ResidualGas\.TheTracked|^RfNoise\.Tracked|^Beam\.TrackedBunch|^Ibs\.TheKicks|^map_accuracy_0\.2s$|^Numerics\.SoftEdgesAndSphericalDeflectorsConvergeToo$|^checkpoint_resume$|^install$|^pip_install$'
export SEXTANT_KILL_ROUNDS=3
ctest --test-dir build-san --output-on-failure -j2 -LE "example|long|benchmarks|docs" -E "$skip"
