#!/usr/bin/env bash
# Study 1: the 7-point scan of k_s (fig. 3). Usage: bash examples/fixed-sextupole-scan/run.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/fixed-sextupole-scan}
build/sextant scan examples/fixed-sextupole-scan/scenario.yaml --param ring.sextupole.strength \
  --values -0.004:0.002:7 -o "$OUT"
