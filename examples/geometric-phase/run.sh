#!/usr/bin/env bash
# Geometric phase on the paper's ring (hybrid696) and the 800 m ring (pedm800): two offset
# deflectors and a longitudinal field after each, together (interleaved), each alone,
# each flipped, the field doubled, the offsets a tenth, the quadrupoles reversed, the fields in the drifts
# upstream of the quadrupoles, and both fields between the same two deflectors; the
# optics of each ring with the errors on (both beams' closed orbits); then table.md and
# geometric_phase.png (study.py).
# Usage: bash examples/geometric-phase/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/geometric-phase
OUT=${1:-runs/geometric-phase}
K=ring.errors.elements
D="DEF0.dx=1e-4,DEF1.dx=-1e-4"
F="O0b.longitudinal_field=1e-6,O1b.longitudinal_field=-1e-6"
for ring in hybrid696 pedm800; do
  R=(--set ring.preset=$ring)  # the scenario's gradient is hybrid696's; pedm800 takes its own
  if [ $ring = pedm800 ]; then R+=(--set ring.quadrupole.gradient=0.2048); fi
  O=$OUT/$ring
  mkdir -p "$O"
  run() {  # NAME ERRORS [more --set ...]
    local name=$1 errors=$2
    shift 2
    $SX run -q $EX/scenario.yaml "${R[@]}" --set "$K=$errors" "$@" -o "$O/$name" > /dev/null
  }
  run interleaved "$D,$F"
  run offsets_only "$D"
  run field_only "$F"
  run offsets_flipped "DEF0.dx=-1e-4,DEF1.dx=1e-4,$F"
  run field_flipped "$D,O0b.longitudinal_field=-1e-6,O1b.longitudinal_field=1e-6"
  run field_doubled "$D,O0b.longitudinal_field=2e-6,O1b.longitudinal_field=-2e-6"
  run offsets_tenth "DEF0.dx=1e-5,DEF1.dx=-1e-5,$F"
  run quads_reversed "$D,$F" --set ring.quadrupole.polarity=reversed
  # The fields in the drifts after each deflector, upstream of the quadrupoles (O0a +1 uT,
  # O1a -1 uT): between them the orbit crosses QF0 at its centre.
  run upstream_drifts "$D,O0a.longitudinal_field=1e-6,O1a.longitudinal_field=-1e-6"
  # Both fields in the two drifts between DEF0 and DEF1 (O0a +1 uT, O0b -1 uT).
  run same_gap "$D,O0a.longitudinal_field=1e-6,O0b.longitudinal_field=-1e-6"
  # The optics with the offsets on (the longitudinal field leaves the horizontal orbit
  # alone at first order): each beam's closed orbit, for study.py's estimate.
  $SX optics $EX/scenario.yaml "${R[@]}" --set "$K=$D" --json > "$O/optics.json"
  for dir in cw ccw; do
    $SX optics $EX/scenario.yaml "${R[@]}" --set "$K=$D" --set beam.direction=$dir --twiss "$O/twiss_$dir.csv" > /dev/null
  done
done
/usr/bin/python3 $EX/study.py "$OUT"
