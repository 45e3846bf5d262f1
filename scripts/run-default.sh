#!/usr/bin/env bash
# The main job: install, build, run the default study and draw its figure.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
out=${1:-runs/default}
build/sextant run -o "$out"
