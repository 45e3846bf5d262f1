#!/usr/bin/env bash
# Study 6: beam radii 2 mm, 5 mm, 1 cm with the PID, and without sextupoles.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/beam-size}
EX=examples/beam-size
build/sextant scan $EX/scenario.yaml --param beam.transverse.radius --values 0.002,0.005,0.01 -o "$OUT/pid"
build/sextant scan $EX/scenario.yaml --set control.pid.enabled=false --param beam.transverse.radius \
  --values 0.002,0.005,0.01 -o "$OUT/no_sextupoles"
