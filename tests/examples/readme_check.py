"""Shared by examples/*/check.py: assert the numbers an example's README prints against the
outputs its run.sh wrote, and close with a 'N passed, M failed' line.

Tolerances. The runs are deterministic: the same build gives the same bits, whatever
the thread, lane or rank count. What may differ between machines is the last bits of
the C library's transcendental functions (CPU-dispatched), which move results at the
1e-15 relative level; the loops and fits here amplify that by far less than the
printed precision. So each number is checked to half a unit in the last digit its
README prints (`digits`), the precision at which the README claims it: a change
beyond that is a change of physics or numerics that the README must explain. Where a
number is sensitive by its physics (a runaway loop), the check says why it is looser."""
import csv
import json
import math
import os
import sys

_results = []


def out_dir():
    if len(sys.argv) < 2:
        sys.exit("usage: check.py OUT_DIR (the folder run.sh wrote)")
    return sys.argv[1]


def summary(*parts):
    return json.load(open(os.path.join(out_dir(), *parts, "summary.json")))


def scan(*parts):
    """scan.json and scan.csv of a scan directory: (json, rows as dicts of floats)."""
    d = os.path.join(out_dir(), *parts)
    rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(os.path.join(d, "scan.csv")))]
    return json.load(open(os.path.join(d, "scan.json"))), rows


def timeseries(*parts):
    rows = list(csv.DictReader(open(os.path.join(out_dir(), *parts, "timeseries.csv"))))
    return {k: [float(r[k]) for r in rows] for k in rows[0]} if rows else {}


def printed(text):
    """The half-unit in the last digit of a number as printed ('-0.00164862' -> 5e-9)."""
    t = text.strip().lower().lstrip("+-")
    mant, _, exp = t.partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (-decimals) * 10.0 ** (int(exp) if exp else 0)


def check(name, value, readme, scale=1.0, tol=None, why=""):
    """value (in the output's unit) times `scale` equals the README's printed `readme`
    (a string, in the README's unit) to half its last digit, or to `tol` when given."""
    want = float(readme)
    t = printed(readme) if tol is None else tol
    got = value * scale
    ok = math.isfinite(got) and abs(got - want) <= t * (1 + 1e-12)
    _results.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {got:.8g} (README {readme}, tolerance {t:.2g}{'; ' + why if why else ''})")


def require(name, condition, detail=""):
    _results.append(bool(condition))
    print(f"{'ok  ' if condition else 'FAIL'} {name}{': ' + detail if detail else ''}")


def done():
    passed = sum(_results)
    failed = len(_results) - passed
    print(f"{passed} passed, {failed} failed")
    sys.exit(1 if failed or not _results else 0)
