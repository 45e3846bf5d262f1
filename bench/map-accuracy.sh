#!/usr/bin/env bash
# Map mode against element tracking by beam size, sextupole strength, order and form
# (tracking.map.form; docs/performance.md, "Accuracy by amplitude"): for each case, `sextant bench
# --check-duration` (the same beam both ways, the loop off) with the shadow check set to
# warn so that the errors are measured also where it fails. Usage:
# bench/map-accuracy.sh [SEXTANT] [DURATION]
set -euo pipefail
SX=${1:-build/sextant}
DUR=${2:-0.004}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
echo "| beam radius (m) | k_s (T/m^2) | order | form | shadow check (rad/s) | in-plane rates, max error (rad/s) | vertical rates, max error (rad/s) | J_x, J_y: max rel. error | lost: element / map |"
echo "|---|---|---|---|---|---|---|---|---|"
for ks in -0.0015 0.1; do
  for radius in 0 0.003 0.01 0.03; do
    for order in 3 4; do for form in taylor symplectic; do
      "$SX" bench --json --turns 200 --repeat 1 --check-duration "$DUR" --set tracking.mode=map \
        --set tracking.map.order=$order --set tracking.map.form=$form --set tracking.map.outside=warn --set control.pid.enabled=false \
        --set beam.transverse.radius=$radius --set ring.sextupole.strength=$ks > "$TMP/b.json"
      /usr/bin/python3 - "$TMP/b.json" "$radius" "$ks" "$order" "$form" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))["map_accuracy"]
verdict = ("passed " if a["shadow_passed"] else "FAILED ") + "%.2g" % (a["shadow_spin_rate_error"] or float("inf"))
print("| %s | %s | %s | %s | %s | %.2g | %.2g | %.2g, %.2g | %d / %d |" % (sys.argv[2], sys.argv[3], sys.argv[4],
      sys.argv[5], verdict, a["spin_rate_max_error"], a["vertical_rate_max_error"], a["action_x_max_relative_error"],
      a["action_y_max_relative_error"], a["lost_element"], a["lost_map"]))
PY
    done; done
  done
done
