#!/usr/bin/env bash
# The map mode's proof over 1 s of storage (about 2 minutes; DURATION 0.2: 17 s, what the
# test command runs, the 1 s one is labelled long): `sextant bench --json --set
# tracking.mode=map` tracks the default study (74 particles, PID on, RF on) element by
# element and with maps, and its errors must be inside the bounds map mode promises:
# per-particle spin rates (and the odd and even parts of rate vs delta) within 1e-6
# rad/s, the final k_s within 1e-3 relative, no particle lost in either. The speed is
# reported, not asserted (benchmarks measure; tests do not time).
# Usage: test_map_accuracy.sh SEXTANT [DURATION]   (default 1 s)
set -u
SX=$(realpath "$1")
D=${2:-1}
source "$(dirname "$0")/harness.sh"
"$SX" bench --json --turns 2000 --repeat 1 --check-duration "$D" --set tracking.mode=map > "$T/bench.json" \
  || bad "bench failed"
/usr/bin/python3 - "$T/bench.json" "$D" <<'PY' && ok "map mode within its bounds over $D s" || bad "map mode outside its bounds"
import json, sys
d = json.load(open(sys.argv[1]))
a = d["map_accuracy"]
print(json.dumps({k: a[k] for k in a if k != "units"}, indent=1))
assert a["duration"] == float(sys.argv[2]) and a["particles"] == 74
assert a["lost_element"] == 0 and a["lost_map"] == 0
assert a["spin_rate_max_error"] < 1e-6 and a["odd_part_error"] < 1e-6 and a["even_part_error"] < 1e-6
assert a["final_ks_relative_error"] < 1e-3
assert a["mean_sx_max"] > 1e-6 and a["mean_sx_max_error"] < 1e-3 * a["mean_sx_max"]
assert a["action_x_max_relative_error"] < 1e-4
PY
finish
