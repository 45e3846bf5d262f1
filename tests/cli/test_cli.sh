#!/usr/bin/env bash
# The command-line contract (README: Commands, Run directory, exit codes): keys, outputs, exit codes.
# Usage: test_cli.sh PATH/TO/sextant FIXTURE_DIR
set -u
SX=$(realpath "$1")
FIX=$(realpath "$2")
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
source "$(dirname "$0")/harness.sh"
json() { "$PY" -c "import json,sys; print(json.load(open(sys.argv[1]))[sys.argv[2]])" "$@"; }
near() { "$PY" -c "import sys; a,b,t=map(float,sys.argv[1:]); sys.exit(0 if abs(a-b)<=t else 1)" "$@"; }

# optics --json: tunes against docs/reference-optics.md within 5e-4
for pair in "0.05 1.9246" "0.04 1.9035" "0.06 1.9500"; do
  set -- $pair
  if "$SX" optics --json --set ring.quadrupole.gradient="$1" > "$T/o.json"; then
    q=$(json "$T/o.json" qx)
    near "$q" "$2" 5e-4 && ok "optics qx($1) = $q" || bad "optics qx($1) = $q, expected $2"
  else bad "optics --json exit code"; fi
done
for k in qx qy chromaticity_x chromaticity_y slip_factor circumference revolution_frequency synchrotron_tune; do
  json "$T/o.json" "$k" > /dev/null 2>&1 && ok "optics key $k" || bad "optics key $k missing"
done

# the single-particle reference run (README: one delta = 1e-4 proton, closed orbit, RF off)
if "$SX" run --set beam.particles=1 --set beam.momentum.delta=1e-4 --set beam.launch=closed_orbit \
    --set ring.rf.enabled=false --set control.pid.enabled=false --set tracking.duration=2e-4 -o "$T/r1" > "$T/r1.log"; then
  r=$(json "$T/r1/summary.json" spin_rate_mean)
  # Independent estimate (tests/physics): the closed-orbit one-turn spin advance, -51.05 rad/s.
  near "$r" -51.05 0.05 && ok "single-particle spin_rate_mean = $r rad/s" || bad "spin_rate_mean = $r"
  for k in spin_rate_mean spin_rate_rms spin_coherence_time final_sextupole_strength turns wall_seconds; do
    json "$T/r1/summary.json" "$k" > /dev/null 2>&1 && ok "summary key $k" || bad "summary key $k missing"
  done
  for f in particles.csv timeseries.csv scenario.yaml provenance.json; do
    [ -s "$T/r1/$f" ] && ok "run writes $f" || bad "run does not write $f"
  done
  head -1 "$T/r1/particles.csv" | grep -q 'delta,x0,px0,y0,py0,spin_rate' && ok "particles.csv columns" || bad "particles.csv columns"
  # The resolved scenario reproduces the run.
  "$SX" check "$T/r1/scenario.yaml" > /dev/null && ok "resolved scenario passes check" || bad "resolved scenario fails check"
else bad "single-particle run exit code"; fi

# 74-particle beam on the design orbit, short
if "$SX" run --set tracking.duration=5e-5 -o "$T/r74" > /dev/null; then
  n=$(($(wc -l < "$T/r74/particles.csv") - 1))
  [ "$n" = 74 ] && ok "default beam has 74 particles" || bad "default beam has $n particles"
else bad "beam run exit code"; fi

# progress: a bar with the time left on a terminal (script(1) gives the run a pty); none with
# --quiet, none when stderr is not a terminal
P=(run --set tracking.duration=2e-3 --set output.figures=false)
script -qec "$SX ${P[*]} -o $T/pty1" /dev/null > "$T/pty1.log" 2>&1
grep -q "s left" "$T/pty1.log" && ok "progress bar on a terminal" || bad "no progress bar on a terminal: $(tail -c 300 "$T/pty1.log")"
script -qec "$SX ${P[*]} --quiet -o $T/pty2" /dev/null > "$T/pty2.log" 2>&1
grep -q "s left" "$T/pty2.log" && bad "--quiet still shows the bar" || ok "--quiet: no progress bar"
"$SX" "${P[@]}" -o "$T/nopty" > /dev/null 2> "$T/nopty.err"
grep -q "s left" "$T/nopty.err" && bad "a bar without a terminal" || ok "no progress bar without a terminal"

# config and check
"$SX" config > "$T/c.yaml" && grep -q 'gradient: 0.05  # \[T/m\]' "$T/c.yaml" && ok "config prints keys with units" || bad "config"
"$SX" check "$T/c.yaml" > /dev/null && ok "config output passes check" || bad "config output fails check"

