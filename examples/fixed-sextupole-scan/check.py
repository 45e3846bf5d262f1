"""The README's numbers of study 1 from the run.sh output: python3 check.py OUT"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, require, scan  # noqa: E402

j, rows = scan()
check("zero crossing (T/m^2)", j["zero_crossing"], "-0.00164862")
check("R^2 of the linear fit", j["fit"]["r2"], "1.000000")
check("slope d(rate)/dk_s (rad/s per T/m^2)", j["fit"]["slope"], "16.847")
check("points", len(rows), "7")

# Predicted without tracking (README): every particle starts on the design orbit at its
# delta, so its betatron action about its closed orbit is J_x = c delta^2 and its
# averaged rate Omega(0) + (K + K_x c) delta^2; the beam's zero crossing is where
# K + K_x c = 0, whatever the distribution, and the slope is d(K + K_x c)/dk_s <delta^2>.
import csv  # noqa: E402
import json  # noqa: E402


def total(ks):
    d = json.load(open(os.path.join(sys.argv[1], f"spin_optics_{ks}.json")))["spin"]["cw"]
    ax, bx, dx, dpx = d["alpha_x"], d["beta_x"], d["dispersion_x"], d["dispersion_px"]
    c = 0.5 * ((1 + ax * ax) / bx * dx * dx + 2 * ax * dx * dpx + bx * dpx * dpx)
    return d["averaged_in_plane_rate_per_delta_hat2"] + d["averaged_in_plane_rate_per_jx"] * c, c


(k1, c), (k2, _) = total("-0.0016"), total("-0.0017")
check("J_x / delta^2 of a design-orbit launch (m)", c, "21.13")
zero = -0.0016 - 0.0001 * k1 / (k1 - k2)
deltas = [float(r["delta"]) for r in csv.DictReader(open(os.path.join(sys.argv[1], "points", "000", "particles.csv")))]
mean_d2 = sum(d * d for d in deltas) / len(deltas)
check("predicted zero crossing (T/m^2)", zero, "-0.0016494")
check("predicted slope (rad/s per T/m^2)", (k1 - k2) / 0.0001 * mean_d2, "16.88")
require("predicted zero within 1e-3 of the tracked one", abs(zero / j["zero_crossing"] - 1) < 1e-3,
        f"{abs(zero / j['zero_crossing'] - 1):.1e}")
done()
