"""The README's table of the quadrupole-misalignment study from the run.sh output:
python3 check.py OUT"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
want = {
    "1e-6": ("1.962e-09", "1.294e-09", "1.460e-09", "7.941e-10", "9.145e-11", "9.941e-06"),
    "1e-5": ("1.540e-07", "1.362e-07", "1.444e-07", "1.651e-08", "1.707e-09", "9.941e-05"),
    "1e-4": ("1.557e-05", "1.340e-05", "1.438e-05", "2.042e-06", "1.010e-06", "9.941e-04"),
}
q = ("cw", "ccw", "sum", "edm_estimate", "four_way", "separation")
for r, row in want.items():
    for k, v in zip(q, row):
        check(f"rms {r}: {k}", m["rms"][r][k], v)
    require(f"rms {r}: no particle lost", m["rms"][r]["lost"] == 0)
for k, v in zip(q, ("1.95", "2.01", "2.00", "1.71", "2.02", "1.00")):
    check(f"power of sigma: {k}", m["power"][k], v)
require("single-beam rates scale as sigma^2 (power within 0.1 of 2)",
        all(abs(m["power"][k] - 2) < 0.1 for k in ("cw", "ccw", "sum")))
check("separation per rms (um per um)", m["rms"]["1e-5"]["separation"] / 1e-5, "9.94")
check("1 um: (cw - ccw)/2 over the 1e-29 signal", m["rms"]["1e-6"]["edm_estimate"] / 1.150187e-9, "0.69")
check("1 um: four-way over the 1e-29 signal", m["rms"]["1e-6"]["four_way"] / 1.150187e-9, "0.08")
for r in ("1e-5", "1e-4"):
    ratio = m["rms"][r]["sum"] / m["rms"][r]["edm_estimate"]
    require(f"rms {r}: (cw - ccw)/2 7-9x below the common part", 7 <= ratio <= 9, f"{ratio:.1f}")
for r, v in (("1e-4", "2.0"), ("1e-5", "9.7"), ("1e-6", "8.7")):
    check(f"rms {r}: four-way below (cw - ccw)/2", m["rms"][r]["edm_estimate"] / m["rms"][r]["four_way"], v)
done()
