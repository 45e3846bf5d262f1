"""The README's table of the 1 s storage example from the run.sh output: python3 check.py OUT

On a run of the first 0.2 s only (run.sh OUT 0.2, what ctest runs) it asserts the rows that
those 0.2 s fix: the update counts and k_s at 0.15 s and 0.2 s."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, summary, timeseries  # noqa: E402

if summary("slow_loop")["duration"] < 0.5:
    for name, (updates, ks) in {"slow_loop": ("4", "-0.00167475"), "paper_loop": ("1982", "-0.00163203")}.items():
        check(f"{name}, first 0.2 s: updates", len(timeseries(name)["time"]), updates)
        check(f"{name}: k_s at 0.2 s (T/m^2)", timeseries(name)["ks_applied"][-1], ks)
    check("slow loop: k_s after 3 updates (T/m^2)", timeseries("slow_loop")["ks_applied"][2], "-0.00166")
    done()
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
for name, ks in {"slow_loop": "-0.00167475", "paper_loop": "-0.00163203"}.items():
    ts = timeseries(name)
    check(f"{name}: k_s at 0.2 s (T/m^2)", [k for t, k in zip(ts["time"], ts["ks_applied"]) if t < 0.2][-1], ks)
ts = timeseries("slow_loop")
check("slow loop: k_s after 3 updates (T/m^2)", ts["ks_applied"][2], "-0.00166")
done()
