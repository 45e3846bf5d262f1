"""The README's numbers of study 2 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, scan, summary  # noqa: E402

_, rows = scan()
none, best = rows
check("k_s = 0: curvature (rad/s)", none["curvature"], "3.59e6")
check("k_s = 0: mean (mrad/s)", none["spin_rate_mean"], "27.77", 1e3)
check("k_s = 0: rms (mrad/s)", none["spin_rate_rms"], "32.31", 1e3)
check("k_s = 0: SCT (s)", none["spin_coherence_time"], "31")
check("optimum: rms (mrad/s)", best["spin_rate_rms"], "0.115", 1e3)
check("optimum: mean (mrad/s)", best["spin_rate_mean"], "-4.4e-5", 1e3)
check("optimum: slope (rad/s per unit delta)", best["slope"], "0.89")
check("optimum: curvature (rad/s)", best["curvature"], "-676")
check("optimum: SCT (s)", best["spin_coherence_time"], "8700", tol=50)  # printed to 2 significant digits
f0 = summary("points", "000")["rate_vs_delta"]
check("k_s = 0: R^2 of rate = c2 delta^2 fit", f0["r2"], "0.99999")
done()
