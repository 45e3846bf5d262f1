"""The invariant spin field n(z) of examples/spin-analysis: python3 invariant_spin_field.py OUT

hybrid696 off the magic momentum (reference.momentum 800 MeV/c, spin tune 0.23, n0
vertical), at s = 0 on a grid of the vertical phase space (y, py) at x = 1 mm: n(z) by
stroboscopic averaging on the order-3 maps and by the first-order solution from element
tracking. Writes OUT/invariant_spin_field.json (the grid's largest tilt, the two methods'
largest difference and its ratio at half the amplitude) and OUT/invariant_spin_field.png.
On the frozen-spin ring at the magic momentum neither method applies (the first refuses,
the second's error estimate puts these amplitudes outside its domain): the json says so.
"""
import json
import os
import sys

import numpy as np

import sextant

out = sys.argv[1]
ring = sextant.Ring.from_scenario(sextant.scenario(None, set={"reference.momentum": 800}))
twiss = ring.twiss()
beta_y = float(twiss.bety[0])
y_max = 1e-3
py_max = y_max / beta_y
n = 15
y, py = np.meshgrid(np.linspace(-y_max, y_max, n), np.linspace(-py_max, py_max, n))


def field(scale):
    return ring.invariant_spin_field(x=1e-3 * scale, y=y * scale, py=py * scale, turns=2048)


full, half = field(1.0), field(0.5)
diff = np.linalg.norm(full["n"] - full["n_linear"], axis=-1)
diff_half = np.linalg.norm(half["n"] - half["n_linear"], axis=-1)
n0 = np.array(full["n0"])
tilt = np.linalg.norm(full["n"] - n0, axis=-1)
corner = np.unravel_index(np.argmax(diff), diff.shape)
frozen = sextant.Ring.from_scenario(sextant.scenario(None, set={})).invariant_spin_field(
    x=1e-3, y=1e-3, turns=2048)
result = {
    "spin_tune": full["spin_tune"], "n0": list(n0), "tune_x": full["tune_x"], "tune_y": full["tune_y"],
    "resonance_distance": full["resonance_distance"], "points": int(diff.size), "turns": full["turns"],
    "largest_tilt": float(tilt.max()), "largest_difference": float(diff.max()),
    "difference_ratio_at_half_amplitude": float(diff[corner] / diff_half[corner]),
    "largest_stroboscopic_error": float(np.nanmax(full["n_error"])),
    "differences_within_estimate": bool(np.all(diff <= full["n_linear_error"])),
    "map_spin_error": full["map_spin_error"],
    "frozen_why": frozen["why"], "frozen_linear_why": frozen["linear_why"],
}
with open(os.path.join(out, "invariant_spin_field.json.tmp"), "w") as f:
    json.dump(result, f, indent=1)
os.replace(os.path.join(out, "invariant_spin_field.json.tmp"), os.path.join(out, "invariant_spin_field.json"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
ext = [-y_max * 1e3, y_max * 1e3, -py_max * 1e3, py_max * 1e3]
p = a.imshow(full["n"][..., 2] * 1e6, origin="lower", extent=ext, aspect="auto", cmap="RdBu_r")
fig.colorbar(p, ax=a, label="n_s (1e-6): longitudinal part of n(z)")
a.set_xlabel("y (mm)")
a.set_ylabel("py (mrad)")
a.set_title(f"n(z) at x = 1 mm, p0 = 800 MeV/c (nu0 = {full['spin_tune']:.4f}, n0 vertical)", fontsize=9)
p = b.imshow(np.log10(np.maximum(diff, 1e-18)), origin="lower", extent=ext, aspect="auto", cmap="viridis")
fig.colorbar(p, ax=b, label="log10 |n_stroboscopic - n_first order|")
b.set_xlabel("y (mm)")
b.set_ylabel("py (mrad)")
b.set_title("the two methods: second order in the amplitude", fontsize=9)
fig.tight_layout()
fig.savefig(os.path.join(out, "invariant_spin_field.png"), dpi=110)
print(json.dumps(result, indent=1))
