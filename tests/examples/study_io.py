"""Shared by examples/*/study.py: write a study's table.md and metrics.json into OUT, print
the table, and draw its figure (exit 2 when matplotlib or h5py is missing: the table
stands, the figure is said to be absent)."""
import json
import os
import sys


def write_study(out, metrics, text, draw, png):
    """draw(path) makes the figure at path; png is its file name in OUT."""
    open(os.path.join(out, "table.md"), "w").write(text)
    json.dump(metrics, open(os.path.join(out, "metrics.json"), "w"), indent=1)
    print(text)
    try:
        draw(os.path.join(out, png))
    except ImportError as e:
        print(f"{png} not drawn: {e}", file=sys.stderr)
        sys.exit(2)
