#!/usr/bin/env bash
# Two beams and the EDM: both beams with the PID on (polarimeter on both), with the EDM
# (d = 1e-29 e cm), without it, and with the EDM and the quadrupole polarity reversed;
# then table.md and edm_two_beams.png (study.py).
# Usage: bash examples/edm-two-beams/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/edm-two-beams
OUT=${1:-runs/edm-two-beams}
mkdir -p "$OUT"
$SX optics --json > "$OUT/optics.json"
$SX run -q $EX/scenario.yaml -o "$OUT/edm"
$SX run -q $EX/scenario.yaml --set species.edm=0 -o "$OUT/no_edm"
# Reversed quadrupoles reverse the sign of d(rate)/dk_s (the loop-sign check says so): the gains too.
$SX run -q $EX/scenario.yaml --set ring.quadrupole.polarity=reversed --set control.pid.kp=-300 --set control.pid.kd=-300 \
  -o "$OUT/edm_reversed"
/usr/bin/python3 $EX/study.py "$OUT"
