"""The README's tables of the geometric-phase study from the run.sh output: python3 check.py OUT"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

M = json.load(open(os.path.join(out_dir(), "metrics.json")))
SIGNAL = 1.150187e-9  # rad/s, d = 1e-29 e cm (docs/theory.md, "The vertical spin rate")
want = {
    "hybrid696": {
        "interleaved": ("5.0081e-07", "-4.0205e-07", "4.5143e-07", "4.9378e-08"),
        "offsets_only": ("0", "0", "0", "0"),
        "field_only": ("1.2016e-16", "2.0003e-16", "-3.9935e-17", "1.6010e-16"),
        "offsets_flipped": ("-5.0081e-07", "4.0206e-07", "-4.5143e-07", "-4.9374e-08"),
        "field_flipped": ("-5.0081e-07", "4.0205e-07", "-4.5143e-07", "-4.9378e-08"),
        "field_doubled": ("1.0016e-06", "-8.0411e-07", "9.0287e-07", "9.8756e-08"),
        "offsets_tenth": ("5.0081e-08", "-4.0206e-08", "4.5143e-08", "4.9376e-09"),
        "quads_reversed": ("4.0205e-07", "-5.0081e-07", "4.5143e-07", "-4.9378e-08"),
        "upstream_drifts": ("4.5421e-07", "-4.5487e-07", "4.5454e-07", "-3.3330e-10"),
        "same_gap": ("-1.9349e-12", "-1.8985e-12", "-1.8214e-14", "-1.9167e-12"),
    },
    "pedm800": {
        "interleaved": ("1.3682e-07", "-6.5201e-08", "1.0101e-07", "3.5811e-08"),
        "offsets_only": ("0", "0", "0", "0"),
        "field_only": ("2.6900e-16", "4.2773e-16", "-7.9368e-17", "3.4836e-16"),
        "offsets_flipped": ("-1.3682e-07", "6.5201e-08", "-1.0101e-07", "-3.5811e-08"),
        "field_flipped": ("-1.3682e-07", "6.5201e-08", "-1.0101e-07", "-3.5811e-08"),
        "field_doubled": ("2.7365e-07", "-1.3040e-07", "2.0203e-07", "7.1622e-08"),
        "offsets_tenth": ("1.3682e-08", "-6.5201e-09", "1.0101e-08", "3.5811e-09"),
        "quads_reversed": ("6.5201e-08", "-1.3682e-07", "1.0101e-07", "-3.5811e-08"),
        "upstream_drifts": ("1.1140e-07", "-1.1170e-07", "1.1155e-07", "-1.4952e-10"),
        "same_gap": ("-1.1122e-13", "-7.7746e-14", "-1.6735e-14", "-9.4480e-14"),
    },
}
# The estimate on each beam's closed orbit (cw, ccw) and its a2 terms (DEF1, the quadrupole).
estimate = {
    "hybrid696": {"interleaved": ("5.0040e-07", "-4.0164e-07"), "upstream_drifts": ("4.5378e-07", "-4.5445e-07"),
                  "same_gap": ("-1.9347e-12", "-1.8989e-12")},
    "pedm800": {"interleaved": ("1.3675e-07", "-6.5152e-08"), "upstream_drifts": ("1.1130e-07", "-1.1160e-07"),
                "same_gap": ("-1.1116e-13", "-7.7850e-14")},
}
terms = {"hybrid696": (("4.0648e-07", "4.1758e-08"), ("4.0707e-07", "-4.7296e-08")),
         "pedm800": (("2.2057e-07", "5.0444e-08"), ("2.2116e-07", "-9.2039e-08"))}
first = {"hybrid696": ("8.0128", "4.0083e-07", "4.3313e-06", "4.4748e-07"),
         "pedm800": ("4.3910", "2.1966e-07", "2.2503e-06", "1.1084e-07")}
for ring, rows in want.items():
    m = M[ring]
    for r, row in rows.items():
        for k, v in zip(("cw", "ccw", "edm_estimate", "sum"), row):
            check(f"{ring} {r}: {k}", m[r][k], v)
        require(f"{ring} {r}: no particle lost", m[r]["lost"] == 0)
    i = m["interleaved"]
    require(f"{ring} interleaved: opposite signs in the two beams (EDM-like)", i["cw"] > 0 > i["ccw"])
    check(f"{ring} four-way combination", m["four_way"], want[ring]["interleaved"][2])
    check(f"{ring} field doubled / single", m["field_doubled"]["cw"] / i["cw"], "2.000")
    for b in ("cw", "ccw"):
        check(f"{ring} {b}: offsets a tenth / single", m["offsets_tenth"][b] / i[b], "0.1000")
    u = m["upstream_drifts"]
    check(f"{ring} upstream drifts: the beams' rates differ by, percent",
          100 * abs(abs(u["cw"]) - abs(u["ccw"])) / u["edm_estimate"], {"hybrid696": "0.15", "pedm800": "0.27"}[ring])
    check(f"{ring} upstream drifts: even over odd part, percent", 100 * u["sum"] / u["edm_estimate"],
          {"hybrid696": "-0.07", "pedm800": "-0.13"}[ring])
    check(f"{ring}: the closed orbit's largest offset, um",
          1e6 * max(m["estimate"]["interleaved"][b]["x_co_max"] for b in ("cw", "ccw")),
          {"hybrid696": "5.2", "pedm800": "1.2"}[ring])
    require(f"{ring}: odd in the offsets and in the field",
            all(abs(m[r]["edm_estimate"] + i["edm_estimate"]) < 1e-4 * i["edm_estimate"]
                for r in ("offsets_flipped", "field_flipped")))
    require(f"{ring}: quadrupoles reversed exchange the beams' rates",
            abs(m["quads_reversed"]["cw"] + i["ccw"]) < 1e-4 * abs(i["ccw"])
            and abs(m["quads_reversed"]["ccw"] + i["cw"]) < 1e-4 * i["cw"])
    for case, (cw, ccw) in estimate[ring].items():
        e = m["estimate"][case]
        check(f"{ring} {case}: estimate cw", e["cw"]["rate"], cw)
        check(f"{ring} {case}: estimate ccw", e["ccw"]["rate"], ccw)
    for b, (t_def, t_quad) in zip(("cw", "ccw"), terms[ring]):
        t = m["estimate"]["interleaved"][b]["terms"]
        quad = [v for n, v in t.items() if n.startswith("Q")]
        check(f"{ring} interleaved {b}: a2 from DEF1", t["DEF1"], t_def)
        require(f"{ring} interleaved {b}: one quadrupole between the fields", len(quad) == 1)
        check(f"{ring} interleaved {b}: a2 from the quadrupole", quad[0], t_quad)
    e = m["estimate"]["interleaved"]
    got = (e["E0"] * 1e-6, e["alpha"], e["cw"]["beta_s"], e["first_order"])
    for k, g, v in zip(("E0 (MV/m)", "alpha (rad)", "beta (rad)", "alpha beta f_rev (rad/s)"), got, first[ring]):
        check(f"{ring} first order: {k}", g, v)
h, p = M["hybrid696"], M["pedm800"]
dev = {(ring, case, b): 100 * abs(M[ring]["estimate"][case][b]["rate"] / M[ring][case][b] - 1)
       for ring in want for case in estimate[ring] for b in ("cw", "ccw")}
check("largest deviation of the estimate from tracking, interleaved and upstream drifts, percent",
      max(v for k, v in dev.items() if k[1] != "same_gap"), "0.10")
check("largest deviation of the estimate from tracking, same gap, percent",
      max(v for k, v in dev.items() if k[1] == "same_gap"), "0.13")
for k, v in dev.items():
    if k[1] == "upstream_drifts":
        check(f"{k[0]} upstream drifts {k[2]}: the estimate below tracking by, percent", v, "0.09")
require("the estimates of the interleaved and upstream-drift cases below the tracked rates in size",
        all(abs(M[r]["estimate"][c][b]["rate"]) < abs(M[r][c][b]) for r, c, b in dev if c != "same_gap"))
check("hybrid696 (cw - ccw)/2 over the 1e-29 e cm signal", h["interleaved"]["edm_estimate"] / SIGNAL, "392")
check("pedm800 (cw - ccw)/2 over the 1e-29 e cm signal", p["interleaved"]["edm_estimate"] / SIGNAL, "87.8")
check("hybrid696 first order below the tracked (cw - ccw)/2, percent",
      100 * (1 - h["estimate"]["interleaved"]["first_order"] / h["interleaved"]["edm_estimate"]), "0.9")
check("pedm800 first order above the tracked (cw - ccw)/2, percent",
      100 * (p["estimate"]["interleaved"]["first_order"] / p["interleaved"]["edm_estimate"] - 1), "9.7")
check("hybrid696 same gap over interleaved", h["same_gap"]["cw"] / h["interleaved"]["cw"], "-4e-6")
check("hybrid696 even part over odd part, percent", 100 * h["interleaved"]["sum"] / h["interleaved"]["edm_estimate"], "11")
check("pedm800 even part over odd part, percent", 100 * p["interleaved"]["sum"] / p["interleaved"]["edm_estimate"], "35")
done()
