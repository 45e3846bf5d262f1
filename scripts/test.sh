#!/usr/bin/env bash
# The test command: install what is needed, build, run every test (unit, physics, CLI).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j2