# bench
if "$SX" bench --json --turns 5 --repeat 1 > "$T/b.json"; then
  for k in particle_turns_per_second threads seconds_per_storage_second_74; do
    json "$T/b.json" "$k" > /dev/null 2>&1 && ok "bench key $k" || bad "bench key $k missing"
  done
else bad "bench exit code"; fi
# tracking.threads = N is measured alone, and the storage-second figure is from it
if "$SX" bench --json --turns 5 --repeat 1 --set tracking.threads=1 > "$T/b1.json" &&
   /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(not (d['threads'] == 1 and [r['threads'] for r in d['runs']] == [1] and d['seconds_per_storage_second_74_threads'] == 1 and abs(d['seconds_per_storage_second_74'] - 74 * 257743.584107 / d['runs'][0]['particle_turns_per_second']) < 1e-6 * d['seconds_per_storage_second_74']))" "$T/b1.json"
then ok "bench --set tracking.threads=1 measures one thread"; else bad "bench ignores tracking.threads"; fi
/usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); sys.exit(not (d['seconds_per_storage_second_74_threads'] in ('auto', 1)))" "$T/b.json" \
  && ok "bench: the storage-second figure is the default thread count's" || bad "bench storage-second threads"

# bad input: exit code 2, message naming file, line and key; never a crash
expect2 "malformed YAML" "malformed.yaml:[0-9]*:[0-9]*: malformed YAML" "$SX" run "$FIX/malformed.yaml" -o "$T/x"
expect2 "unknown key with did-you-mean" "did you mean 'ring.sextupole.strength'" "$SX" check "$FIX/typo.yaml"
expect2 "wrong type" "typo.yaml" "$SX" check "$FIX/typo.yaml"
expect2 "wrong type names key" "'beam.particles' expects an integer" "$SX" check "$FIX/wrong_type.yaml"
expect2 "negative length" "'ring.quadrupole.length' expects a finite number > 0" "$SX" check "$FIX/negative_length.yaml"
expect2 "NaN" "not finite" "$SX" run --set tracking.duration=.nan -o "$T/x"
expect2 "unstable lattice" "unstable" "$SX" optics --set ring.quadrupole.gradient=1.0
expect2 "missing file" "cannot open" "$SX" run "$T/nope.yaml" -o "$T/x"
expect2 "bad --set" "expected KEY=VALUE" "$SX" run --set nonsense -o "$T/x"
expect2 "unknown option" "" "$SX" run --frobnicate
[ ! -e "$T/x" ] && ok "failed runs leave no output folder" || bad "failed runs left $T/x"

# A ring from a YAML description equals the preset (same elements; the preset splits
# one quad around the RF cavity, so integration round-off differs at ~1e-10).
"$SX" optics --json > "$T/p.json"
if "$SX" optics --json "$FIX/ring_from_file.yaml" > "$T/f.json"; then
  for k in qx qy slip_factor; do
    near "$(json "$T/f.json" $k)" "$(json "$T/p.json" $k)" 1e-8 && ok "file ring equals preset ($k)" || bad "file ring $k differs"
  done
else bad "file ring optics"; fi

# The default job: no arguments = the paper's headline PID study (74 particles, 20 ms).
# SEXTANT_CLI_SANITIZED=1 (the sanitizer build's ctest) runs its first millisecond
# instead: 20 ms take minutes under the sanitizers, for the code the first millisecond
# already runs; the main build runs it with no arguments.
SANITIZED=${SEXTANT_CLI_SANITIZED:-0}
DEFAULT_ARGS=()
[ "$SANITIZED" = 1 ] && DEFAULT_ARGS=(--set tracking.duration=1e-3)
if (cd "$T" && "$SX" run "${DEFAULT_ARGS[@]}" > default.log 2>&1); then
  for f in summary.json timeseries.csv run.h5; do
    [ -s "$T/sextant-run/$f" ] && ok "default run writes $f" || bad "default run does not write $f"
  done
  for k in final_sextupole_strength spin_rate_mean spin_rate_rms spin_coherence_time turns wall_seconds; do
    json "$T/sextant-run/summary.json" "$k" > /dev/null 2>&1 && ok "summary key $k" || bad "summary key $k missing"
  done
  head -1 "$T/sextant-run/timeseries.csv" | grep -q 'time,mean_sx,.*error,p_term,i_term,d_term,ks_set,ks_applied' \
    && ok "timeseries.csv columns" || bad "timeseries.csv columns"
  grep -q "final k_s" "$T/default.log" && ok "default run prints the final k_s" || bad "default run output"
  if "$SX" plot "$T/sextant-run" > /dev/null; then
    for f in ks.png mean_sx.png polarization.png spin_rate_vs_delta.png sx_per_particle.png; do
      [ -s "$T/sextant-run/$f" ] && ok "plot writes $f" || bad "plot does not write $f"
    done
  else bad "plot of a run"; fi
