"""The spin motion against momentum and betatron amplitude in examples/spin-analysis:
python3 spin_tune.py OUT

The in-plane rate on the closed orbits against delta (element tracking, RF off), beside
its expansion from the spin optics' derivatives, Omega(0) + Omega' delta + Omega'' delta^2/2;
and the betatron-averaged in-plane rate Omega(0) + K_x J_x + K_y J_y (RF on) against
particles tracked in map mode with RF for 20 synchrotron periods (weighted Birkhoff mean
of the angle's increments over the time's). Writes OUT/spin_tune.json and OUT/spin_tune.png.
"""
import json
import os
import sys

import numpy as np

import sextant

out = sys.argv[1]
ring = sextant.Ring.from_scenario(sextant.scenario("examples/spin-analysis/scenario.yaml"))
so = ring.spin_optics(track_average=False)
w0, w1, w2 = so["in_plane_rate"], so["d_in_plane_rate_ddelta"], so["d2_in_plane_rate_ddelta2"]
deltas = np.linspace(-4e-4, 4e-4, 17)
exact = ring.spin_tune_vs(delta=deltas)["in_plane_rate"]
series = w0 + w1 * deltas + 0.5 * w2 * deltas ** 2
residual = np.abs(exact - series)
i1, ih = np.argmin(np.abs(deltas - 4e-4)), np.argmin(np.abs(deltas - 2e-4))

# Betatron amplitudes: excursions a in x and in y about the closed orbit (delta = 0,
# tau = 0: no synchrotron amplitude), tracked with RF.
tw = ring.twiss()
bx, ax, by, ay = (float(getattr(tw, k)[0]) for k in ("betx", "alfx", "bety", "alfy"))
amps = np.array([0.5e-3, 1e-3])
co = ring.closed_orbit(0.0)
x = np.concatenate([co[0] + amps, np.full(2, co[0])])
px = np.concatenate([co[1] - ax * amps / bx, np.full(2, co[1])])
y = np.concatenate([np.zeros(2), amps])
py = np.concatenate([np.zeros(2), -ay * amps / by])
p = ring.build_particles(delta=0.0, x=x, px=px, y=y, py=py, tau=0.0)
qs = tw.synchrotron_tune
turns = int(round(20 / qs))
res = ring.track(p, turns, monitor_every=1, with_progress=False, mode="map")
t_rev = 1.0 / ring.revolution_frequency
angle = np.unwrap(np.arctan2(res.sx, res.ss), axis=1)  # (particles, records)
t = res.turn[None, :] * t_rev - res.tau / 299792458.0
u = (np.arange(1, angle.shape[1]) - 0.5) / (angle.shape[1] - 1)
w = np.exp(-1.0 / (u * (1.0 - u)))[None, :]
tracked = (w * np.diff(angle, axis=1)).sum(axis=1) / (w * np.diff(t, axis=1)).sum(axis=1)
jx = amps ** 2 / (2 * bx)
jy = amps ** 2 / (2 * by)
kx, ky = so["averaged_in_plane_rate_per_jx"], so["averaged_in_plane_rate_per_jy"]
predicted = np.concatenate([w0 + kx * jx, w0 + ky * jy])
result = {
    "turns": turns,
    "series_residual_at_4e-4": float(residual[i1]), "series_residual_ratio_4e-4_to_2e-4": float(residual[i1] / residual[ih]),
    "rate_change_at_4e-4": float(exact[i1] - w0),
    "k_x": kx, "k_y": ky,
    "tracked_minus_predicted_over_change": [float(v) for v in (tracked - predicted) / (predicted - w0)],
}
with open(os.path.join(out, "spin_tune.json.tmp"), "w") as f:
    json.dump(result, f, indent=1)
os.replace(os.path.join(out, "spin_tune.json.tmp"), os.path.join(out, "spin_tune.json"))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
a.plot(deltas * 1e3, exact - w0, "o", ms=4, label="closed orbits (element tracking, RF off)")
a.plot(deltas * 1e3, series - w0, "-", label="Omega' delta + Omega'' delta^2 / 2 (spin optics)")
a.set_xlabel("delta (1e-3)")
a.set_ylabel("in-plane rate - Omega(0) (rad/s)")
a.set_title(f"nu0 = {so['spin_tune']:.2g}: the rate, not the tune, is the number", fontsize=9)
a.legend(fontsize=7)
jj = np.linspace(0, jx.max() * 1.1, 20)
b.plot(jj * 1e9, kx * jj, "C0-", label="K_x J_x (spin optics)")
b.plot(jx * 1e9, tracked[:2] - w0, "C0o", label="x: tracked with RF (map mode)")
jj = np.linspace(0, jy.max() * 1.1, 20)
b.plot(jj * 1e9, ky * jj, "C1-", label="K_y J_y (spin optics)")
b.plot(jy * 1e9, tracked[2:] - w0, "C1s", label="y: tracked with RF (map mode)")
b.set_xlabel("betatron action J (1e-9 m)")
b.set_ylabel("averaged in-plane rate - Omega(0) (rad/s)")
b.set_title(f"20 synchrotron periods ({turns} turns), k_s = 0", fontsize=9)
b.legend(fontsize=7)
fig.tight_layout()
fig.savefig(os.path.join(out, "spin_tune.png"), dpi=110)
print(json.dumps(result, indent=1))
