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
[ "$none" = " edm-two-beams full-fill geometric-phase quad-misalignment radial-field" ]
