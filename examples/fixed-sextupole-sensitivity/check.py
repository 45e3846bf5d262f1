"""The README's table of study 3 from the run.sh output: python3 check.py OUT
(rate changes from the optimum at delta = 0, 1e-4, 2e-4, from each run's quadratic fit,
as table.py computes them)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, summary  # noqa: E402


def at(c, d):
    return c["c0"] + c["slope"] * d + c["curvature"] * d * d


base = summary("optimum")["rate_vs_delta"]
rows = {"ks_plus_1pct": ("-0.000", "-0.360", "-1.436"),
        "kq_minus_0p1pct": ("-0.000", "-0.018", "-0.075"),
        "qx_minus_0p1pct": ("-0.001", "-0.445", "-1.551"),
        "rf_plus_1ppb": ("+5.842", "+5.842", "+5.843")}
for name, readme in rows.items():
    c = summary(name)["rate_vs_delta"]
    for d, want in zip((0.0, 1e-4, 2e-4), readme):
        check(f"{name} at delta = {d:g} (mrad/s)", at(c, d) - at(base, d), want, 1e3)
done()
