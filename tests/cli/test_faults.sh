#!/usr/bin/env bash
# Faults a careless or hostile user (or a full disk) brings: every case must end in exit 2
# with a clear message (or a resumable state), never a crash (exit 139), never a run
# directory that says complete without all its files.
# Usage: test_faults.sh SEXTANT FIXTURES_DIR
set -u
SX=$(realpath "$1")
FIX=$(realpath "$2")
source "$(dirname "$0")/harness.sh"
PY=/usr/bin/python3
SHORT=(--set beam.particles=4 --set tracking.duration=0.002 --set output.figures=false)
complete_or_absent() {  # name, run dir: summary.json either absent or complete with every file
  local d=$2
  if [ ! -e "$d/summary.json" ]; then ok "$1: no summary.json"; return; fi
  local c
  c=$("$PY" -c "import json,sys; print(json.load(open(sys.argv[1]))['complete'])" "$d/summary.json")
  if [ "$c" = True ] && [ -s "$d/run.h5" ] && [ -s "$d/scenario.yaml" ] && [ -s "$d/provenance.json" ] \
    && [ -s "$d/particles.csv" ]; then ok "$1: complete with every file"
  elif [ "$c" = False ]; then ok "$1: summary says incomplete"
  else bad "$1: summary.json says complete=$c but files are missing: $(ls "$d")"; fi
}
no_temporaries() {  # name, dir
  if find "$2" -name '*.tmp.*' 2> /dev/null | grep -q .; then bad "$1: temporaries left: $(find "$2" -name '*.tmp.*')"
  else ok "$1: no temporaries left"; fi
}

# --- a full disk: a file-size limit (always available) and a small tmpfs (when root may mount)
( ulimit -f 40; "$SX" run "${SHORT[@]}" -o "$T/fsize" > /dev/null 2> "$T/fsize.err" ); rc=$?
[ $rc -eq 2 ] && grep -q "output not written" "$T/fsize.err" && ok "file-size limit: exit 2, output not written" \
  || bad "file-size limit: rc=$rc $(cat "$T/fsize.err")"
complete_or_absent "file-size limit" "$T/fsize"
no_temporaries "file-size limit" "$T/fsize"
mkdir -p "$T/tmpfs"
if mount -t tmpfs -o size=100k tmpfs "$T/tmpfs" 2> /dev/null; then
  "$SX" run "${SHORT[@]}" -o "$T/tmpfs/run" > /dev/null 2> "$T/tmpfs.err"; rc=$?
  [ $rc -eq 2 ] && grep -q "disk is full" "$T/tmpfs.err" && ok "tmpfs of 100 kB: exit 2, disk full" \
    || bad "tmpfs of 100 kB: rc=$rc $(cat "$T/tmpfs.err")"
  complete_or_absent "tmpfs of 100 kB" "$T/tmpfs/run"
  no_temporaries "tmpfs of 100 kB" "$T/tmpfs/run"
  umount "$T/tmpfs"
else
  echo "skip tmpfs disk-full case (mount not permitted here; the file-size limit above covers it)"
fi

# --- outputs that are not plain files, or not writable
mkfifo "$T/fifo"
ln -s "$T/target.csv" "$T/link.csv"
echo keep > "$T/target.csv"
expect2 "optics --twiss onto a FIFO" "not a regular\|is not a regular\|replaces only regular" "$SX" optics --twiss "$T/fifo"
expect2 "optics --twiss onto a symlink" "symbolic link" "$SX" optics --twiss "$T/link.csv"
[ -L "$T/link.csv" ] && [ -p "$T/fifo" ] && [ "$(cat "$T/target.csv")" = keep ] && ok "link, FIFO and target intact" \
  || bad "a link or FIFO was replaced"
expect2 "output folder that cannot be created" "cannot create output folder" "$SX" run "${SHORT[@]}" -o /proc/sextant-no/x
expect2 "output under a regular file" "cannot create output folder" "$SX" run "${SHORT[@]}" -o "$T/target.csv/x"

# --- bad input files
expect2 "a directory as the scenario" "is a directory" "$SX" run "$T" -o "$T/d1"
[ ! -e "$T/d1" ] && ok "bad input leaves no run folder" || bad "bad input left $T/d1"
printf 'beam:\n  particles: 3\n  particles: 5\n' > "$T/dup.yaml"
expect2 "a duplicate key" "dup.yaml:3: key 'particles' appears twice" "$SX" check "$T/dup.yaml"
printf 'beam:\n  particles: 3\n---\nbeam: {}\n' > "$T/docs.yaml"
expect2 "a second YAML document" "second YAML document" "$SX" check "$T/docs.yaml"
: > "$T/empty.yaml"
expect2 "a directory as the ring file" "is a directory" "$SX" check "$T/empty.yaml" --set ring.preset=file \
  --set ring.lattice_file="$T"
