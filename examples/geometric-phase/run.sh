#!/usr/bin/env bash
# Geometric phase: two deflector offsets and a longitudinal field in two drifts, each
# alone and together, the field doubled, the offsets flipped; the PID beam with both;
# then table.md and geometric_phase.png (study.py).
# Usage: bash examples/geometric-phase/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/geometric-phase
OUT=${1:-runs/geometric-phase}
mkdir -p "$OUT"
K=ring.errors.elements
$SX run -q $EX/scenario.yaml -o "$OUT/both" > /dev/null
$SX run -q $EX/scenario.yaml --set "$K=DEF0.dx=1e-4,DEF1.dx=-1e-4" -o "$OUT/offsets_only" > /dev/null
$SX run -q $EX/scenario.yaml --set "$K=O0a.longitudinal_field=1e-6,O0b.longitudinal_field=-1e-6" \
  -o "$OUT/field_only" > /dev/null
$SX run -q $EX/scenario.yaml --set "$K=DEF0.dx=1e-4,DEF1.dx=-1e-4,O0a.longitudinal_field=2e-6,O0b.longitudinal_field=-2e-6" \
  -o "$OUT/field_doubled" > /dev/null
$SX run -q $EX/scenario.yaml --set "$K=DEF0.dx=-1e-4,DEF1.dx=1e-4,O0a.longitudinal_field=1e-6,O0b.longitudinal_field=-1e-6" \
  -o "$OUT/offsets_flipped" > /dev/null
# The headline PID beam (74 particles, RF on, 20 ms, the polarimeter on both beams) with both errors.
$SX run -q $EX/scenario.yaml --set beam.particles=74 --set beam.momentum.sigma=1e-4 --set ring.rf.enabled=true \
  --set control.pid.enabled=true --set control.polarimeter.beam=mean --set tracking.duration=0.02 \
  -o "$OUT/pid_beam" > /dev/null
# The same beam with the longitudinal field alone.
$SX run -q $EX/scenario.yaml --set beam.particles=74 --set beam.momentum.sigma=1e-4 --set ring.rf.enabled=true \
  --set control.pid.enabled=true --set control.polarimeter.beam=mean --set tracking.duration=0.02 \
  --set "$K=O0a.longitudinal_field=1e-6,O0b.longitudinal_field=-1e-6" -o "$OUT/pid_beam_field_only" > /dev/null
/usr/bin/python3 $EX/study.py "$OUT"
