"""The README's table of study 7 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, scan  # noqa: E402

_, pid = scan("pid")
_, none = scan("no_sextupoles")
table = (("0", "-0.72", "1.01", "27.8", "32.3"), ("1 ppb", "-0.93", "7.90", "33.6", "32.3"),
         ("10 ppb", "-2.81", "71.2", "86.2", "32.3"))
for p, n, (off, pm, prms, nm, nrms) in zip(pid, none, table):
    check(f"{off}: PID mean (mrad/s)", p["spin_rate_mean"], pm, 1e3)
    check(f"{off}: PID rms (mrad/s)", p["spin_rate_rms"], prms, 1e3)
    check(f"{off}: no sextupoles mean (mrad/s)", n["spin_rate_mean"], nm, 1e3)
    check(f"{off}: no sextupoles rms (mrad/s)", n["spin_rate_rms"], nrms, 1e3)
done()
