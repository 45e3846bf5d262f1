#!/usr/bin/env bash
# One second of storage, two loops (about 100 s each on 2 cores).
# Usage: bash examples/long-storage/run.sh [OUT] [DURATION]
#   DURATION (s): track only the first DURATION seconds (ctest runs 0.2); check.py then
#   asserts the rows of the README that the first 0.2 s fix.
# (Kill it and continue with: build/sextant run --resume OUT/NAME)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/long-storage}
SET=()
if [ -n "${2:-}" ]; then SET=(--set "tracking.duration=$2"); fi
for s in slow_loop paper_loop; do
  build/sextant run examples/long-storage/$s.yaml -o "$OUT/$s" "${SET[@]}"
done
