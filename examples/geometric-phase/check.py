"""The README's table of the geometric-phase study from the run.sh output: python3 check.py OUT"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
want = {
    "interleaved": ("5.0081e-07", "-4.0205e-07", "4.5143e-07", "4.9378e-08"),
    "offsets_only": ("0", "0", "0", "0"),
    "field_only": ("1.2016e-16", "2.0003e-16", "-3.9935e-17", "1.6010e-16"),
    "offsets_flipped": ("-5.0081e-07", "4.0206e-07", "-4.5143e-07", "-4.9374e-08"),
    "field_flipped": ("-5.0081e-07", "4.0205e-07", "-4.5143e-07", "-4.9378e-08"),
    "field_doubled": ("1.0016e-06", "-8.0411e-07", "9.0287e-07", "9.8756e-08"),
    "quads_reversed": ("4.0205e-07", "-5.0081e-07", "4.5143e-07", "-4.9378e-08"),
    "same_gap": ("-1.9349e-12", "-1.8985e-12", "-1.8214e-14", "-1.9167e-12"),
}
for r, row in want.items():
    for k, v in zip(("cw", "ccw", "edm_estimate", "sum"), row):
        check(f"{r}: {k}", m[r][k], v)
    require(f"{r}: no particle lost", m[r]["lost"] == 0)
i = m["interleaved"]
require("interleaved: opposite signs in the two beams (EDM-like)", i["cw"] > 0 > i["ccw"])
check("four-way combination", m["four_way"], "4.5143e-07")
check("(cw - ccw)/2 over the 1e-29 e cm signal", i["edm_estimate"] / 1.150187e-9, "392")
check("field doubled / single", m["field_doubled"]["cw"] / i["cw"], "2.000")
require("odd in the offsets and in the field",
        all(abs(m[r]["edm_estimate"] + i["edm_estimate"]) < 1e-4 * i["edm_estimate"]
            for r in ("offsets_flipped", "field_flipped")))
require("quadrupoles reversed exchange the beams' rates",
        abs(m["quads_reversed"]["cw"] + i["ccw"]) < 1e-4 * abs(i["ccw"])
        and abs(m["quads_reversed"]["ccw"] + i["cw"]) < 1e-4 * i["cw"])
e = m["estimate"]
check("E0 (MV/m)", e["E0"] * 1e-6, "8.013")
check("alpha (rad)", e["alpha"], "4.008e-7")
check("beta (rad)", e["beta_s"], "4.331e-6")
check("spin-only estimate (rad/s)", e["rate"], "4.475e-7")
check("estimate below the tracked (cw - ccw)/2, percent", 100 * (1 - e["rate"] / i["edm_estimate"]), "0.9")
check("same gap over interleaved", m["same_gap"]["cw"] / i["cw"], "-4e-6")
check("even part over odd part, percent", 100 * i["sum"] / i["edm_estimate"], "11")
done()
