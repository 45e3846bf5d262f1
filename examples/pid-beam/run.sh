#!/usr/bin/env bash
# Study 5: the headline PID beam (figs. 8), and the rates vs delta for |k_q| = 0.04,
# 0.05, 0.06 T/m after tuning against fixed sextupoles at the 0.05 T/m optimum (fig. 9).
# Usage: bash examples/pid-beam/run.sh [OUT] [K_S_FIXED]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/pid-beam}
KS=${2:--0.00164862}
EX=examples/pid-beam
build/sextant run $EX/scenario.yaml -o "$OUT/headline"
build/sextant scan $EX/scenario.yaml --param ring.quadrupole.gradient --values 0.04,0.05,0.06 -o "$OUT/tuned"
build/sextant scan $EX/scenario.yaml --set control.pid.enabled=false --set ring.sextupole.strength="$KS" \
  --param ring.quadrupole.gradient --values 0.04,0.05,0.06 -o "$OUT/fixed"
