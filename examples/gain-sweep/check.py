"""The README's table of the gain sweep from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, require, scan  # noqa: E402

_, rows = scan()
table = (("10", "-0.00159", "4.85", "5.67"), ("30", "-0.00174", "-3.07", "3.62"), ("100", "-0.00171", "-0.14", "0.59"),
         ("300", "-0.00158", "-0.72", "1.01"), ("1000", "-0.00285", "0.63", "0.94"))
for row, (k, ks, mean, rms) in zip(rows, table):
    check(f"K_P = K_D = {k}: final k_s (T/m^2)", row["final_sextupole_strength"], ks)
    check(f"K_P = K_D = {k}: mean (mrad/s)", row["spin_rate_mean"], mean, 1e3)
    check(f"K_P = K_D = {k}: rms (mrad/s)", row["spin_rate_rms"], rms, 1e3)
    require(f"K_P = K_D = {k}: no particle lost", row["lost"] == 0)
# 3000 runs away: its numbers are those of a divergence, which amplifies every
# difference (round-off included) exponentially; the README's claim is the runaway
# itself: k_s beyond 0.1 T/m^2 and particles lost. The printed values are checked to 10 %.
u = rows[5]
require("K_P = K_D = 3000: unstable (|k_s| > 0.1 T/m^2)", abs(u["final_sextupole_strength"]) > 0.1,
        f"{u['final_sextupole_strength']:.3g}")
check("K_P = K_D = 3000: final k_s (T/m^2)", u["final_sextupole_strength"], "-0.402", tol=0.04)
check("K_P = K_D = 3000: particles lost", u["lost"], "35", tol=3.5)
done()
