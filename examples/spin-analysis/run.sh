#!/usr/bin/env bash
# Spin analysis from the maps: predicted against tracked spin coherence time for a beam
# with vertical emittance, and one and two sextupole families chosen without tracking.
# Usage: bash examples/spin-analysis/run.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/spin-analysis}
SC=examples/spin-analysis/scenario.yaml
mkdir -p "$OUT"
# Three fixed k_s: tracked (a scan, 20 ms each) and predicted (optics --spin).
build/sextant scan $SC --param ring.sextupole.strength --values -0.003,-0.0014,0 -o "$OUT/scan" -q
for ks in -0.003 -0.0014 0; do
  build/sextant optics $SC --set ring.sextupole.strength=$ks --spin --json > "$OUT/predicted_$ks.json.tmp"
  mv "$OUT/predicted_$ks.json.tmp" "$OUT/predicted_$ks.json"
done
# The optimiser: one family, then two, for the longest SCT; and one family for a zero
# beam-mean rate (what the paper's loop drives to). Each optimum is confirmed by its own
# 20 ms tracked run.
for case in "one_family sextupole.strength sct" "two_families sextupole.qf,sextupole.qd sct" \
  "mean_rate sextupole.strength mean_rate"; do
  set -- $case
  build/sextant optimize $SC --knobs "$2" --objective "$3" --json > "$OUT/$1.json.tmp"
  mv "$OUT/$1.json.tmp" "$OUT/$1.json"
done
# Both beams (beam.direction: both): the two families for the sum of the two beams'
# variances; and the spin optics of both beams at the cw beam's two-family optimum and
# at the same knobs swapped (the ccw beam sees QF and QD with their roles exchanged).
build/sextant optimize $SC --knobs sextupole.qf,sextupole.qd --set beam.direction=both --json > "$OUT/both_beams.json.tmp"
mv "$OUT/both_beams.json.tmp" "$OUT/both_beams.json"
read -r qf qd < <(/usr/bin/python3 -c 'import json, sys; k = json.load(open(sys.argv[1]))["knobs"]; print(k[0]["optimum"], k[1]["optimum"])' "$OUT/two_families.json")
for q in "cw_optimum $qf $qd" "swapped $qd $qf"; do
  set -- $q
  build/sextant optics $SC --set "ring.knobs=sextupole.qf=$2,sextupole.qd=$3" --set beam.direction=both --spin --json \
    > "$OUT/both_$1.json.tmp"
  mv "$OUT/both_$1.json.tmp" "$OUT/both_$1.json"
done
# Outside the prediction's domain: the paper's beam (no emittance), whose spread one
# family cancels to the terms the expansion leaves out; the tracked run disagrees and
# the optimiser says so (a warning; "confirmed": false).
build/sextant optimize examples/fixed-sextupole-scan/scenario.yaml --knobs sextupole.strength --json \
  > "$OUT/unconfirmed.json.tmp" 2> "$OUT/unconfirmed.stderr"
mv "$OUT/unconfirmed.json.tmp" "$OUT/unconfirmed.json"
# The same optimum tracked 1 s (577 synchrotron periods, map mode: 4 s), against which the
# 20 ms run's SCT and the prediction's own omitted-orders estimate are compared.
knobs=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["ring_knobs"])' "$OUT/unconfirmed.json")
build/sextant run examples/fixed-sextupole-scan/scenario.yaml --set "ring.knobs=$knobs" --set tracking.duration=1 \
  --set tracking.mode=map --set output.hdf5=false -o "$OUT/unconfirmed_1s" -q > /dev/null
# A second method for the two-family optimum (check.py): the spin optics at three
# settings near it, from which the coefficients are taken as linear in the two knobs.
for q in "-0.001 -0.001" "-0.0012 -0.001" "-0.001 -0.0012"; do
  set -- $q
  build/sextant optics $SC --set "ring.knobs=sextupole.qf=$1,sextupole.qd=$2" --spin --json > "$OUT/linear_$1_$2.json.tmp"
  mv "$OUT/linear_$1_$2.json.tmp" "$OUT/linear_$1_$2.json"
done
/usr/bin/python3 examples/spin-analysis/figures.py "$OUT"
# The invariant spin field off the magic momentum (where it is defined): two methods on
# a grid of the vertical phase space.
PYTHONPATH=build/python /usr/bin/python3 examples/spin-analysis/invariant_spin_field.py "$OUT"
# The rate against momentum (closed orbits) and betatron action (tracked with RF, map
# mode), beside the spin optics' expansion.
PYTHONPATH=build/python /usr/bin/python3 examples/spin-analysis/spin_tune.py "$OUT"
