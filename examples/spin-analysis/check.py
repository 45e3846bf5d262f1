"""The README's numbers of examples/spin-analysis from the run.sh output: python3 check.py OUT"""
import csv
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require, scan  # noqa: E402

out = out_dir()


def load(name):
    return json.load(open(os.path.join(out, name)))


# Three fixed k_s, tracked and predicted (README: within 0.4 %).
_, rows = scan("scan")
readme = {-0.003: ("23.89", "23.86", "0.11"), -0.0014: ("87.52", "87.62", "0.51"), 0.0: ("26.23", "26.13", "0.18")}
for r, ks in zip(rows, ("-0.003", "-0.0014", "0")):
    key = round(r["ring.sextupole.strength"], 6)
    predicted = load(f"predicted_{ks}.json")["spin"]["cw"]["predicted_spin_coherence_time"]
    check(f"k_s {ks}: tracked SCT (s)", r["spin_coherence_time"], readme[key][0])
    check(f"k_s {ks}: predicted SCT (s)", predicted, readme[key][1])
    error = load(f"predicted_{ks}.json")["spin"]["cw"]["predicted_spin_coherence_time_error"]
    check(f"k_s {ks}: predicted SCT's error estimate (s)", error, readme[key][2])
    require(f"k_s {ks}: the error estimate (omitted orders included) covers the tracked difference",
            error > abs(predicted - r["spin_coherence_time"]))
    require(f"k_s {ks}: predicted within 0.4 % of tracked", abs(predicted / r["spin_coherence_time"] - 1) < 0.004,
            f"{predicted / r['spin_coherence_time'] - 1:+.1e}")

# The optimiser's three runs, each confirmed by its own tracked run.
one, two, zero = load("one_family.json"), load("two_families.json"), load("mean_rate.json")
for name, o, knobs, pred, err, tracked, evals in (
        ("one family, sct", one, ["-0.001426"], "87.77", "0.49", "87.64", "12"),
        ("two families, sct", two, ["-0.001106", "-0.001006"], "629.0", "18", "626.2", "43"),
        ("one family, mean_rate", zero, ["-0.001135"], "73.48", "0.53", "73.62", "13")):
    for k, text in zip(o["knobs"], knobs):
        check(f"{name}: {k['name']} (T/m^2)", k["optimum"], text)
    check(f"{name}: predicted SCT (s)", o["optimum"]["predicted_spin_coherence_time"], pred)
    check(f"{name}: its error estimate (s)", o["optimum"]["predicted_spin_coherence_time_error"], err)
    check(f"{name}: tracked SCT (s)", o["confirm"]["spin_coherence_time"], tracked)
    check(f"{name}: evaluations", o["evaluations"], evals)
    require(f"{name}: converged, confirmed by tracking", o["converged"] and o["confirmed"], o["verdict"])
    require(f"{name}: the prediction is in its domain (error below 10 %)", o["prediction_in_domain"])
    require(f"{name}: no knob's optimum at a bound of its range", o["at_bound"] == [], str(o["at_bound"]))
    require(f"{name}: the error estimate covers the tracked difference",
            o["optimum"]["predicted_spin_coherence_time_error"]
            > abs(o["optimum"]["predicted_spin_coherence_time"] - o["confirm"]["spin_coherence_time"]))
check("two families over one: SCT ratio", two["optimum"]["predicted_spin_coherence_time"] /
      one["optimum"]["predicted_spin_coherence_time"], "7.2")
# The zero of the mean rate against the scan's tracked zero crossing (a linear fit over
# three points of a curved mean: its own error is of this order).
tracked_zero = load(os.path.join("scan", "scan.json"))["zero_crossing"]
check("scan: tracked zero crossing of the mean rate (T/m^2)", tracked_zero, "-0.001134")
require("predicted mean-rate zero within 2e-3 of the tracked one",
        abs(zero["knobs"][0]["optimum"] / tracked_zero - 1) < 2e-3,
        f"{zero['knobs'][0]['optimum'] / tracked_zero - 1:+.1e}")

# A second method for the two-family optimum: the beam's rates as
# Omega(0) + K delta^2 + K_x J_x + K_y J_y (each particle's delta and actions from its
# initial coordinates: on the design orbit, tau = 0, so delta_hat = |delta|), the four
# coefficients linear in (qf, qd) from the spin optics at three settings near the
# optimum, and the variance of the rates minimised by linear least squares.
parts = list(csv.DictReader(open(os.path.join(out, "scan", "points", "000", "particles.csv"))))
s0 = load("linear_-0.001_-0.001.json")["spin"]["cw"]


def action(u, pu, b, a):
    return 0.5 * ((1 + a * a) / b * u * u + 2 * a * u * pu + b * pu * pu)


