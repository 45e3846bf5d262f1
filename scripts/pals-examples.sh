#!/usr/bin/env bash
# Reads every example of the PALS standard's repository with sextant and prints a
# Markdown table: whether sextant reads the file (`sextant lattice export`), and for
# those it reads, the periodic optics of the line closed into a ring (`sextant optics`),
# otherwise the reason it gives. docs/interchange.md holds the table of the commit it
# implements.
# Usage: bash scripts/pals-examples.sh PALS_CHECKOUT [SEXTANT]
#   (a checkout of github pals-project/pals; SEXTANT defaults to build/sextant)
set -uo pipefail
pals=${1:?usage: pals-examples.sh PALS_CHECKOUT [SEXTANT]}
sx=$(realpath "${2:-build/sextant}")
out=$(mktemp)
trap 'rm -f "$out" "$out.err"' EXIT
cd "$pals" || exit 2
echo "| file | read | optics as a ring, or what sextant says |"
echo "|---|---|---|"
find examples -name '*.pals.yaml' | LC_ALL=C sort | while read -r f; do
  set_ring=(--set ring.preset=file --set "ring.lattice_file=$f")
  if err=$("$sx" lattice export --format pals "${set_ring[@]}" -o "$out" 2>&1 >/dev/null); then
    if "$sx" optics --json "${set_ring[@]}" >"$out" 2>"$out.err"; then
      what=$(/usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); print("Q_x %.4f, Q_y %.4f" % (d["qx"], d["qy"]))' "$out")
    else
      what=$(grep 'error:' "$out.err" | head -1 | sed 's/^sextant: error: //')
    fi
    echo "| ${f#examples/} | yes | ${what//|/\\|} |"
  else
    msg=$(grep 'error:' <<<"$err" | head -1 | sed "s|^sextant: error: ||; s|^$f:[0-9]*: ||; s|^$f: ||")
    echo "| ${f#examples/} | no | ${msg//|/\\|} |"
  fi
done
