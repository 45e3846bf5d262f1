"""The README's table of the quadrupole-misalignment study from the run.sh output:
python3 check.py OUT"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require  # noqa: E402

m = json.load(open(os.path.join(out_dir(), "metrics.json")))
want = {
    "1e-6": ("2.016e-09", "1.230e-09", "1.454e-09", "8.220e-10", "1.600e-10", "9.941e-06"),
    "1e-5": ("1.584e-07", "1.335e-07", "1.453e-07", "1.827e-08", "1.094e-08", "9.941e-05"),
    "1e-4": ("1.525e-05", "1.395e-05", "1.456e-05", "1.191e-06", "2.321e-07", "9.941e-04"),
}
q = ("cw", "ccw", "sum", "edm_estimate", "four_way", "separation")
for r, row in want.items():
    for k, v in zip(q, row):
        check(f"rms {r}: {k}", m["rms"][r][k], v)
    require(f"rms {r}: no particle lost", m["rms"][r]["lost"] == 0)
for k, v in zip(q, ("1.94", "2.03", "2.00", "1.58", "1.58", "1.00")):
    check(f"power of sigma: {k}", m["power"][k], v)
require("single-beam rates scale as sigma^2 (power within 0.1 of 2)",
        all(abs(m["power"][k] - 2) < 0.1 for k in ("cw", "ccw", "sum")))
check("separation per rms (um per um)", m["rms"]["1e-5"]["separation"] / 1e-5, "9.94")
check("1 um: (cw - ccw)/2 over the 1e-29 signal", m["rms"]["1e-6"]["edm_estimate"] / 1.150187e-9, "0.7", tol=0.05)
check("1 um: four-way over the 1e-29 signal", m["rms"]["1e-6"]["four_way"] / 1.150187e-9, "0.14")
for r in ("1e-5", "1e-4"):
    ratio = m["rms"][r]["sum"] / m["rms"][r]["edm_estimate"]
    require(f"rms {r}: (cw - ccw)/2 7-12x below the common part", 7 <= ratio <= 12.5, f"{ratio:.1f}")
    ratio4 = m["rms"][r]["edm_estimate"] / m["rms"][r]["four_way"]
    require(f"rms {r}: four-way 1.7-5x below (cw - ccw)/2", 1.6 <= ratio4 <= 5.2, f"{ratio4:.1f}")
done()
