"""The README's table of the geometric-phase study from the run.sh output: python3 check.py OUT"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
want = {
    "offsets_only": ("0", "0", "0", "0"),
    "field_only": ("-1.6150e-16", "-1.3669e-16", "-1.241e-17", "-1.4909e-16"),
    "both": ("-1.9349e-12", "-1.8985e-12", "-1.822e-14", "-1.9167e-12"),
    "field_doubled": ("-3.8698e-12", "-3.7970e-12", "-3.638e-14", "-3.8334e-12"),
    "offsets_flipped": ("-1.9349e-12", "-1.8985e-12", "-1.820e-14", "-1.9167e-12"),
    "pid_beam": ("9.8265e-09", "2.7642e-08", "-8.908e-09", "1.8734e-08"),
    "pid_beam_field_only": ("9.7814e-09", "2.7645e-08", "-8.932e-09", "1.8713e-08"),
}
for r, row in want.items():
    for k, v in zip(("cw", "ccw", "edm_estimate", "sum"), row):
        check(f"{r}: {k}", m[r][k], v)
    require(f"{r}: no particle lost", m[r]["lost"] == 0)
check("field doubled / single", m["field_doubled"]["cw"] / m["both"]["cw"], "2.000")
check("(cw - ccw)/2 over (cw + ccw)/2, percent", 100 * m["both"]["edm_estimate"] / m["both"]["sum"], "0.95")
check("beam: with the offsets / field alone - 1, percent",
      100 * abs(m["pid_beam"]["sum"] / m["pid_beam_field_only"]["sum"] - 1), "0.1", tol=0.05)
check("beam: (cw - ccw)/2 over the 1e-29 signal", abs(m["pid_beam"]["edm_estimate"]) / 1.150187e-9, "8", tol=0.5)
done()
