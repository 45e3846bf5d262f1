#!/usr/bin/env bash
# Gain sweep: K_P = K_D from 10 to 3000, headline beam otherwise.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/gain-sweep}
build/sextant scan examples/gain-sweep/scenario.yaml --param control.pid.kp,control.pid.kd \
  --values 10,30,100,300,1000,3000 -o "$OUT"
