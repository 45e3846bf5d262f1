#!/usr/bin/env bash
# The paper's loop from outside: `sextant serve --lock-step` serves the scenario over Tango,
# client.py (a separate process) runs the PID against it; then `sextant run` of the same
# scenario, the built-in loop, for check.py to compare. Needs python3-tango.
# Usage: bash examples/outside-loop/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SX=build/sextant
EX=examples/outside-loop
OUT=${1:-runs/outside-loop}
mkdir -p "$OUT"
PORT=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])')
$SX serve $EX/scenario.yaml --lock-step --port "$PORT" -o "$OUT/served" > "$OUT/serve.log" 2>&1 &
server=$!
trap 'kill $server 2> /dev/null || true' EXIT
/usr/bin/python3 $EX/client.py "tango://localhost:$PORT/sextant/ring/1#dbase=no" | tee "$OUT/client.log"
kill $server
wait $server 2> /dev/null || true
$SX run -q $EX/scenario.yaml -o "$OUT/builtin" > /dev/null
