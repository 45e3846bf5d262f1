#!/usr/bin/env bash
# Map mode: truncation order and form against accuracy and cost (docs/performance.md).
# For each order and form (tracking.map.form), `sextant bench --json --set tracking.mode=map` (tracking speed on 1 and 2
# threads, build time) and its check against element tracking of the default study
# (PID on) over CHECK seconds of storage. Usage: bench/map-order.sh [SEXTANT] [CHECK]
set -euo pipefail
SX=${1:-build/sextant}
CHECK=${2:-0.1}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
echo "| order | form | monomials | build (s) | pt/s, 1 thread | pt/s, 2 threads | spin rates, max error (rad/s) | odd part (rad/s) | even part (rad/s) | final k_s, rel. error | <s_x>, max error (rad) | J_x, max rel. error |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for order in 2 3 4 5; do for form in taylor symplectic; do
  "$SX" bench --json --turns 20000 --repeat 3 --check-duration "$CHECK" --set tracking.mode=map \
    --set tracking.map.order=$order --set tracking.map.form=$form --set tracking.map.outside=warn > "$TMP/b.json"
  /usr/bin/python3 - "$TMP/b.json" <<'PY'
import json, sys
from math import comb
d = json.load(open(sys.argv[1]))
o = d["map"]["order"]
r = {str(x["threads"]): x["particle_turns_per_second"] for x in d["runs"]}
a = d["map_accuracy"]
cells = [o, d["map"]["form"], comb(o + 5, 5), "%.2f" % d["map"]["build_seconds"], "%.3g" % r["1"], "%.3g" % r["2"]]
cells += ["%.2g" % a[k] for k in ("spin_rate_max_error", "odd_part_error", "even_part_error", "final_ks_relative_error",
                                  "mean_sx_max_error", "action_x_max_relative_error")]
print("| " + " | ".join(str(c) for c in cells) + " |")
PY
done; done
