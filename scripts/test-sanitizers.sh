#!/usr/bin/env bash
# The sanitizer half of the test command: sextant built with clang 14, AddressSanitizer and
# UndefinedBehaviorSanitizer (any report aborts) into build-san/, then the unit, CLI and
# Python tests under it and the four libFuzzer harnesses for SEXTANT_FUZZ_SECONDS each
# (default 60). The examples run in the main build only (they would take an hour here).
# The SSE2 baseline (SEXTANT_NATIVE=OFF, 2 SIMD lanes): see docs/reliability.md.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${SEXTANT_FUZZ_SECONDS:-60}
CC=clang-14 CXX=clang++-14 cmake -S . -B build-san -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DSEXTANT_SANITIZE=ON -DSEXTANT_MPI=OFF -DSEXTANT_NATIVE=OFF \
  -DSEXTANT_FUZZ_SECONDS="$seconds" > /dev/null
cmake --build build-san -j2
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir build-san --output-on-failure -j2 -LE "example|long"
