"""The README's table of the radial-field study from the run.sh output: python3 check.py OUT
(and the criterion: the tracked separation within 1 % of linear closed-orbit theory)."""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
rows = {
    1e-12: ("4.76076e-08", "4.76076e-08", "-1.4540e-12", "1.4328e-12", "-1.4434e-12", "-1.061e-14"),
    1e-11: ("4.76076e-07", "4.76076e-07", "-1.4540e-11", "1.4328e-11", "-1.4434e-11", "-1.061e-13"),
    1e-10: ("4.76076e-06", "4.76076e-06", "-1.4540e-10", "1.4328e-10", "-1.4434e-10", "-1.061e-12"),
    1e-9: ("4.76076e-05", "4.76076e-05", "-1.4539e-09", "1.4327e-09", "-1.4433e-09", "-1.061e-11"),
}
for p in m["points"]:
    if p["b_r"] == 0:
        require("B_r = 0: no separation, no vertical rate",
                p["separation"] == 0 and p["cw"] == 0 and p["ccw"] == 0)
        continue
    sep, th, cw, ccw, est, s = rows[p["b_r"]]
    name = f"B_r = {p['b_r']:g} T"
    check(f"{name}: separation (m)", p["separation"], sep)
    check(f"{name}: theory (m)", p["separation_theory"], th)
    rel = abs(p["separation"] / p["separation_theory"] - 1)
    require(f"{name}: separation within 1 % of linear theory", rel < 1e-2, f"{rel:.2g}")
    check(f"{name}: tracked/theory - 1", p["separation"] / p["separation_theory"] - 1, "3.1e-07", tol=0.5e-7)
    check(f"{name}: cw rate", p["cw"], cw)
    check(f"{name}: ccw rate", p["ccw"], ccw)
    check(f"{name}: (cw - ccw)/2", p["edm_estimate"], est)
    check(f"{name}: (cw + ccw)/2", p["sum"], s)
p = m["points"][-1]
check("1 nT: cw orbit (um)", p["y_cw"], "24.153", 1e6)
check("1 nT: ccw orbit (um)", p["y_ccw"], "-23.455", 1e6)
check("uncompensated rate per nT (rad/s)", p["naive"], "0.24848")
check("one particle, cw (rad/s)", m["one_particle"]["cw"], "2.02e-15")
check("one particle, ccw (rad/s)", m["one_particle"]["ccw"], "-1.71e-15")
check("false EDM at 1 nT in units of 1e-29 e cm", p["edm_estimate"] / -1.150187e-9, "1.25")
check("(cw + ccw)/(cw - ccw) at 1 nT", p["sum"] / p["edm_estimate"], "0.007", tol=0.0005)
check("rate per separation (rad/s per m)", p["edm_estimate"] / p["separation"], "-3.0e-05")
check("40 ms run at 1 nT: (cw - ccw)/2", m["long_edm_estimate"], "-1.395e-09")
check("40 ms against 20 ms - 1", m["long_edm_estimate"] / p["edm_estimate"] - 1, "-0.03", tol=0.005)
done()
