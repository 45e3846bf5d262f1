#!/usr/bin/env bash
# A run killed (kill -9) at a random point and resumed with --resume equals the
# uninterrupted run; SIGTERM writes a checkpoint and partial outputs, exit 143.
# Usage: test_resume.sh SEXTANT
set -u
SX=$(realpath "$1")
source "$(dirname "$0")/harness.sh"
# Every piece of state: PID with noise, ripple, hysteresis, a delay, a redrawn stray field
# (0.08 s of storage, about 4 s of wall time here: the kill at 0.6-1.8 s lands inside the
# run; 0.03 s, 1.6 s, let the kill come after the end).
ARGS=(--set beam.particles=16 --set tracking.duration=0.08 --set tracking.threads=2 --set output.figures=false
      --set control.polarimeter.noise=1e-5 --set control.polarimeter.noise_placement=period
      --set control.actuator.ripple_amplitude=1e-4
      --set control.actuator.hysteresis_width=1e-4 --set control.actuator.delay=2e-4
      --set ring.imperfections.vertical_field_spread=1e-11 --set output.checkpoint_interval=0.05
      --set output.openpmd=true --set output.openpmd_every=2000)
same() {  # name, dir1, dir2
  local d=0
  for f in particles.csv timeseries.csv; do cmp -s "$2/$f" "$3/$f" || d=1; done
  for k in spin_rate_mean spin_rate_rms final_sextupole_strength turns; do
    a=$(/usr/bin/python3 -c "import json,sys; print(repr(json.load(open(sys.argv[1]))['$k']))" "$2/summary.json")
    b=$(/usr/bin/python3 -c "import json,sys; print(repr(json.load(open(sys.argv[1]))['$k']))" "$3/summary.json")
    [ "$a" = "$b" ] || d=1
  done
  # beam.h5: every snapshot, datasets and attributes (the snapshots travel in the checkpoint)
  /usr/bin/python3 - "$2/beam.h5" "$3/beam.h5" <<'PY' || d=1
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1]), h5py.File(sys.argv[2])
def items(f):
    out = {}
    f.visititems(lambda n, o: out.__setitem__(n, o))
    return out
ia, ib = items(a), items(b)
assert sorted(ia) == sorted(ib), "different objects"
assert len(a["data"]) > 2, "too few snapshots"
for n, o in ia.items():
    if isinstance(o, h5py.Dataset):
        assert np.array_equal(o[()], ib[n][()]), n
    for k, v in o.attrs.items():
        assert np.array_equal(v, ib[n].attrs[k]), (n, k)
PY
  [ $d -eq 0 ] && ok "$1" || bad "$1"
}
"$SX" run "${ARGS[@]}" -o "$T/ref" > /dev/null || bad "reference run"
[ ! -e "$T/ref/checkpoint.bin" ] && ok "a complete run leaves no checkpoint" || bad "checkpoint left after a complete run"

# kill -9 at a random time within the run
"$SX" run "${ARGS[@]}" -o "$T/killed" > /dev/null 2>&1 &
pid=$!
sleep "$(/usr/bin/python3 -c 'import random; print(round(random.uniform(0.6, 1.8), 2))')"
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
if [ -e "$T/killed/checkpoint.bin" ]; then
  ok "checkpoint written before the kill"
  "$SX" run --resume "$T/killed" > "$T/resume.log" 2>&1 && ok "resume exit code" || bad "resume: $(cat "$T/resume.log")"
  grep -q '"resumed_from_turn"' "$T/killed/summary.json" && ok "summary says where it resumed" || bad "no resumed_from_turn"
  same "resumed run equals the uninterrupted run" "$T/ref" "$T/killed"
else
  bad "no checkpoint after the kill (run too fast?)"
fi

# SIGTERM: checkpoint, partial outputs, exit 143; then resume
"$SX" run "${ARGS[@]}" -o "$T/term" > /dev/null 2> "$T/term.err" &
pid=$!
sleep 0.8
kill -TERM $pid
wait $pid
rc=$?
[ $rc -eq 143 ] && ok "SIGTERM exit code 143" || bad "SIGTERM exit code $rc"
grep -q '"complete": false' "$T/term/summary.json" 2> /dev/null && ok "partial summary.json" || bad "no partial summary"
grep -q "resume" "$T/term.err" && ok "SIGTERM message names --resume" || bad "SIGTERM message"
"$SX" run --resume "$T/term" > /dev/null 2>&1 && same "resumed after SIGTERM equals the uninterrupted run" "$T/ref" "$T/term" \
  || bad "resume after SIGTERM"

