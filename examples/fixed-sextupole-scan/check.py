"""The README's numbers of study 1 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, scan  # noqa: E402

j, rows = scan()
check("zero crossing (T/m^2)", j["zero_crossing"], "-0.00164862")
check("R^2 of the linear fit", j["fit"]["r2"], "1.000000")
check("slope d(rate)/dk_s (rad/s per T/m^2)", j["fit"]["slope"], "16.847")
check("points", len(rows), "7")
done()
