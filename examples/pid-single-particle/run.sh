#!/usr/bin/env bash
# Study 4: PID tuning of one delta = 1e-4 particle, the paper's settings and a
# synchrotron-period controller. Usage: bash examples/pid-single-particle/run.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/pid-single-particle}
EX=examples/pid-single-particle
for s in paper synchrotron_window; do
  build/sextant run $EX/$s.yaml -o "$OUT/$s"
done
# The fixed-sextupole optimum of this particle, for comparison (PID off, two k_s).
build/sextant scan $EX/synchrotron_window.yaml --set control.pid.enabled=false --param ring.sextupole.strength \
  --values -0.004,0 -o "$OUT/fixed"
