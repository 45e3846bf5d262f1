#!/usr/bin/env bash
# The accuracy-vs-cost table of docs/performance.md: for each integrator setting, the
# throughput (`sextant bench`, median of 3, 1 and 2 threads) and the spin-rate error of
# delta = +-1e-4 closed-orbit particles against GL3 with 8 steps per element.
# Usage: bench/accuracy-vs-cost.sh [SEXTANT] [TURNS]     (about 2 minutes on 2 cores)
set -euo pipefail
SX=${1:-build/sextant}
TURNS=${2:-300}
echo "| stages | steps / deflector | steps / quad | pt/s, 1 thread | pt/s, 2 threads | odd part, rel. error | even part, error (rad/s) |"
echo "|---|---|---|---|---|---|---|"
for cfg in "3 1 1" "3 2 2" "3 4 4" "2 1 1" "2 2 1" "2 4 2" "1 4 2" "1 16 4"; do
  read -r st dsteps msteps <<< "$cfg"
  "$SX" bench --json --turns "$TURNS" --set integrator.stages="$st" --set integrator.deflector_steps="$dsteps" \
    --set integrator.magnet_steps="$msteps" |
    /usr/bin/python3 -c '
import json, sys
j = json.load(sys.stdin); r = j["runs"]; a = j["accuracy"]; i = j["integrator"]
print("| %d | %d | %d | %.3g | %.3g | %.2g | %.2g |" % (i["stages"], i["deflector_steps"], i["magnet_steps"],
      r[0]["particle_turns_per_second"], r[-1]["particle_turns_per_second"],
      a["odd_part_relative_error"], a["even_part_error"]))'
done
