"""The README's numbers of the outside-loop example from the run.sh output, and the claim
that the loop run from outside over Tango is the built-in loop to the bit:
python3 check.py OUT"""
import csv
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require, summary  # noqa: E402

served, builtin = summary("served"), summary("builtin")
check("final k_s, outside loop (T/m^2)", served["final_sextupole_strength"], "-0.00192570882")
check("controller periods", served["pace_periods"], "49")
for k in ("final_sextupole_strength", "spin_rate_mean", "spin_rate_rms", "turns", "lost"):
    require(f"{k}: outside = built-in, bit for bit", served[k] == builtin[k], f"{served[k]!r} vs {builtin[k]!r}")


def rows(name, table):
    return list(csv.DictReader(open(os.path.join(out_dir(), name, table))))


# Every column of the control timeseries but the PID's own terms, which an outside
# controller does not report (timeseries.csv writes them 0 for it), and every particle.
ts_s, ts_b = rows("served", "timeseries.csv"), rows("builtin", "timeseries.csv")
require("timeseries: as many periods", len(ts_s) == len(ts_b) == 49)
own = {"p_term", "i_term", "d_term"}
same = all(a[c] == b[c] for a, b in zip(ts_s, ts_b) for c in a if c not in own)
require("timeseries: k_s set and applied, <s_x>, the polarimeter: identical text", same)
p_s, p_b = rows("served", "particles.csv"), rows("builtin", "particles.csv")
require("particles.csv: identical", p_s == p_b and len(p_s) == 74)
require("the served run was paced (tracking.pace = real_time)", served["pace_factor"] == 1.0)
client = open(os.path.join(out_dir(), "client.log")).read()
require("the client drove every period", "49 periods driven" in client, client.strip())
done()
