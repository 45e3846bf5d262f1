#!/usr/bin/env bash
# Geometric phase: two offset deflectors and a longitudinal field after each, together
# (interleaved), each alone, each flipped, the field doubled, the quadrupoles reversed,
# and both fields between the same two deflectors; then table.md and
# geometric_phase.png (study.py).
# Usage: bash examples/geometric-phase/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/geometric-phase
OUT=${1:-runs/geometric-phase}
mkdir -p "$OUT"
K=ring.errors.elements
run() {  # NAME ERRORS [more --set ...]
  local name=$1 errors=$2
  shift 2
  $SX run -q $EX/scenario.yaml --set "$K=$errors" "$@" -o "$OUT/$name" > /dev/null
}
D="DEF0.dx=1e-4,DEF1.dx=-1e-4"
run interleaved "$D,O0b.longitudinal_field=1e-6,O1b.longitudinal_field=-1e-6"
run offsets_only "$D"
run field_only "O0b.longitudinal_field=1e-6,O1b.longitudinal_field=-1e-6"
run offsets_flipped "DEF0.dx=-1e-4,DEF1.dx=1e-4,O0b.longitudinal_field=1e-6,O1b.longitudinal_field=-1e-6"
run field_flipped "$D,O0b.longitudinal_field=-1e-6,O1b.longitudinal_field=1e-6"
run field_doubled "$D,O0b.longitudinal_field=2e-6,O1b.longitudinal_field=-2e-6"
run quads_reversed "$D,O0b.longitudinal_field=1e-6,O1b.longitudinal_field=-1e-6" \
  --set ring.quadrupole.polarity=reversed
# Both fields in the two drifts between DEF0 and DEF1 (O0a +1 uT, O0b -1 uT).
run same_gap "$D,O0a.longitudinal_field=1e-6,O0b.longitudinal_field=-1e-6"
$SX optics --json > "$OUT/optics.json"
$SX optics --twiss "$OUT/twiss.csv" > /dev/null
/usr/bin/python3 $EX/study.py "$OUT"