expect2 "a scenario too large to fit" "of memory, more than its limit" "$SX" check "$FIX/ring_from_file.yaml" \
  --set beam.particles=100000000
expect2 "bench --turns beyond its range" "turns" "$SX" bench --turns 99999999999999999999
expect2 "a scan whose last point is unstable" "scan point ring.quadrupole.gradient = 5" \
  "$SX" scan "$FIX/ring_from_file.yaml" --param ring.quadrupole.gradient --values 0.05,5 -o "$T/scan-bad" \
  --set ring.preset=hybrid696
[ ! -e "$T/scan-bad" ] && ok "the unstable scan left no folder" || bad "unstable scan left $T/scan-bad"

# --- run directories: a relative ring file kept with the run; one writer; an interrupted run kept
RES=(--set tracking.duration=0.03 --set beam.particles=4 --set output.checkpoint_interval=0.01
     --set output.figures=false --set tracking.threads=1)
mkdir -p "$T/src" && cp "$FIX/ring_from_file.yaml" "$FIX/hybrid696_ring.yaml" "$T/src/"
"$SX" run "$T/src/ring_from_file.yaml" "${RES[@]}" -o "$T/rel" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 300); do [ -e "$T/rel/checkpoint.bin" ] && break; sleep 0.02; done
kill -TERM $pid
wait $pid
rc=$?
if [ $rc -eq 143 ] && [ -e "$T/rel/checkpoint.bin" ]; then
  ok "relative ring file: interrupted with a checkpoint"
  [ -s "$T/rel/inputs/ring-hybrid696_ring.yaml" ] && ok "the ring file is kept in inputs/" || bad "ring file not kept"
  expect2 "a new run into a directory with a checkpoint" "holds an interrupted run" "$SX" run "${SHORT[@]}" -o "$T/rel"
  [ -e "$T/rel/checkpoint.bin" ] && ok "the interrupted run's checkpoint is kept" || bad "checkpoint deleted"
  echo "# changed" >> "$T/src/hybrid696_ring.yaml"  # the original changing no longer matters
  (cd / && "$SX" run --resume "$T/rel" > /dev/null 2> "$T/rel.err") && ok "resumed from another folder" \
    || bad "resume of a relative ring file: $(cat "$T/rel.err")"
  complete_or_absent "resumed relative ring file" "$T/rel"
  (cd / && "$SX" run "$T/rel/scenario.yaml" "${SHORT[@]}" -o "$T/rerun" > /dev/null 2> "$T/rerun.err") \
    && ok "the kept scenario.yaml re-runs from another folder" || bad "re-run: $(cat "$T/rerun.err")"
else
  bad "relative ring file run: rc=$rc (expected 143 with a checkpoint)"
fi

# a second run while the first writes the directory
"$SX" run "${RES[@]}" --set tracking.duration=0.2 -o "$T/busy" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 300); do [ -e "$T/busy/.lock" ] && break; sleep 0.02; done
sleep 0.1  # its flock follows the lock file's creation
expect2 "a second run into a directory in use" "another sextant run" "$SX" run "${SHORT[@]}" -o "$T/busy"
kill -TERM $pid 2> /dev/null
wait $pid 2> /dev/null

# --- corrupted and mismatched checkpoints (of a long run, stopped once it has written one)
"$SX" run "${RES[@]}" --set tracking.duration=5 -o "$T/ck" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 300); do [ -e "$T/ck/checkpoint.bin" ] && break; sleep 0.1; done
kill -TERM $pid
wait $pid
if [ -e "$T/ck/checkpoint.bin" ]; then
  cp -a "$T/ck" "$T/ck-flip"
  "$PY" - "$T/ck-flip/checkpoint.bin" << 'PYEOF'
