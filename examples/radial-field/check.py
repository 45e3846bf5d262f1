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
# The false EDM against the momentum spread and the RF voltage (k_s = 0, the loop off).
table = (  # sigma, volts, <delta^2>, tracked, predicted (tracked K), formula K, (cw + ccw)/2, predicted,
    # tracked/predicted - 1
    ("5e-05", "1890", "1.9211e-09", "2.3414e-10", "2.3531e-10", "1.8389e-10", "2.343e-11", "2.352e-11", "-0.0049"),
    ("0.0001", "1890", "7.6843e-09", "9.5328e-10", "9.4122e-10", "7.3555e-10", "9.378e-11", "9.410e-11", "+0.0128"),
    ("0.00015", "1890", "1.7290e-08", "2.1082e-09", "2.1178e-09", "1.6550e-09", "2.097e-10", "2.117e-10", "-0.0045"),
    ("0.0001", "945", "7.6843e-09", "9.3698e-10", "9.4255e-10", "7.3555e-10", "9.356e-11", "9.422e-11", "-0.0059"),
    ("0.0001", "3780", "7.6843e-09", "9.3859e-10", "9.4065e-10", "7.3555e-10", "9.392e-11", "9.407e-11", "-0.0022"),
)
points = m["spread"] + [m["voltage"][0], m["voltage"][2]]
for row, q in zip(table, points):
    name = f"sigma {row[0]}, {row[1]} V"
    require(f"{name}: the voltage", q["volts"] == float(row[1]))
    require(f"{name}: no particle lost", q["cw_lost"] + q["ccw_lost"] == 0)
    for key, v in zip(("cw_delta2", "edm_estimate", "predicted", "formula", "sum", "predicted_sum"), row[2:8]):
        check(f"{name}: {key}", q[key], v)
    check(f"{name}: tracked/predicted - 1", q["edm_estimate"] / q["predicted"] - 1, row[8])
    require(f"{name}: the spin optics flags the formula's vertical K",
            "vertical" in q["cw_formula_off"] and "vertical" in q["ccw_formula_off"])
s0, s1, s2 = (q["edm_estimate"] for q in m["spread"])
check("sigma halved: rate ratio", s0 / s1, "0.246")
check("sigma halved: 1/ratio", s1 / s0, "4.07")
check("sigma times 1.5: rate ratio", s2 / s1, "2.212")
check("<delta^2> ratios (the square's)", m["spread"][0]["cw_delta2"] / m["spread"][1]["cw_delta2"], "0.25000")
check("<delta^2> ratio at 1.5", m["spread"][2]["cw_delta2"] / m["spread"][1]["cw_delta2"], "2.2500")
v0, v1, v2 = (q["edm_estimate"] for q in m["voltage"])
check("945 V against 1890 V, percent", 100 * (v0 / v1 - 1), "-1.7")
check("3780 V against 1890 V, percent", 100 * (v2 / v1 - 1), "-1.5")
kt = [q["cw_k_tracked"] for q in m["voltage"]]
check("the tracked K's largest change over the voltages, percent", 100 * (max(kt) - min(kt)) / kt[1], "0.2")
for q, vs in zip(m["voltage"], (("0.1083", "-0.0832", "0.1349", "-0.1104"), ("0.1083", "-0.0832", "0.1347", "-0.1102"),
                                ("0.1083", "-0.0832", "0.1347", "-0.1102"))):
    for key, v in zip(("cw_k_formula", "ccw_k_formula", "cw_k_tracked", "ccw_k_tracked"), vs):
        check(f"{q['volts']:g} V: {key}", q[key], v)
every = m["spread"] + m["voltage"]
check("largest |tracked/predicted - 1|, percent", 100 * max(abs(q["edm_estimate"] / q["predicted"] - 1) for q in every), "1.3")
check("largest |even part tracked/predicted - 1|, percent",
      100 * max(abs(q["sum"] / q["predicted_sum"] - 1) for q in every), "1.0")
f = [q["formula"] / q["edm_estimate"] - 1 for q in every]
check("the formula's prediction low by at least, percent", -100 * max(f), "21")
check("the formula's prediction low by at most, percent", -100 * min(f), "23")
done()
