#!/usr/bin/env bash
# mpirun -np 2: a scan (points over ranks) and a run (particles over ranks, the beam
# average reduced every turn) give the same results as one process.
# Usage: test_mpi.sh SEXTANT MPIEXEC EXAMPLES_DIR
set -u
SX=$(realpath "$1")
MPI=$2
EX=$(realpath "$3")
source "$(dirname "$0")/harness.sh"
FLAGS=(--oversubscribe)
[ "$(id -u)" -eq 0 ] && FLAGS+=(--allow-run-as-root)
RUN=(--set beam.particles=9 --set tracking.duration=4e-3 --set control.polarimeter.noise=1e-5 --set output.figures=false)
"$SX" run "${RUN[@]}" -o "$T/one" > /dev/null || bad "serial run"
if "$MPI" "${FLAGS[@]}" -np 2 "$SX" run "${RUN[@]}" -o "$T/two" > "$T/two.log" 2>&1; then
  grep -q "x 2 ranks" "$T/two.log" && ok "run on 2 ranks" || bad "run did not use 2 ranks: $(cat "$T/two.log")"
  for f in particles.csv timeseries.csv; do
    cmp -s "$T/one/$f" "$T/two/$f" && ok "run: $f identical to one rank" || bad "run: $f differs from one rank"
  done
else bad "mpirun run: $(cat "$T/two.log")"; fi
SCAN=("$EX/fixed-sextupole-scan/scenario.yaml" --set beam.particles=4 --set tracking.duration=1e-3 --set output.figures=false
      --param ring.sextupole.strength --values=-0.004:0.002:5)
"$SX" scan "${SCAN[@]}" -o "$T/s1" > /dev/null || bad "serial scan"
if "$MPI" "${FLAGS[@]}" -np 2 "$SX" scan "${SCAN[@]}" -o "$T/s2" > "$T/s2.log" 2>&1; then
  grep -q "x 2 ranks" "$T/s2.log" && ok "scan on 2 ranks" || bad "scan did not use 2 ranks"
  # all columns but wall_seconds (the last)
  if diff <(rev "$T/s1/scan.csv" | cut -d, -f2- | rev) <(rev "$T/s2/scan.csv" | cut -d, -f2- | rev) > /dev/null; then
    ok "scan.csv identical to one rank"
  else bad "scan.csv differs from one rank"; fi
  [ "$(ls "$T/s2/points" | wc -l)" = 5 ] && ok "every point's run directory written" || bad "points missing"
else bad "mpirun scan: $(cat "$T/s2.log")"; fi
# SIGTERM under MPI: multi-rank runs write no checkpoint, so the message must not offer
# --resume (it did), and the partial outputs say incomplete.
"$MPI" "${FLAGS[@]}" -np 2 "$SX" run --set tracking.duration=3 --set output.figures=false -o "$T/term" \
  > "$T/term.log" 2>&1 &
pid=$!
# Signal once the run is under way (its directory's scenario.yaml written), not after a
# fixed time: a loaded machine starts mpirun's ranks late.
for _ in $(seq 200); do [ -e "$T/term/scenario.yaml" ] && break; sleep 0.1; done
sleep 1
kill -TERM $pid
wait $pid
if grep -q "write no checkpoint" "$T/term.log" && ! grep -q -- "--resume" "$T/term.log"; then
  ok "SIGTERM under MPI: no --resume offered"
else bad "SIGTERM under MPI: $(cat "$T/term.log")"; fi
grep -q '"complete": false' "$T/term/summary.json" 2> /dev/null && ok "SIGTERM under MPI: partial summary incomplete" \
  || bad "SIGTERM under MPI: no partial summary"
finish