# A reference run, the same run stopped by SIGTERM after SLEEP s and resumed; the resumed
# run's particles.csv and timeseries.csv must be the reference's, and the Python CHECK
# (argv: the two summary.json) must pass.
term_resume() {  # name, sleep, check, args...
  local name=$1 wait=$2 check=$3
  shift 3
  local ref="$T/ref-$name" run="$T/term-$name"
  "$SX" run "$@" -o "$ref" > /dev/null 2>&1 || { bad "$name: reference run"; return; }
  "$SX" run "$@" -o "$run" > /dev/null 2>&1 &
  local pid=$!
  sleep "$wait"
  kill -TERM $pid
  wait $pid
  local rc=$?
  [ $rc -eq 143 ] && ok "$name: SIGTERM exit code 143" || bad "$name: SIGTERM exit code $rc (run too fast?)"
  if "$SX" run --resume "$run" > /dev/null 2>&1; then
    local d=0
    for f in particles.csv timeseries.csv; do cmp -s "$ref/$f" "$run/$f" || d=1; done
    /usr/bin/python3 -c "$check" "$ref/summary.json" "$run/summary.json" || d=1
    [ $d -eq 0 ] && ok "$name: resumed run equals the uninterrupted run" || bad "$name: resumed run differs"
  else
    bad "$name: resume failed"
  fi
}

# Two beams (both rings, both beams' fits, records and monitors in the checkpoint).
term_resume "two beams" 3.0 '
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
for k in ("beams", "edm_estimate", "vertical_orbit_separation", "vertical_orbit_separation_at_monitors",
          "final_sextupole_strength", "turns"):
    assert a[k] == b[k], k
assert "resumed_from_turn" in b
' --set beam.particles=16 --set tracking.duration=0.02 --set tracking.threads=2 --set output.figures=false \
  --set beam.direction=both --set control.polarimeter.beam=mean --set species.edm=1e-29 \
  --set ring.imperfections.radial_field=1e-10 --set ring.monitors=true --set beam.launch=closed_orbit \
  --set ring.errors.quadrupole.dy_rms=1e-6 --set output.checkpoint_interval=0.3

# Map mode: the maps' knob boxes travel in the checkpoint (a narrow box makes the PID
# rebuild them during the run, ripple moves the maps every turn), and the resumed run
# has the same bits. One thread (map mode's faster count here; the element-mode runs
# above use two): the 0.6 s take about 5 s, 11 rebuilds, the SIGTERM at 2 s inside them.
term_resume "map mode" 2.0 '
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
for k in ("spin_rate_mean", "spin_rate_rms", "final_sextupole_strength", "turns"):
    assert a[k] == b[k], k
assert a["map"]["rebuilds_knob"] >= 2, a["map"]
assert a["map"]["form"] == b["map"]["form"] == "symplectic", a["map"]  # tracking.map.form'"'"'s default
assert "resumed_from_turn" in b
# The counts cover the whole run (they counted only the resumed part): the same rebuilds,
# and one build more, the resume'"'"'s own.
assert b["map"]["rebuilds_knob"] == a["map"]["rebuilds_knob"], (a["map"], b["map"])
assert b["map"]["builds"] == a["map"]["builds"] + 1, (a["map"], b["map"])
' --set beam.particles=16 --set tracking.duration=0.6 --set tracking.threads=1 --set output.figures=false \
  --set tracking.mode=map --set tracking.map.knob_width=4e-4 --set tracking.map.knob_nodes=3 \
  --set control.actuator.ripple_amplitude=1e-5 --set output.checkpoint_interval=0.2 --set output.hdf5=false

# The counting polarimeter: its Poisson draws and the counts summed in a cumulative window
# travel in the checkpoint (the resumed run's counts, timeseries.csv, are the same bits);
# with RF noise, whose frequency noise's running sum travels too.
term_resume "counting polarimeter and RF noise" 2.0 '
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
for k in ("spin_rate_mean", "spin_rate_rms", "final_sextupole_strength", "turns"):
    assert a[k] == b[k], k
assert "resumed_from_turn" in b
' --set beam.particles=16 --set tracking.duration=4.0 --set tracking.threads=1 --set output.figures=false \
  --set tracking.mode=map --set control.polarimeter.model=counting --set beam.intensity=1e10 --set control.pid.period=0.01 \
  --set control.pid.kp=0.6 --set control.pid.kd=0 --set control.polarimeter.lifetime=2 \
  --set ring.rf.noise.phase=1e-4 --set ring.rf.noise.frequency=1e-9 --set ring.rf.noise.frequency_spectrum=pink \
  --set ring.rf.noise.stretch=3 --set output.checkpoint_interval=0.2 --set output.hdf5=false
finish