else bad "default run exit code"; fi

# The noisy polarimeter case (100 urad, K_P = 5, K_D = 0; short).
"$SX" run --set control.polarimeter.noise=1e-4 --set control.pid.kp=5 --set control.pid.kd=0 \
  --set beam.particles=4 --set tracking.duration=1e-3 -o "$T/noisy" > /dev/null \
  && ok "noisy PID run" || bad "noisy PID run"
# A deliberately wrong gain sign is warned about.
"$SX" run --set control.pid.kp=-300 --set control.pid.kd=-300 --set tracking.duration=1e-5 -o "$T/wrong" 2> "$T/wrong.err" > /dev/null
grep -q "positive feedback" "$T/wrong.err" && ok "wrong gain sign warned" || bad "no warning for a wrong gain sign"
# sextant check says so too, before anything runs (and not for the right sign).
"$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set control.pid.kp=-300 --set control.pid.kd=-300 \
  2> "$T/check_wrong.err" > /dev/null && grep -q "positive feedback" "$T/check_wrong.err" \
  && ok "check warns of a wrong gain sign" || bad "check: no warning for a wrong gain sign"
"$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" 2> "$T/check_right.err" > /dev/null \
  && ! grep -q "positive feedback" "$T/check_right.err" && ok "check: no warning for the right sign" \
  || bad "check warned of the right gain sign"

# A counting polarimeter whose loop would wait so long for its counts that its P term
# overshoots (the loop factor over 2 by the run's end: 0.6 s * 14 rad/s/(T/m^2) * 0.6):
# warned; at a tenth of the gain not; the update error without the counting model refused.
CNT=(--set control.polarimeter.model=counting --set control.polarimeter.window=period --set control.pid.kd=0
     --set control.pid.period=0.05 --set beam.intensity=1e11 --set control.polarimeter.lifetime=100
     --set control.polarimeter.update_error=1e-3 --set tracking.duration=1e-5 --set beam.particles=4)
"$SX" run "${CNT[@]}" --set control.pid.kp=0.6 -o "$T/cnt-fast" 2> "$T/cnt-fast.err" > /dev/null
grep -q "loop factor .* exceeds 2" "$T/cnt-fast.err" && ok "counting: an unstable waiting loop warned" \
  || bad "counting: no loop-factor warning: $(cat "$T/cnt-fast.err")"
"$SX" run "${CNT[@]}" --set control.pid.kp=0.06 -o "$T/cnt-slow" 2> "$T/cnt-slow.err" > /dev/null
! grep -q "loop factor" "$T/cnt-slow.err" && ok "counting: no warning at a tenth of the gain" \
  || bad "counting: warned at a stable gain"
expect2 "update_error without the counting model" "needs the counting model" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set control.polarimeter.update_error=1e-3
# The optimiser says when an optimum is at a bound of its range (here at k_s = 0, the true
# one at -0.0014 outside [0, 0.002]): a warning and summary's at_bound. Main build only:
# its three spin-optics evaluations take 90 s under the sanitizers.
if [ "$SANITIZED" != 1 ]; then
  "$SX" optimize "$FIX/../../examples/spin-analysis/scenario.yaml" --knobs sextupole.strength=0:0.002 \
    --confirm-duration 0 --max-evaluations 3 --json > "$T/bound.json" 2> "$T/bound.err" \
    && grep -q "is at the lower bound of its range" "$T/bound.err" \
    && [ "$(json "$T/bound.json" at_bound)" = "['sextupole.strength']" ] && ok "optimize: an optimum at a bound is warned" \
    || bad "optimize: at a bound: $(cat "$T/bound.err")"
fi
# An A(theta) table: a short run counts with it; what is not a table is refused by name.
ATAB=(--set control.polarimeter.model=counting --set beam.intensity=1e12
      --set "control.polarimeter.analysing_power_table=5 0.2 3; 10 0.6 2; 15 0.5 1")
"$SX" run "${ATAB[@]}" --set control.polarimeter.acceptance="6 14" --set beam.particles=4 \
  --set tracking.duration=1e-3 -o "$T/atab" > /dev/null 2>&1 \
  && "$PY" -c "import csv, sys, math; r = list(csv.DictReader(open(sys.argv[1])))
sys.exit(0 if len(r) == 9 and all(float(x['counts_up']) > 0 and math.isfinite(float(x['measured_sx_error'])) for x in r) else 1)" \
  "$T/atab/timeseries.csv" && ok "counting with an A(theta) table" || bad "counting with an A(theta) table"
