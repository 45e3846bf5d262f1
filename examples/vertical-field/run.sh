#!/usr/bin/env bash
# Study 8: uniform vertical field 1, 10, 100 pT, and redrawn in 0-20 pT every period.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/vertical-field}
EX=examples/vertical-field
build/sextant scan $EX/scenario.yaml --param ring.imperfections.vertical_field --values 0,1e-12,1e-11,1e-10 \
  -o "$OUT/constant"
build/sextant run $EX/scenario.yaml --set ring.imperfections.vertical_field=0 \
  --set ring.imperfections.vertical_field_spread=2e-11 -o "$OUT/random_0_20pT"
