#!/usr/bin/env bash
# The test command: install what is needed, build, run every test (unit, physics, CLI,
# Python, examples) but the full-length runs labelled `long` (ctest --test-dir build -L long
# runs those: the 1 s storage study and map mode's 1 s proof, whose first 0.2 s run here),
# then the sanitizer build with its tests and the bounded fuzz runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j2 -LE long
bash scripts/test-sanitizers.sh