f = []
for p in parts:
    d, x, px, y, py = (float(p[k]) for k in ("delta", "x0", "px0", "y0", "py0"))
    f.append([1.0, d * d, action(x - s0["dispersion_x"] * d, px - s0["dispersion_px"] * d, s0["beta_x"], s0["alpha_x"]),
              action(y, py, s0["beta_y"], s0["alpha_y"])])
f = np.array(f)
names = ["in_plane_rate", "averaged_in_plane_rate_per_delta_hat2", "averaged_in_plane_rate_per_jx",
         "averaged_in_plane_rate_per_jy"]
c0 = np.array([s0[n] for n in names])
c1 = np.array([load("linear_-0.0012_-0.001.json")["spin"]["cw"][n] for n in names])
c2 = np.array([load("linear_-0.001_-0.0012.json")["spin"]["cw"][n] for n in names])
A = np.stack([(c1 - c0) / -0.0002, (c2 - c0) / -0.0002], axis=1)
q0 = np.array([-0.001, -0.001])
a, B = f @ c0, f @ A
a, B = a - a.mean(), B - B.mean(axis=0)
dq = -np.linalg.solve(B.T @ B, B.T @ a)
q = q0 + dq
sct_model = 1 / np.sqrt(np.mean((a + B @ dq) ** 2))
opt = np.array([k["optimum"] for k in two["knobs"]])
check("linear model's optimum against the optimiser's (relative)", np.max(np.abs(q / opt - 1)), "4.3e-4")
require("linear model's SCT within 1e-3 of the optimiser's",
        abs(sct_model / two["optimum"]["predicted_spin_coherence_time"] - 1) < 1e-3)
# What sets each optimum (README table): each term's rms over the beam.
check("dK/dk_s along one family (rad/s per T/m^2)", A[1].sum(), "1.09e9")
check("dK_y/dk_s along one family (rad/s/m per T/m^2)", A[3].sum(), "7.0e7")
check("dK_y/dqf (rad/s/m per T/m^2)", A[3][0], "-1.12e9")
check("dK_y/dqd (rad/s/m per T/m^2)", A[3][1], "1.19e9")
ax, bx, dx, dpx = s0["alpha_x"], s0["beta_x"], s0["dispersion_x"], s0["dispersion_px"]
check("J_x / delta^2 of a design-orbit launch (m)",
      0.5 * ((1 + ax * ax) / bx * dx * dx + 2 * ax * dx * dpx + bx * dpx * dpx), "21.13")
check("two families: predicted rms spread (rad/s)", two["optimum"]["predicted_spin_rate_rms"], "1.6e-3")
require("two families: tracked SCT within 0.5 % of the predicted", abs(two["sct_ratio"] - 1) < 0.005,
        f"{two['sct_ratio'] - 1:+.1e}")

# Both beams: the ccw beam sees QF and QD with their roles exchanged (magnetic fields turn
# with the velocity), so the families' difference that zeroes K_y for one beam moves it
# the other way for the other; the sum of the two variances is least on the one-family
# line (qf = qd).
both = load("both_beams.json")
require("both beams: no knob's optimum at a bound of its range", both["at_bound"] == [], str(both["at_bound"]))
check("both beams: evaluations", both["evaluations"], "42")
for k, text in zip(both["knobs"], ("-0.0014241", "-0.0014237")):
    check(f"both beams: {k['name']} (T/m^2)", k["optimum"], text)
for name, pred, tracked_ratio in (("cw", "88.17", "0.9985"), ("ccw", "87.43", "0.9978")):
    b = both["beams"][name]
    check(f"both beams: {name} predicted SCT (s)", b["optimum"]["predicted_spin_coherence_time"], pred)
    check(f"both beams: {name} tracked over predicted SCT", b["sct_ratio"], tracked_ratio)
require("both beams: converged, confirmed for both, in the prediction's domain",
        both["beam"] == "both" and both["converged"] and both["confirmed"] and both["prediction_in_domain"],
        both["verdict"])
at_cw, swapped = load("both_cw_optimum.json")["spin"], load("both_swapped.json")["spin"]
check("cw beam's two-family optimum: cw SCT (s)", at_cw["cw"]["predicted_spin_coherence_time"], "629.0")
check("cw beam's two-family optimum: ccw SCT (s)", at_cw["ccw"]["predicted_spin_coherence_time"], "34.3")
check("knobs swapped: cw SCT (s)", swapped["cw"]["predicted_spin_coherence_time"], "33.9")
check("knobs swapped: ccw SCT (s)", swapped["ccw"]["predicted_spin_coherence_time"], "625.2")
# The ccw beam's K_y at the cw optimum from the cw beam's linear model with the knobs
# exchanged: K_y(cw opt) + dK_y/dqf (qd - qf) + dK_y/dqd (qf - qd).
ky_swap = at_cw["cw"]["averaged_in_plane_rate_per_jy"] + A[3][0] * (opt[1] - opt[0]) + A[3][1] * (opt[0] - opt[1])
require("ccw beam's K_y at the cw optimum within 2 % of the cw model with the knobs exchanged",
        abs(at_cw["ccw"]["averaged_in_plane_rate_per_jy"] / ky_swap - 1) < 0.02,
        f"{at_cw['ccw']['averaged_in_plane_rate_per_jy']:.4g} against {ky_swap:.4g}")

