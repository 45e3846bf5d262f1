"""The README's numbers of study 5 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, scan, summary, timeseries  # noqa: E402

h = summary("headline")
check("final k_s (T/m^2)", h["final_sextupole_strength"], "-0.00157746")
check("d<s_x>/dt over 10-20 ms (rad/s)", h["sx_drift"], "-8.3e-4")
check("beam rate mean (mrad/s)", h["spin_rate_mean"], "-0.72", 1e3)
check("beam rate rms (mrad/s)", h["spin_rate_rms"], "1.01", 1e3)
check("spin coherence time (s)", h["spin_coherence_time"], "990")
ts = timeseries("headline")
i = min(range(len(ts["time"])), key=lambda j: ts["ks_applied"][j])
check("first swing: k_s minimum (T/m^2)", ts["ks_applied"][i], "-0.0028")
check("first swing: at (ms)", ts["time"][i], "1.4", 1e3)
for name, table in (("tuned", (("0.32", "1.04"), ("-0.72", "1.01"), ("1.65", "2.37"))),
                    ("fixed", (("-1.93", "2.24"), ("-0.00004", "0.115"), ("5.14", "5.97")))):
    _, rows = scan(name)
    for row, (mean, rms), g in zip(rows, table, ("0.04", "0.05", "0.06")):
        check(f"{name}, |k_q| = {g}: mean (mrad/s)", row["spin_rate_mean"], mean, 1e3)
        check(f"{name}, |k_q| = {g}: rms (mrad/s)", row["spin_rate_rms"], rms, 1e3)
done()
