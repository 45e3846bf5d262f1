#!/usr/bin/env bash
# The full fill: 1000 s of storage in map mode (about half an hour on 2 cores).
# Usage: bash examples/full-fill/run.sh [OUT [DURATION]]
#   OUT       the run directory (runs/full-fill)
#   DURATION  seconds of storage (1000); the tests run 20 s of the same fill
# An interrupted run (Ctrl-C, SIGTERM, a lost machine after its last checkpoint) is
# continued by running the same command again: it resumes from OUT/checkpoint.bin and
# ends with the bits of an uninterrupted run.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/full-fill}
DURATION=${2:-1000}
if [[ -f "$OUT/checkpoint.bin" ]]; then
  echo "run.sh: resuming the interrupted run in $OUT"
  exec build/sextant run --resume "$OUT"
fi
exec build/sextant run examples/full-fill/full_fill.yaml --set tracking.duration="$DURATION" -o "$OUT"
