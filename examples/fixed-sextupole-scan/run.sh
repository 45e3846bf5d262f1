#!/usr/bin/env bash
# Study 1: the 7-point scan of k_s (fig. 3). Usage: bash examples/fixed-sextupole-scan/run.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/fixed-sextupole-scan}
build/sextant scan examples/fixed-sextupole-scan/scenario.yaml --param ring.sextupole.strength \
  --values -0.004:0.002:7 -o "$OUT"
# The same zero crossing predicted from the closed-orbit spin optics (no tracking): the
# averaged-rate coefficients at two k_s around it (README, "Predicted without tracking"),
# and at one scan point the beam's spin coherence time as optics --spin predicts it.
for ks in -0.0016 -0.0017 -0.003; do
  build/sextant optics examples/fixed-sextupole-scan/scenario.yaml --set ring.sextupole.strength=$ks --spin --json \
    > "$OUT/spin_optics_$ks.json.tmp" && mv "$OUT/spin_optics_$ks.json.tmp" "$OUT/spin_optics_$ks.json"
done
