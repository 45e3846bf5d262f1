"""The README's table of study 6 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, scan  # noqa: E402

_, pid = scan("pid")
_, none = scan("no_sextupoles")
table = (("2 mm", "-0.54", "1.14", "29.0", "32.8", "29"), ("5 mm", "0.70", "5.08", "33.6", "35.5", "7.0"),
         ("1 cm", "-0.11", "15.2", "48.4", "47.3", "3.1"))
for p, n, (r, pm, prms, nm, nrms, ratio) in zip(pid, none, table):
    check(f"{r}: PID mean (mrad/s)", p["spin_rate_mean"], pm, 1e3)
    check(f"{r}: PID rms (mrad/s)", p["spin_rate_rms"], prms, 1e3)
    check(f"{r}: no sextupoles mean (mrad/s)", n["spin_rate_mean"], nm, 1e3)
    check(f"{r}: no sextupoles rms (mrad/s)", n["spin_rate_rms"], nrms, 1e3)
    check(f"{r}: rms ratio", n["spin_rate_rms"] / p["spin_rate_rms"], ratio)
done()
