#!/usr/bin/env bash
# The README's claim about notebooks: the studies without examples/NAME/NAME.ipynb are
# exactly the ones it names.
set -euo pipefail
cd "$(dirname "$0")/../.."
none=""
for d in examples/*/; do
  n=$(basename "$d")
  [ -f "$d/$n.ipynb" ] || none="$none $n"
done
echo "studies without a notebook:$none"
[ "$none" = " edm-two-beams full-fill geometric-phase outside-loop quad-misalignment radial-field spin-analysis two-families" ]
# and its claim about example.py (the study from Python)
nopy=""
for d in examples/*/; do
  [ -f "$d/example.py" ] || nopy="$nopy $(basename "$d")"
done
echo "studies without an example.py:$nopy"
[ "$nopy" = " edm-two-beams full-fill geometric-phase long-storage outside-loop quad-misalignment radial-field rf-voltage spin-analysis two-families" ]
