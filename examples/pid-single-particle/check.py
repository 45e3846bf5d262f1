"""The README's numbers of study 4 from the run.sh output: python3 check.py OUT"""
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, require, scan, summary, timeseries  # noqa: E402


def last_50ms(ts):
    t_end = ts["time"][-1]
    return [k for t, k in zip(ts["time"], ts["ks_applied"]) if t > t_end - 0.05]


paper = timeseries("paper")
k = last_50ms(paper)
check("paper gains: k_s mean over the last 50 ms (T/m^2)", statistics.fmean(k), "-0.0029")
check("paper gains: k_s rms over the last 50 ms (T/m^2)", statistics.pstdev(k), "0.018")
require("paper gains: the particle is not lost (with the +-0.1 limit)", summary("paper")["lost"] == 0)
check("paper gains: k_s at the limit in the first 20 ms (T/m^2)",
      max(abs(x) for t, x in zip(paper["time"], paper["ks_applied"]) if t < 0.02), "0.1")
sw = timeseries("synchrotron_window")
for n, want in zip(range(3), ("-0.00050", "-0.00179", "-0.00158")):
    check(f"synchrotron window: k_s after update {n + 1} (T/m^2)", sw["ks_applied"][n], want)
k = last_50ms(sw)
check("synchrotron window: k_s mean over the last 50 ms (T/m^2)", statistics.fmean(k), "-0.001636")
check("synchrotron window: k_s rms over the last 50 ms (T/m^2)", statistics.pstdev(k), "0.000028")
j, _ = scan("fixed")
check("fixed-sextupole optimum of this particle (T/m^2)", j["zero_crossing"], "-0.00164978")
check("difference of the loop from the optimum (%)", 100 * (statistics.fmean(k) / j["zero_crossing"] - 1), "-0.9",
      tol=0.05, why="README: 0.9 % (magnitude), as printed")
done()
