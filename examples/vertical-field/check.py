"""The README's table of study 8 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, scan, summary  # noqa: E402

_, rows = scan("constant")
for row, (b, mean, rms) in zip(rows, (("0", "-0.72", "1.01"), ("1 pT", "-0.72", "0.70"), ("10 pT", "-0.69", "3.38"),
                                      ("100 pT", "-0.37", "40.9"))):
    check(f"B_V = {b}: mean (mrad/s)", row["spin_rate_mean"], mean, 1e3)
    check(f"B_V = {b}: rms (mrad/s)", row["spin_rate_rms"], rms, 1e3)
r = summary("random_0_20pT")
check("random 0-20 pT: mean (mrad/s)", r["spin_rate_mean"], "-0.77", 1e3)
check("random 0-20 pT: rms (mrad/s)", r["spin_rate_rms"], "3.33", 1e3)
check("random 0-20 pT: final k_s (T/m^2)", r["final_sextupole_strength"], "-0.001375")
done()
