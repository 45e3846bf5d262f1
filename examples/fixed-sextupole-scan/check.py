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

# Each point's per-particle rates and spin coherence time predicted: K + K_x c is linear
# in k_s (the coefficients are; measured: the two steps of 5e-5 around the zero differ by
# 3e-4), so it is interpolated from the two k_s, and each particle's rate is
# Omega(0) + (K + K_x c) delta^2.
omega0 = json.load(open(os.path.join(sys.argv[1], "spin_optics_-0.0016.json")))["spin"]["cw"]["in_plane_rate"]
readme_sct = {-0.004: ("21.69", "21.63"), -0.003: ("37.74", "37.64"), -0.002: ("145.0", "145.0"),
              -0.001: ("78.69", "78.29"), 0.0: ("30.95", "30.82"), 0.001: ("19.26", "19.19"), 0.002: ("13.98", "13.93")}
for i, r in enumerate(rows):
    ks = r["ring.sextupole.strength"]
    k = k1 + (ks + 0.0016) * (k1 - k2) / 0.0001
    parts = list(csv.DictReader(open(os.path.join(sys.argv[1], "points", f"{i:03d}", "particles.csv"))))
    tracked = [float(p["spin_rate"]) for p in parts]
    predicted = [omega0 + k * float(p["delta"]) ** 2 for p in parts]
    n = len(parts)

    def rms(v):
        m = sum(v) / len(v)
        return (sum((x - m) ** 2 for x in v) / len(v)) ** 0.5

    deviation = (sum((t - q) ** 2 for t, q in zip(tracked, predicted)) / n) ** 0.5
    key = round(ks, 6)
    check(f"k_s {ks:+.3f}: tracked SCT (s)", r["spin_coherence_time"], readme_sct[key][0])
    check(f"k_s {ks:+.3f}: predicted SCT (s)", 1.0 / rms(predicted), readme_sct[key][1])
    require(f"k_s {ks:+.3f}: predicted SCT within 1 % of the tracked one",
            abs(1.0 / rms(predicted) / r["spin_coherence_time"] - 1) < 0.01)
    require(f"k_s {ks:+.3f}: per-particle rates within 2 % of their spread", deviation < 0.02 * rms(tracked),
            f"rms deviation / spread {deviation / rms(tracked):.1e}")
    if key == -0.003:
        # optics --spin predicts the scenario beam's SCT itself (each particle's actions
        # and synchrotron amplitude from its coordinates): the same as this arithmetic.
        lib = json.load(open(os.path.join(sys.argv[1], "spin_optics_-0.003.json")))["spin"]["cw"]
        check("k_s -0.003: optics --spin predicted SCT (s)", lib["predicted_spin_coherence_time"], "37.63")
        require("k_s -0.003: optics --spin's prediction within 1e-3 of the interpolated one",
                abs(lib["predicted_spin_coherence_time"] * rms(predicted) - 1) < 1e-3)
        require("k_s -0.003: optics --spin's prediction within 1 % of the tracked SCT",
                abs(lib["predicted_spin_coherence_time"] / r["spin_coherence_time"] - 1) < 0.01)
done()
