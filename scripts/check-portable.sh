#!/usr/bin/env bash
# Checks a portable build (every level: cmake -S . -B build-portable -G Ninja && cmake
# --build build-portable -j2) on emulated older CPUs (qemu-user, scripts/install-deps.sh).
# Not part of the test command, which compiles one level (docs/developing.md, "Builds for
# every x86-64 CPU"); run it by hand after changing the build:
#   bash scripts/check-portable.sh build-portable
# - each level's program runs a short study in full emulation on the oldest CPU model of
#   its level (qemu64, Haswell), and the x86-64-v4 program stops with an illegal
#   instruction there (the emulation does refuse instructions beyond the model);
# - the Python package, on the baseline CPU model, loads the baseline module, from the
#   build tree and from a wheel that `pip install` made of the build (every level in it);
# - every level agrees with the highest to round-off (particles.csv and summary.json,
#   element and map mode): the largest relative difference is printed and must be < 1e-8.
set -u
BUILD=$(realpath "${1:-build-portable}")
cd "$(dirname "$0")/.."
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0 fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
IFS=, read -r -a levels < "$BUILD/python/sextant/_levels.txt"
short=(--set tracking.duration=2e-5 --set beam.particles=4 --set output.figures=false)
q() { qemu-x86_64 -cpu "$@" 2> >(grep -v "TCG doesn't support" >&2); }
for l in "${levels[@]}"; do
  case $l in x86-64) cpu=qemu64;; x86-64-v3) cpu=Haswell;; *) continue;; esac
  q "$cpu" "$BUILD/sextant-$l" run "${short[@]}" -o "$T/q-$l" > "$T/q-$l.log" 2>&1 \
    && ok "sextant-$l runs on an emulated $cpu" || bad "sextant-$l on $cpu: $(tail -3 "$T/q-$l.log")"
done
if [[ " ${levels[*]} " == *" x86-64-v4 "* ]]; then
  q qemu64 "$BUILD/sextant-x86-64-v4" run "${short[@]}" -o "$T/q-v4" > "$T/q-v4.log" 2>&1
  rc=$?
  [ $rc -eq 132 ] && ok "sextant-x86-64-v4 on qemu64: illegal instruction (rc $rc), as it must" \
    || bad "sextant-x86-64-v4 on qemu64: rc $rc"
fi
out=$(PYTHONPATH="$BUILD/python" q qemu64 /usr/bin/python3 -c \
  "import sextant; print(sextant._sextant.__level__, round(sextant.Ring.preset('hybrid696').twiss().qx, 4))" 2>&1)
[ "$out" = "x86-64 1.9246" ] && ok "Python on qemu64 loads x86-64 (Q_x 1.9246)" || bad "Python on qemu64: $out"
/usr/bin/python3 -m venv --system-site-packages "$T/venv" > /dev/null
if SEXTANT_CMAKE_BUILD_DIR="$BUILD" "$T/venv/bin/pip" install --no-build-isolation --no-deps . > "$T/pip.log" 2>&1; then
  ok "pip install of the portable build"
  n=$(ls "$T"/venv/lib/python3*/site-packages/sextant/_sextant_*.so | wc -l)
  [ "$n" -eq "${#levels[@]}" ] && ok "the package holds $n levels" || bad "the package holds $n modules"
  out=$(cd "$T" && q qemu64 "$T/venv/bin/python" -c "import sextant; print(sextant._sextant.__level__)" 2>&1)
  [ "$out" = "x86-64" ] && ok "the installed package on qemu64 loads x86-64" || bad "installed package on qemu64: $out"
  v=$("$T/venv/bin/sextant" --version)
  [[ "$v" == *"; ${levels[${#levels[@]}-1]}, "* ]] && ok "the installed sextant here: $v" || bad "installed --version: $v"
else
  bad "pip install: $(tail -5 "$T/pip.log")"
fi
# Natively, every level against the highest: the same results to round-off, not bit for
# bit (Eigen's vectorised kernels differ by level: fused multiply-adds where the level has
# FMA, the packet width), by less than 1e-8 of each column's largest value.
for mode in element map; do
  for l in "${levels[@]}"; do
    SEXTANT_LEVEL=$l "$BUILD/sextant" run --set tracking.duration=2e-3 --set tracking.mode=$mode \
      --set output.figures=false -o "$T/$mode-$l" > /dev/null 2>&1 || bad "$l $mode run"
  done
  best=${levels[${#levels[@]}-1]}
  for l in "${levels[@]}"; do
    [ "$l" = "$best" ] && continue
    r=$(/usr/bin/python3 - "$T/$mode-$l" "$T/$mode-$best" <<'PY'
import csv, json, sys
a, b = sys.argv[1], sys.argv[2]
ra = list(csv.DictReader(open(a + "/particles.csv"))); rb = list(csv.DictReader(open(b + "/particles.csv")))
worst = 0.0
for c in ra[0]:
    try:
        va = [float(r[c]) for r in ra]; vb = [float(r[c]) for r in rb]
    except ValueError:
        continue
    scale = max(abs(v) for v in va) or 1.0
    worst = max(worst, max(abs(x - y) for x, y in zip(va, vb)) / scale)
sa, sb = json.load(open(a + "/summary.json")), json.load(open(b + "/summary.json"))
for k, v in sa.items():
    if isinstance(v, float) and k not in ("wall_seconds", "real_time_factor") and v != 0:
        worst = max(worst, abs(v - sb[k]) / abs(v))
print(f"{worst:.2g}")
PY
)
    /usr/bin/python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < 1e-8 else 1)" "$r" \
      && ok "$mode mode: $l against $best: largest relative difference $r (< 1e-8)" \
      || bad "$mode mode: $l against $best differ by $r relative"
  done
done
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
