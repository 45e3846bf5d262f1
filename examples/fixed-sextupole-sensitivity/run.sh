#!/usr/bin/env bash
# Study 3 (paper fig. 5 and table 1): with k_s fixed at the optimum of study 1, change one
# field at a time and compare the spin rates at delta = 0, 1e-4, 2e-4.
# Usage: bash examples/fixed-sextupole-sensitivity/run.sh [OUT_DIR] [K_S_OPTIMUM]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/fixed-sextupole-sensitivity
OUT=${1:-runs/fixed-sextupole-sensitivity}
KS=${2:-$(/usr/bin/python3 -c "import json; print(json.load(open('runs/fixed-sextupole-scan/scan.json'))['zero_crossing'])" 2>/dev/null || echo -0.00164859)}
G=0.05
# The gradient that lowers Q_x by 0.1 % (the paper's table says Q_x, its text says
# quadrupole strength: both are run). Secant iteration on sextant's own optics.
GQ=$(/usr/bin/python3 - "$SX" "$G" <<'PY'
import json, subprocess, sys
sx, g0 = sys.argv[1], float(sys.argv[2])
def qx(g):
    out = subprocess.run([sx, "optics", "--json", "--set", f"ring.quadrupole.gradient={g!r}"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)["qx"]
target = 0.999 * qx(g0)
a, b = g0, 0.99 * g0
fa, fb = qx(a) - target, qx(b) - target
for _ in range(20):
    if fb == fa:
        break
    a, fa, b = b, fb, b - fb * (b - a) / (fb - fa)
    fb = qx(b) - target
    if abs(fb) < 1e-10:
        break
print(repr(b))
PY
)
echo "k_s optimum $KS T/m^2; gradient for Q_x - 0.1 %: $GQ T/m"
mkdir -p "$OUT"
run() {
  local name=$1
  shift
  $SX run $EX/scenario.yaml --set ring.sextupole.strength="$KS" "$@" -o "$OUT/$name" | grep -E "wall|spin rate"
}
run optimum
run ks_plus_1pct --set ring.sextupole.strength="$(/usr/bin/python3 -c "print(1.01 * $KS)")"
run kq_minus_0p1pct --set ring.quadrupole.gradient="$(/usr/bin/python3 -c "print(0.999 * $G)")"
run qx_minus_0p1pct --set ring.quadrupole.gradient="$GQ"
run rf_plus_1ppb --set ring.rf.frequency_offset=1e-9
/usr/bin/python3 $EX/table.py "$OUT" "$GQ"
