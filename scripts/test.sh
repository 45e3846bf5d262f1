#!/usr/bin/env bash
# The test command: install what is needed, build, run every test (unit, physics, CLI,
# Python, examples), then the sanitizer build with its tests and the bounded fuzz runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j2
bash scripts/test-sanitizers.sh
