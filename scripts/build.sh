#!/usr/bin/env bash
# Configures and builds sextant into build/ (Release, both cores) for the highest x86-64
# level this machine runs (SEXTANT_LEVELS=host: one compile, the test build). A plain
# `cmake` configure, and `pip install`, build the portable package instead (every level,
# the one for the CPU chosen at start: docs/developing.md).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSEXTANT_LEVELS=host > /dev/null
cmake --build build -j2
