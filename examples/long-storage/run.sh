#!/usr/bin/env bash
# One second of storage, two loops (about 100 s each on 2 cores).
# Usage: bash examples/long-storage/run.sh [OUT]   (kill it and continue with: build/sextant run --resume OUT/NAME)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/long-storage}
for s in slow_loop paper_loop; do
  build/sextant run examples/long-storage/$s.yaml -o "$OUT/$s"
done