# Outside the domain: the paper's beam, its spread cancelled to what the expansion omits.
u = load("unconfirmed.json")
check("paper's beam: predicted SCT at the optimum (s)", u["optimum"]["predicted_spin_coherence_time"], "6.8e6")
check("paper's beam: its k_s (T/m^2)", u["knobs"][0]["optimum"], "-0.0016494")
check("paper's beam: tracked SCT there (s)", u["confirm"]["spin_coherence_time"], "8.6e3")
require("paper's beam: not confirmed, and the warning says so",
        not u["confirmed"] and "not confirmed" in open(os.path.join(out, "unconfirmed.stderr")).read())
# Without tracking the beam: the omitted orders, measured at the optimum, put it outside
# the prediction's domain, and their estimate is above the spread a longer tracked run
# finds (the 20 ms run's SCT is short of it).
check("paper's beam: the predicted SCT's error estimate (s)", u["optimum"]["predicted_spin_coherence_time_error"],
      "1.6e9")
check("paper's beam: rms omitted rate estimate (rad/s)", u["optimum"]["predicted_omitted_rate_rms"], "3.4e-5")
require("paper's beam: outside the prediction's domain, and the warning says so",
        not u["prediction_in_domain"] and "outside the prediction's domain"
        in open(os.path.join(out, "unconfirmed.stderr")).read())
long_run = load(os.path.join("unconfirmed_1s", "summary.json"))
require("paper's beam: the 1 s run in map mode passed its domain check", long_run["map"]["domain"]["passed"])
check("paper's beam: tracked SCT over 1 s (s)", long_run["spin_coherence_time"], "4.51e4")
check("paper's beam: tracked rms rate over 1 s (rad/s)", long_run["spin_rate_rms"], "2.2e-5")
require("paper's beam: the omitted-orders estimate is above the tracked spread",
        u["optimum"]["predicted_omitted_rate_rms"] > long_run["spin_rate_rms"])
table = {"start": ("0.0180", "0.0231", "0.0031"), "one": ("0.0041", "0.0005", "0.0110"),
         "two": ("0.0023", "0.0022", "0.0001")}
for label, qq in (("start", np.zeros(2)), ("one", np.full(2, one["knobs"][0]["optimum"])), ("two", opt)):
    c = c0 + A @ (qq - q0)
    terms = (f[:, 1:] * c[1:]).std(axis=0)
    for t, v, text in zip(("K delta^2", "K_x J_x", "K_y J_y"), terms, table[label]):
        check(f"{label}: rms of {t} (rad/s)", v, text)

# The invariant spin field off the magic momentum: two methods on a grid (README table).
isf = load("invariant_spin_field.json")
check("invariant spin field: spin tune", isf["spin_tune"], "0.2308")
check("invariant spin field: nearest spin-orbit resonance", isf["resonance_distance"], "0.107")
check("invariant spin field: largest tilt", isf["largest_tilt"], "1.37e-5")
check("invariant spin field: largest difference of the two methods", isf["largest_difference"], "2.44e-10")
check("invariant spin field: ratio at half the amplitude", isf["difference_ratio_at_half_amplitude"], "4.00")
require("invariant spin field: stroboscopic error below 1e-15", isf["largest_stroboscopic_error"] < 1e-15,
        f"{isf['largest_stroboscopic_error']:.1e}")
require("invariant spin field: the methods differ within the first order's estimate everywhere",
        isf["differences_within_estimate"])
require("invariant spin field: refused on the frozen-spin ring, both methods say why",
        "frozen spin" in isf["frozen_why"] and "beyond the first order's domain" in isf["frozen_linear_why"],
        isf["frozen_why"] + " | " + isf["frozen_linear_why"])

# The rate against momentum and betatron amplitude (README: "The rate against momentum
# and amplitude").
st = load("spin_tune.json")
check("closed-orbit rate: the expansion's residual ratio from delta 4e-4 to 2e-4",
      st["series_residual_ratio_4e-4_to_2e-4"], "8.00")
dev = st["tracked_minus_predicted_over_change"]
check("betatron-averaged rate, x: tracked against predicted (of the change)", max(abs(v) for v in dev[:2]), "9.3e-5")
check("betatron-averaged rate, y: tracked against predicted (of the change)", max(abs(v) for v in dev[2:]), "4.3e-4")
done()
