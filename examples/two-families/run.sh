#!/usr/bin/env bash
# One family against two, on one signal and on two (the beam and a pilot bunch, the
# response-matrix loop, its matrix from test runs or from a lock-in in the fill), on the
# paper's ring (hybrid696) and the 800 m ring (pedm800),
# every loop starting from k_s = 0; then the spin optics' predicted SCT at each loop's
# knobs averaged over the rate fit's window (optics --spin, no tracking), and the
# optimiser's two-family optimum (its knobs from sextant optimize, run once); then the
# same beam without vertical emittance (flat_beam.py and the runs that test it).
# Usage: bash examples/two-families/run.sh [OUT] [DURATION_S MODE]
#   (default: 1 s of storage, element mode, about 9 min here; ctest runs 0.1 s element)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-runs/two-families}
SC=examples/two-families/scenario.yaml
mkdir -p "$OUT"
EXTRA=()
if [ $# -ge 3 ]; then EXTRA=(--set "tracking.duration=$2" --set "tracking.mode=$3"); fi
# Gains. One family: the paper's (K_P = K_D = 300 T/m^2/rad) on hybrid696; below
# transition (pedm800) the loop's sign turns (docs/reference-optics.md): -10. Two
# families: each set for a loop factor |R_ff| tau (K_P + 2 K_D) near 1 or below on its
# signal's response (docs/theory.md, "Several families").
for ring in hybrid696 pedm800; do
  if [ $ring = hybrid696 ]; then g1=300; g=100; g2=8; else g1=-10; g=-30; g2=-20; fi
  R=(--set ring.preset=$ring)
  TWO=(--set control.pid.knob=sextupole.qf --set control.pid.kp=$g --set control.pid.kd=$g
       --set control.pid2.enabled=true --set control.pid2.kp=$g2 --set control.pid2.kd=$g2)
  build/sextant run -q $SC "${R[@]}" "${EXTRA[@]}" --set control.pid.kp=$g1 --set control.pid.kd=$g1 \
    --set beam.pilot.particles=0 -o "$OUT/$ring/one" > /dev/null
  build/sextant run -q $SC "${R[@]}" "${EXTRA[@]}" "${TWO[@]}" --set beam.pilot.particles=0 -o "$OUT/$ring/shared" > /dev/null
  build/sextant run -q $SC "${R[@]}" "${EXTRA[@]}" "${TWO[@]}" --set control.scheme=response_matrix \
    -o "$OUT/$ring/matrix" > /dev/null
  # The same loop with its matrix measured in the fill (the families dithered by
  # +-1e-3 T/m^2 with the loops open for two cycles, then closed): no test runs.
  build/sextant run -q $SC "${R[@]}" "${EXTRA[@]}" "${TWO[@]}" --set control.scheme=response_matrix \
    --set control.response.measure=lock_in --set control.response.step=1e-3 -o "$OUT/$ring/lockin" > /dev/null
  # A flat beam (no vertical emittance): the one-family loop.
  FLAT=(--set beam.transverse.emittance_y=0)
  build/sextant run -q $SC "${R[@]}" "${EXTRA[@]}" "${FLAT[@]}" --set control.pid.kp=$g1 --set control.pid.kd=$g1 \
    --set beam.pilot.particles=0 -o "$OUT/$ring/one_flat" > /dev/null
  for case in one shared matrix lockin one_flat; do
    knobs=$(/usr/bin/python3 examples/two-families/final_knobs.py "$OUT/$ring/$case")
    beam=()
    [ $case = one_flat ] && beam=("${FLAT[@]}")
    build/sextant optics $SC --set ring.preset=$ring --set beam.pilot.particles=0 "${beam[@]}" --set "ring.knobs=$knobs" \
      --spin --json > "$OUT/$ring/$case/predicted.json.tmp"
    mv "$OUT/$ring/$case/predicted.json.tmp" "$OUT/$ring/$case/predicted.json"
  done
  # The spin optics at the optimiser's two-family optimum of this beam (sextant optimize
  # $SC --set ring.preset=RING --set beam.pilot.particles=0 --knobs sextupole.qf,sextupole.qd,
  # about a minute each; its knobs, from the README, here).
  if [ $ring = hybrid696 ]; then opt=sextupole.qf=-0.0011024191407482272,sextupole.qd=-0.0010011460258096713
  else opt=sextupole.qf=-0.0022982829453309195,sextupole.qd=-0.0033864235399995416; fi
  build/sextant optics $SC "${R[@]}" --set beam.pilot.particles=0 --set "ring.knobs=$opt" --spin --json \
    > "$OUT/$ring/optimum.json.tmp"
  mv "$OUT/$ring/optimum.json.tmp" "$OUT/$ring/optimum.json"
done
# What a second family can do, with and without vertical emittance, from the spin optics
# (flat_beam.py), and the flat beam tracked at its two-family optimum, the loops off.
PYTHONPATH=build/python /usr/bin/python3 examples/two-families/flat_beam.py "$OUT" > /dev/null
for ring in hybrid696 pedm800; do
  knobs=$(/usr/bin/python3 -c 'import json, sys; k = json.load(open(sys.argv[1]))[sys.argv[2]]["flat"]["two_family_knobs"]
print(f"sextupole.qf={k[0]!r},sextupole.qd={k[1]!r}")' "$OUT/flat_beam.json" $ring)
  build/sextant run -q $SC --set ring.preset=$ring "${EXTRA[@]}" --set beam.transverse.emittance_y=0 \
    --set beam.pilot.particles=0 --set control.pid.enabled=false --set "ring.knobs=$knobs" -o "$OUT/$ring/two_flat" > /dev/null
done
/usr/bin/python3 examples/two-families/figures.py "$OUT"
