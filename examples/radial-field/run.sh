#!/usr/bin/env bash
# Uniform radial field with both beams: B_r = 0, 1, 10, 100 pT and 1 nT (one scan), one
# particle at delta = 0 at 1 nT, the ideal ring's Twiss functions for each direction (the
# linear theory's input); then table.md and radial_field.png (study.py).
# Usage: bash examples/radial-field/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/radial-field
OUT=${1:-runs/radial-field}
mkdir -p "$OUT"
KS_VALUES=-0.003,-0.002,-0.0016,-0.001,0,0.001  # T/m^2 (study.py reads them in this order)
$SX optics --json > "$OUT/optics.json"
$SX optics --set beam.direction=cw --twiss "$OUT/twiss_cw.csv" > /dev/null
$SX optics --set beam.direction=ccw --twiss "$OUT/twiss_ccw.csv" > /dev/null
$SX scan -q $EX/scenario.yaml --param ring.imperfections.radial_field --values 0,1e-12,1e-11,1e-10,1e-9 \
  -o "$OUT/scan" > /dev/null
$SX run -q $EX/scenario.yaml --set ring.imperfections.radial_field=1e-9 --set beam.particles=1 \
  --set beam.momentum.delta=0 -o "$OUT/one_particle" > /dev/null
$SX run -q $EX/scenario.yaml --set ring.imperfections.radial_field=1e-9 --set tracking.duration=0.04 \
  -o "$OUT/long" > /dev/null
# The false EDM against a fixed k_s at 1 nT, the loop off (32 particles of the same spread).
$SX scan -q $EX/scenario.yaml --set ring.imperfections.radial_field=1e-9 --set control.pid.enabled=false \
  --set beam.particles=32 --param ring.sextupole.strength --values "$KS_VALUES" -o "$OUT/ks_scan" > /dev/null
/usr/bin/python3 $EX/study.py "$OUT"