import sys
p = sys.argv[1]
b = bytearray(open(p, "rb").read())
b[len(b) // 2] ^= 0x04
open(p, "wb").write(bytes(b))
PYEOF
  expect2 "resume of a checkpoint with a flipped bit" "corrupt" "$SX" run --resume "$T/ck-flip"
  cp -a "$T/ck" "$T/ck-other"
  sed -i 's/^    kp: .*/    kp: 7/' "$T/ck-other/scenario.yaml"
  expect2 "resume under an edited scenario (other gains)" "different scenario" "$SX" run --resume "$T/ck-other"
  cp -a "$T/ck" "$T/ck-trunc"
  truncate -s 100 "$T/ck-trunc/checkpoint.bin"
  expect2 "resume of a truncated checkpoint" "corrupt" "$SX" run --resume "$T/ck-trunc"
  # (an intact checkpoint resumes to the uninterrupted run's bits: test_resume.sh)
else
  bad "no checkpoint to corrupt"
fi

# --- signals during set-up: a ring of 8000 elements takes a second to build and check
BIG=(--set ring.cells=2000 --set ring.circumference=29000 --set tracking.duration=1e-4 --set output.figures=false)
"$SX" run "${BIG[@]}" -o "$T/setup" > /dev/null 2> "$T/setup.err" &
pid=$!
sleep 0.3
kill -INT $pid
wait $pid
rc=$?
[ $rc -eq 130 ] && grep -q "before any tracking" "$T/setup.err" && ok "SIGINT during set-up: exit 130 before tracking" \
  || bad "SIGINT during set-up: rc=$rc $(cat "$T/setup.err")"
complete_or_absent "SIGINT during set-up" "$T/setup"

# --- SIGINT during a scan: the running points stop, exit 130 naming the scan, no scan.csv
printf 'tracking:\n  duration: 0.5\n' > "$T/scan-int.yaml"
"$SX" scan "$T/scan-int.yaml" --param ring.sextupole.strength --values 0,-0.001,-0.002 \
  --set output.figures=false -o "$T/scan-int" > /dev/null 2> "$T/scan-int.err" &
pid=$!
sleep 1
kill -INT $pid
wait $pid
rc=$?
[ $rc -eq 130 ] && grep -q "while scanning" "$T/scan-int.err" && [ ! -e "$T/scan-int/scan.csv" ] \
  && ok "SIGINT during a scan: exit 130, no scan.csv" || bad "SIGINT during a scan: rc=$rc $(cat "$T/scan-int.err")"

# --- kill -9 at random points of set-up, tracking and output writing: never a complete
# summary without its files, and a checkpoint left behind always resumes. The kill times
# are drawn over 1.3 times the length of an uninterrupted run on this build (the
# sanitizer build is ten times slower).
t0=$(date +%s.%N)
"$SX" run "${RES[@]}" -o "$T/k9-ref" > /dev/null 2>&1 || bad "kill -9 reference run"
span=$("$PY" -c "import sys; print(1.3 * (float(sys.argv[2]) - float(sys.argv[1])))" "$t0" "$(date +%s.%N)")
for i in $(seq "${SEXTANT_KILL_ROUNDS:-6}"); do
  d="$T/k9-$i"
  "$SX" run "${RES[@]}" -o "$d" > /dev/null 2>&1 &
  pid=$!
  sleep "$("$PY" -c 'import random, sys; print(round(random.uniform(0.01, float(sys.argv[1])), 3))' "$span")"
  kill -9 $pid 2> /dev/null
  wait $pid 2> /dev/null
  complete_or_absent "kill -9 #$i" "$d"
  # A temporary of the write the kill cut short may remain; the next run or resume in
  # the directory removes it.
  if [ -e "$d/checkpoint.bin" ]; then
    "$SX" run --resume "$d" > /dev/null 2> "$d.err" && ok "kill -9 #$i: resumed" || bad "kill -9 #$i: $(cat "$d.err")"
    no_temporaries "kill -9 #$i, resumed" "$d"
  fi
done

# --- a checkpoint.bin that is empty or a directory: refused, not a silent restart from turn 0
"$SX" run "${SHORT[@]}" -o "$T/ck0" > /dev/null 2>&1
: > "$T/ck0/checkpoint.bin"
"$SX" run --resume "$T/ck0" > /dev/null 2> "$T/ck0.err"; rc=$?
[ $rc -eq 2 ] && grep -q "empty" "$T/ck0.err" && ok "empty checkpoint.bin: exit 2" || bad "empty checkpoint: rc=$rc $(cat "$T/ck0.err")"
rm "$T/ck0/checkpoint.bin" && mkdir "$T/ck0/checkpoint.bin"
"$SX" run --resume "$T/ck0" > /dev/null 2> "$T/ck0d.err"; rc=$?
[ $rc -eq 2 ] && grep -q "not a regular file" "$T/ck0d.err" && ok "checkpoint.bin a directory: exit 2" \
  || bad "checkpoint.bin a directory: rc=$rc $(cat "$T/ck0d.err")"
# --- a file name of 254 characters: its temporary (NAME.tmp.PID) still fits NAME_MAX
long="$T/$(printf 'n%.0s' $(seq 249)).yaml"
"$SX" lattice export --format pals -o "$long" > /dev/null 2> "$T/long.err" && [ -s "$long" ] \
  && ok "a 254-character output name is written" || bad "254-character output name: $(cat "$T/long.err")"
# --- check reads the files a run reads (a missing ramp or beam file was "OK")
printf 'control:\n  ramp:\n    file: no-such-ramp.csv\n' > "$T/ramp-missing.yaml"
expect2 "check with a missing ramp file" "cannot open ramp file" "$SX" check "$T/ramp-missing.yaml"
printf 'beam:\n  file: no-such-beam.h5\n' > "$T/beam-missing.yaml"
expect2 "check with a missing beam file" "no-such-beam.h5" "$SX" check "$T/beam-missing.yaml"
# --- an unknown command is an error even beside --help (it printed the general help, exit 0)
expect2 "unknown command with --help" "unknown command 'nosuch'" "$SX" nosuch --help
finish
