#!/usr/bin/env bash
# Study 7: RF frequency offsets 1 and 10 ppb, with the PID and without sextupoles.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/rf-frequency-offset}
EX=examples/rf-frequency-offset
build/sextant scan $EX/scenario.yaml --param ring.rf.frequency_offset --values 0,1e-9,1e-8 -o "$OUT/pid"
build/sextant scan $EX/scenario.yaml --set control.pid.enabled=false --param ring.rf.frequency_offset \
  --values 0,1e-9,1e-8 -o "$OUT/no_sextupoles"
