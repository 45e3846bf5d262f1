"""The README's table of the radial-field study from the run.sh output: python3 check.py OUT
(and the criterion: the tracked separation within 1 % of linear closed-orbit theory)."""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
rows = {
    1e-12: ("4.76076e-08", "4.76076e-08", "-1.4246e-12", "1.4035e-12", "-1.4141e-12", "-1.056e-14"),
    1e-11: ("4.76076e-07", "4.76076e-07", "-1.4246e-11", "1.4035e-11", "-1.4141e-11", "-1.056e-13"),
    1e-10: ("4.76076e-06", "4.76076e-06", "-1.4246e-10", "1.4035e-10", "-1.4141e-10", "-1.056e-12"),
    1e-9: ("4.76076e-05", "4.76076e-05", "-1.4246e-09", "1.4034e-09", "-1.4140e-09", "-1.056e-11"),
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
check("one particle, cw (rad/s)", m["one_particle"]["cw"], "1.92e-15")
check("one particle, ccw (rad/s)", m["one_particle"]["ccw"], "-1.61e-15")
check("false EDM at 1 nT in units of 1e-29 e cm", p["edm_estimate"] / -1.150187e-9, "1.23")
check("(cw + ccw)/(cw - ccw) at 1 nT, percent", 100 * p["sum"] / p["edm_estimate"], "0.75")
check("rate per separation (rad/s per m)", p["edm_estimate"] / p["separation"], "-3.0e-05")
check("40 ms run at 1 nT: (cw - ccw)/2", m["long_edm_estimate"], "-1.395e-09")
check("40 ms against 20 ms - 1, percent", 100 * (m["long_edm_estimate"] / p["edm_estimate"] - 1), "-1.3")
k = m["ks_scan"]
for x, v in zip(k["ks"], ("-2.8311e-09", "-1.5707e-09", "-1.0662e-09", "-3.0922e-10", "9.5328e-10", "2.2168e-09")):
    check(f"k_s = {x:g}: (cw - ccw)/2", k["edm_estimate"][k["ks"].index(x)], v)
check("line at k_s = 0", k["at_zero"], "9.537e-10")
check("line's slope (rad/s per T/m^2)", k["slope"], "1.2620e-6")
check("line's R^2", k["r2"], "0.9999997")
check("line's largest residual", k["max_residual"], "1.3e-12")
check("largest residual over the range", k["max_residual"] / (max(k["edm_estimate"]) - min(k["edm_estimate"])), "3e-4")
check("zero crossing (T/m^2)", k["zero_crossing"], "-7.56e-4")
check("the loop's final k_s (T/m^2)", m["loop_ks"], "-1.79e-3")
check("the line at the loop's k_s", k["at_zero"] + k["slope"] * m["loop_ks"], "-1.31e-9")
check("1 nT, the PID beam", p["edm_estimate"], "-1.414e-9")
require("the false EDM changes sign between k_s = -1e-3 and 0", k["edm_estimate"][3] < 0 < k["edm_estimate"][4])
done()
