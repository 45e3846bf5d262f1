#!/usr/bin/env bash
# Uniform radial field with both beams: B_r = 0, 1, 10, 100 pT and 1 nT (one scan), one
# particle at delta = 0 at 1 nT, the ideal ring's Twiss functions for each direction (the
# linear theory's input), the false EDM against k_s, the momentum spread and the RF
# voltage; then table.md and radial_field.png (study.py).
# Usage: bash examples/radial-field/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/radial-field
OUT=${1:-runs/radial-field}
mkdir -p "$OUT"
KS_VALUES=-0.003,-0.002,-0.0016,-0.001,0,0.001  # T/m^2 (study.py reads them in this order)
$SX optics --json > "$OUT/optics.json"
$SX optics --set beam.direction=cw --twiss "$OUT/twiss_cw.csv" > /dev/null
$SX optics --set beam.direction=ccw --twiss "$OUT/twiss_ccw.csv" > /dev/null
$SX scan -q $EX/scenario.yaml --param ring.imperfections.radial_field --values 0,1e-12,1e-11,1e-10,1e-9 \
  -o "$OUT/scan" > /dev/null
$SX run -q $EX/scenario.yaml --set ring.imperfections.radial_field=1e-9 --set beam.particles=1 \
  --set beam.momentum.delta=0 -o "$OUT/one_particle" > /dev/null
$SX run -q $EX/scenario.yaml --set ring.imperfections.radial_field=1e-9 --set tracking.duration=0.04 \
  -o "$OUT/long" > /dev/null
# The false EDM against a fixed k_s at 1 nT, the loop off (32 particles of the same spread).
$SX scan -q $EX/scenario.yaml --set ring.imperfections.radial_field=1e-9 --set control.pid.enabled=false \
  --set beam.particles=32 --param ring.sextupole.strength --values "$KS_VALUES" -o "$OUT/ks_scan" > /dev/null
# The false EDM against the momentum spread and the RF voltage at 1 nT, k_s = 0, the loop
# off (32 particles; sigma = 1e-4 at 1890 V is the k_s scan's point at 0), and the spin
# optics at each voltage: the synchrotron-averaged K, formula and tracked (study.py's
# prediction of each beam's rate from its particles' delta^2).
NOLOOP=(--set ring.imperfections.radial_field=1e-9 --set control.pid.enabled=false --set ring.sextupole.strength=0)
$SX scan -q $EX/scenario.yaml "${NOLOOP[@]}" --set beam.particles=32 --param beam.momentum.sigma --values 5e-5,1.5e-4 \
  -o "$OUT/sigma_scan" > /dev/null
$SX scan -q $EX/scenario.yaml "${NOLOOP[@]}" --set beam.particles=32 --param ring.rf.voltage --values 945,3780 \
  -o "$OUT/voltage_scan" > /dev/null
for v in 945 1890 3780; do
  $SX optics $EX/scenario.yaml "${NOLOOP[@]}" --set beam.particles=1 --set ring.rf.voltage=$v --spin --json \
    > "$OUT/spin_optics_$v.json"
done
/usr/bin/python3 $EX/study.py "$OUT"
