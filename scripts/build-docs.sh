#!/usr/bin/env bash
# The documentation site (Sphinx + MyST, warnings as errors) into build/docs/html:
# docs/*.md as they are, and pages generated here, never copied by hand: the command
# line (each subcommand's --help), the scenario keys (from `sextant config`), the
# studies (each example's README with its figures) and the Python API (autodoc of the
# built module). Needs the build (scripts/build.sh) and python3-sphinx, -myst-parser,
# -numpydoc, -pydata-sphinx-theme and libjs-mathjax (scripts/install-deps.sh); the site
# carries its own copy of MathJax (the parts its TeX-AMS_CHTML configuration loads), so
# its maths is typeset without a network. tests/docs/check_site.py checks the result.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=$(realpath "${1:-build}")
SX=$BUILD/sextant
SRC=$BUILD/docs/src
rm -rf "$SRC" "$BUILD/docs/html"
mkdir -p "$SRC/studies"
cp docs/*.md docs/conf.py "$SRC/"
MJ=/usr/share/javascript/mathjax
for part in MathJax.js config/TeX-AMS_CHTML.js extensions jax/input/TeX jax/output/CommonHTML jax/output/PreviewHTML jax/element \
            fonts/HTML-CSS/TeX/woff localization/en; do
  mkdir -p "$(dirname "$SRC/_static/mathjax/$part")"
  cp -rL "$MJ/$part" "$SRC/_static/mathjax/$part"
done

{
  echo "# Command line"
  echo
  echo "Every subcommand's \`--help\`, as this build prints it."
  for sub in "" run scan plot serve optics optimize config check elements bench "lattice export"; do
    echo
    if [ -z "$sub" ]; then echo "## sextant"; else echo "## sextant $sub"; fi
    echo
    echo '```text'
    # shellcheck disable=SC2086
    "$SX" $sub --help
    echo '```'
  done
} > "$SRC/cli.md"

"$SX" config > "$BUILD/docs/config.yaml"
/usr/bin/python3 - "$BUILD/docs/config.yaml" > "$SRC/keys.md" <<'PY'
import re, sys
print("# Scenario keys\n")
print("Every key of a scenario file, with its default, unit and meaning: the output of")
print("`sextant config` (the resolved default scenario), tabulated. `--set KEY=VALUE` sets any")
print("of them on the command line.\n")
print("| key | default | unit | meaning |")
print("|---|---|---|---|")
stack = []
for line in open(sys.argv[1]):
    if not line.strip() or line.lstrip().startswith("#"):
        continue
    indent = len(line) - len(line.lstrip())
    m = re.match(r"\s*([\w.]+):\s*(.*)$", line.rstrip("\n"))
    if not m:
        continue
    key, rest = m.group(1), m.group(2)
    while stack and stack[-1][0] >= indent:
        stack.pop()
    if rest == "" or rest.startswith("#") and "[" not in rest:
        stack.append((indent, key))
        continue
    value, _, comment = rest.partition("  # ")
    unit, meaning = "", comment
    um = re.match(r"\[([^\]]*)\]\s*(.*)", comment)
    if um:
        unit, meaning = um.group(1), um.group(2)
    full = ".".join([k for _, k in stack] + [key])
    esc = lambda s: s.replace("|", "\\|")
    print(f"| `{full}` | `{esc(value.strip())}` | {esc(unit)} | {esc(meaning)} |")
PY

{
  echo "# Studies"
  echo
  echo "Each study is an example in \`examples/\`: its scenario, the one command, the paper's"
  echo "numbers beside ours, its figures and wall time. Each runs in the test command, which"
  echo "asserts the numbers below; the studies of one beam have a notebook (\`examples/NAME/NAME.ipynb\`)."
  echo
  echo '```{toctree}'
  echo ':maxdepth: 1'
  echo
  # In the order of the README's table of studies, then any other example.
  for n in $(grep -o '](examples/[a-z0-9-]*)' README.md | sed 's|](examples/||; s|)||' | awk '!seen[$0]++') \
           $(ls examples); do
    d=examples/$n
    [ -f "$d/README.md" ] || continue
    [ -e "$SRC/studies/$n" ] && continue
    mkdir -p "$SRC/studies/$n"
    cp "$d"/README.md "$SRC/studies/$n/"
    cp "$d"/*.png "$SRC/studies/$n/" 2> /dev/null || true
    echo "$n/README"
  done
  echo '```'
} > "$SRC/studies/index.md"

# The output columns, from the result tables the writers iterate over (run/result_tables.hpp).
PYTHONPATH=$BUILD/python /usr/bin/python3 - > "$SRC/outputs.md" <<'PY'
import sextant
where = {
    "particles": "particles.csv (between `index` and `beam`, one row per particle of every beam), run.h5 "
                 "`/particle_results` (numbers; the first beam at the root, another under `/NAME`), "
                 "`sextant.Run.particles`",
    "turns": "run.h5 `/turn` (per beam), `sextant.Run.turns_data` and `Run.beam_turns(NAME)`",
    "control": "timeseries.csv and run.h5 `/control` (per-family columns again as `NAME_2`, ... for a "
               "second family), `sextant.Run.control`",
    "polarimeter_counts": "timeseries.csv and run.h5 `/control` after the control columns, when "
                          "`control.polarimeter.model` is `counting` (docs/theory.md, \"Control\"), "
                          "`sextant.Run.control`",
    "beams": "summary.json `beams.NAME`, `sextant.Run.beams[NAME]`",
    "monitors": "run.h5 `/monitors/MONITOR` (per beam), `sextant.Run.monitors` and `Run.beam_monitors(NAME)`",
    "scan": "scan.csv (its first column named after the scanned key), `sextant.Scan` (the same names as "
            "attributes, `values` for the first)",
    "spin_optics": "`sextant optics --spin --json` (`spin.BEAM`, one object per stored beam), "
                   "`Ring.spin_optics()` (docs/theory.md, \"Spin on the closed orbit\")",
    "summary": "summary.json's scalars (their units in its `units` object; the optional ones only when they "
               "apply), the `sextant.Run` properties of the same names and `Run.summary`",
}
print("# Outputs\n")
print("Every column of every result table, as the program writes it: generated from the column")
print("lists the writers themselves iterate over (`src/sextant/run/result_tables.cpp`; the scan's")
print("in `src/sextant/app/runner.cpp`, the summary's in `src/sextant/app/summary_table.cpp`).\n")
for table, cols in sextant.TABLES.items():
    print(f"## {table}\n\n{where[table]}.\n")
    print("| column | unit | meaning |\n|---|---|---|")
    for name, unit, meaning in cols:
        print("| `%s` | %s | %s |" % (name, unit, meaning.replace("|", "\\|")))
    print()
PY

PYTHONPATH=$BUILD/python /usr/bin/python3 -m sphinx -W --keep-going -q -b html "$SRC" "$BUILD/docs/html"
/usr/bin/python3 tests/docs/check_site.py "$BUILD/docs/html" README.md
echo "documentation in $BUILD/docs/html/index.html"
