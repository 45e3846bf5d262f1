"""The README's numbers of the two-beam EDM study from the run.sh output: python3 check.py OUT
(and the criterion: each beam's rate within 1e-3 of the analytic estimate)."""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
a = m["analytic"]
check("analytic (rad/s)", a, "-1.15019e-09")
for r, sct, ks in (("edm", ("987", "884"), "-0.001577"), ("no_edm", ("987", "884"), "-0.001577"),
                   ("edm_reversed", ("896", "1002"), "0.001579")):
    x = m[r]
    want = 0.0 if r == "no_edm" else 1.0
    check(f"{r}: cw (rad/s)", x["cw"], "-1.15014e-09" if want else "0")
    check(f"{r}: ccw (rad/s)", x["ccw"], "1.15014e-09" if want else "0")
    check(f"{r}: (cw - ccw)/2 (rad/s)", x["edm_estimate"], "-1.15014e-09" if want else "0")
    check(f"{r}: SCT cw (s)", x["sct_cw"], sct[0])
    check(f"{r}: SCT ccw (s)", x["sct_ccw"], sct[1])
    check(f"{r}: final k_s", x["ks"], ks)
    check(f"{r}: <s_y> cw at 20 ms", x["sy_end_cw"], "-2.300e-11" if want else "0")
    check(f"{r}: <s_y> ccw at 20 ms", x["sy_end_ccw"], "2.300e-11" if want else "0")
    if want:
        for b in ("cw", "ccw"):
            rel = abs(abs(x[b] / a) - 1)
            require(f"{r}: {b} within 1e-3 of the analytic estimate", rel < 1e-3, f"{rel:.2g}")
            check(f"{r}: {b} below the analytic estimate, relative", 1 - abs(x[b] / a), "3.9e-5")
        require(f"{r}: (cw + ccw)/2 below 1e-6 of the rate", abs(x["cw"] + x["ccw"]) / 2 < 1e-6 * abs(a))
    else:
        require("no EDM: every vertical rate below 1e-13 rad/s", abs(x["cw"]) < 1e-13 and abs(x["ccw"]) < 1e-13)
check("four-way combination (rad/s)", m["four_way"], "-1.15014e-09")
require("no particle lost", all(m[r]["lost"] == 0 for r in ("edm", "no_edm", "edm_reversed")))
done()