# Its <A> and sqrt(<A^2>) in summary.json against a trapezoid sum over 6 to 14 degrees of
# the table's A and dsigma/dOmega (linear between rows) times sin(theta).
"$PY" - "$T/atab/summary.json" << 'PYEOF' && ok "A(theta): <A> and the figure of merit" || bad "A(theta): <A>, figure of merit"
import json, math, sys
rows = [(5, 0.2, 3.0), (10, 0.6, 2.0), (15, 0.5, 1.0)]
def lin(t, k):
    for (t0, *a), (t1, *b) in zip(rows, rows[1:]):
        if t0 <= t <= t1:
            return a[k] + (t - t0) / (t1 - t0) * (b[k] - a[k])
def integral(a, b, f, n=20000):
    h = (b - a) / n
    return h * sum(f(a + i * h) * (0.5 if i in (0, n) else 1) for i in range(n + 1))
w = lambda t: lin(t, 1) * math.sin(math.radians(t))
def events_and_mean(a, b):
    e = integral(a, b, w)
    return e, integral(a, b, lambda t: w(t) * lin(t, 0)) / e
mean = events_and_mean(6, 14)[1]
# <A^2> is over the bins the counts are drawn in: each table interval's mean A.
bins = [events_and_mean(6, 10), events_and_mean(10, 14)]
fom = math.sqrt(sum(e * a * a for e, a in bins) / sum(e for e, _ in bins))
d = json.load(open(sys.argv[1]))
ok = abs(d["polarimeter_mean_analysing_power"] - mean) < 1e-8 and abs(d["polarimeter_figure_of_merit"] - fom) < 1e-8
print(d["polarimeter_mean_analysing_power"], mean, d["polarimeter_figure_of_merit"], fom)
sys.exit(0 if ok else 1)
PYEOF
expect2 "A(theta) table without the counting model" "the counting model's" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set "control.polarimeter.analysing_power_table=5 0.2 3; 10 0.6 2"
expect2 "A(theta) table and analysing_power" "not both" "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" \
  "${ATAB[@]}" --set control.polarimeter.analysing_power=0.5
expect2 "A(theta) table with a word" "'x' is not a number" "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" \
  "${ATAB[@]}" --set "control.polarimeter.analysing_power_table=5 0.2 3; 10 x 2"
expect2 "acceptance outside the A(theta) table" "key 'control.polarimeter.acceptance': the acceptance 4 to 14 degrees" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" "${ATAB[@]}" --set control.polarimeter.acceptance="4 14"
expect2 "acceptance without an A(theta) table" "needs an A(theta) table" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set control.polarimeter.acceptance="4 5"
# check refuses the stochastic effects' set-ups as run does.
expect2 "check: intrabeam scattering without the bunch's particles" "needs the bunch's particles" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set ring.ibs.model=nagaitsev
expect2 "check: RF noise without a cavity" "RF noise needs an RF cavity" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set ring.rf.enabled=false --set ring.rf.noise.phase=1e-4
expect2 "check: an unknown gas" "unknown molecule 'Xe'" \
  "$SX" check "$FIX/../../examples/pid-beam/scenario.yaml" --set ring.gas.pressure=1e-9 --set ring.gas.composition=Xe

# scan: range syntax, scan.csv, scan.json, figure.
if "$SX" scan "$FIX/../../examples/fixed-sextupole-scan/scenario.yaml" --set beam.particles=4 \
    --set tracking.duration=1e-3 --param ring.sextupole.strength --values -0.004:0.002:4 -o "$T/scan" > /dev/null; then
  n=$(($(wc -l < "$T/scan/scan.csv") - 1))
  [ "$n" = 4 ] && ok "scan.csv has 4 rows" || bad "scan.csv has $n rows"
  head -1 "$T/scan/scan.csv" | grep -q '^ring.sextupole.strength,spin_rate_mean,spin_rate_rms,slope,curvature,spin_coherence_time' \
    && ok "scan.csv columns" || bad "scan.csv columns"
  json "$T/scan/scan.json" zero_crossing > /dev/null && ok "scan.json zero crossing" || bad "scan.json"
  "$SX" plot "$T/scan" > /dev/null && [ -s "$T/scan/rate_vs_param.png" ] && ok "plot of a scan" || bad "plot of a scan"
else bad "scan exit code"; fi
expect2 "scan bad range" "is not a number" "$SX" scan "$FIX/../../examples/fixed-sextupole-scan/scenario.yaml" --param ring.sextupole.strength --values 0:1:x -o "$T/y"
expect2 "scan unknown key" "did you mean" "$SX" scan "$FIX/../../examples/fixed-sextupole-scan/scenario.yaml" \
  --param ring.sextupole.strenght --values 0,1 -o "$T/y"
expect2 "plot of no run" "neither a run directory" "$SX" plot "$T"
[ ! -e "$T/y" ] && ok "failed scans leave no output folder" || bad "failed scan left $T/y"

finish
