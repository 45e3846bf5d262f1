#!/usr/bin/env bash
# Random quadrupole misalignments (dx and dy, rms 1, 10, 100 um) with both beams: 20
# seeds per rms, with the quadrupole polarity normal and reversed (the same magnets,
# the same offsets); then table.md and quad_misalignment.png (study.py).
# Usage: bash examples/quad-misalignment/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/quad-misalignment
OUT=${1:-runs/quad-misalignment}
mkdir -p "$OUT"
for RMS in 1e-6 1e-5 1e-4; do
  for POL in normal reversed; do
    $SX scan -q $EX/scenario.yaml --set ring.errors.quadrupole.dx_rms=$RMS --set ring.errors.quadrupole.dy_rms=$RMS \
      --set ring.quadrupole.polarity=$POL --param ring.errors.seed --values 1:20:20 -o "$OUT/${POL}_$RMS" > /dev/null
  done
done
/usr/bin/python3 $EX/study.py "$OUT"
