"""The README's table of the 1 s storage example from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, summary, timeseries  # noqa: E402

for name, (updates, ks, drift, mean, rms, sct) in {
        "slow_loop": ("20", "-0.00174229", "3.5e-4", "0.35", "0.40", "2500"),
        "paper_loop": ("9913", "-0.00165347", "5.0e-7", "1.6e-4", "8.9e-3", "1.1e5")}.items():
    s = summary(name)
    check(f"{name}: updates", len(timeseries(name)["time"]), updates)
    check(f"{name}: final k_s (T/m^2)", s["final_sextupole_strength"], ks)
    check(f"{name}: d<s_x>/dt over 0.5-1 s (rad/s)", s["sx_drift"], drift)
    check(f"{name}: rate mean (mrad/s)", s["spin_rate_mean"], mean, 1e3)
    check(f"{name}: rate rms (mrad/s)", s["spin_rate_rms"], rms, 1e3)
    check(f"{name}: spin coherence time (s)", s["spin_coherence_time"], sct, tol=50 if name == "slow_loop" else 5e3,
          why="printed to 2 significant digits")
ts = timeseries("slow_loop")
check("slow loop: k_s after 3 updates (T/m^2)", ts["ks_applied"][2], "-0.00166")
done()
