#!/usr/bin/env bash
# Study 2: rates vs delta at k_s = 0 and at the study-1 optimum (fig. 4).
# Usage: bash examples/rate-vs-delta/run.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/rate-vs-delta}
build/sextant scan examples/rate-vs-delta/scenario.yaml --param ring.sextupole.strength \
  --values 0,-0.00164862 -o "$OUT"
