"""Map mode's betatron actions over a long fill: the Taylor form against the symplectic
form (tracking.map.form) and element tracking (docs/performance.md, "Symplectic form").

Particles at the amplitudes of a 1 cm beam on the default ring (RF on, sextupoles at the
study's start), their linear Courant-Snyder actions J_x, J_y at s = 0 (dispersion
removed, Twiss from Ring.twiss) recorded every EVERY turns:
  1. element mode, the Taylor and the symplectic maps over SHORT turns, the same
     particles: each map's largest |J_map - J_element| / J over the records;
  2. the two map forms over LONG turns: the drift of each particle's J, the slope of a
     straight line through all records times LONG (its standard error beside it), as a
     fraction of J. Element tracking (symplectic to round-off) has no drift to compare
     with over LONG turns it could not track here; its own slope over SHORT is printed.
  3. in the same runs, four particles on their closed orbits at delta = +-1e-4, +-2e-4
     (the default beam's kind: no betatron amplitude): the relative change of their
     synchrotron amplitude, <ptau^2> over the last 5 % of the records against the first
     5 % (records every EVERY turns sample the synchrotron phase: a mean over n of them
     is good to about 1/n).
Usage: bench/symplectic-drift.py [SHORT] [LONG] [EVERY] [ORDER] (defaults 1e6 1e8 1000 3).
Run with PYTHONPATH=build/python /usr/bin/python3; prints a markdown table and a JSON
line."""
import json
import sys
import time

import numpy as np
import sextant
from sextant import _sextant

SHORT = int(float(sys.argv[1])) if len(sys.argv) > 1 else 1_000_000
LONG = int(float(sys.argv[2])) if len(sys.argv) > 2 else 100_000_000
EVERY = int(float(sys.argv[3])) if len(sys.argv) > 3 else 1000
ORDER = int(sys.argv[4]) if len(sys.argv) > 4 else 3

sc = sextant.scenario("", set={"ring.sextupole.strength": -0.0016})
ring = sextant.Ring.from_scenario(sc)
tw = ring.twiss()
bx, ax, by, ay = tw.betx[0], tw.alfx[0], tw.bety[0], tw.alfy[0]
dx, dpx = tw.dx[0], tw.dpx[0]
# (x, px, y, py, ptau): 1 cm in each plane (the beam radius), both, and with the
# momentum offset of the beam's edge (ptau 3e-4).
START = [(1e-2, 0, 0, 0, 0), (0, 0, 1e-2, 0, 0), (7e-3, 0, 7e-3, 0, 0), (1e-2, 0, 0, 0, 3e-4)]


CLOSED = [2e-4, 1e-4, -1e-4, -2e-4]  # delta of the closed-orbit particles
NA = len(START)


def beam():
    p = sextant.Particles(NA + len(CLOSED))
    for i, (x, px, y, py, pt) in enumerate(START):
        p.x[i], p.px[i], p.y[i], p.py[i], p.ptau[i] = x, px, y, py, pt
    for i, d in enumerate(CLOSED):
        p.x[NA + i], p.px[NA + i], p.y[NA + i], p.py[NA + i], p.tau[NA + i], p.ptau[NA + i] = ring.closed_orbit(d)[:6]
    for i in range(len(p.x)):
        p.sx[i], p.sy[i], p.ss[i] = 0.0, 0.0, 1.0
    return p


def actions(r):
    d = np.vectorize(lambda pt: _sextant.delta_from_ptau(ring, pt))(r.ptau)
    x, px = r.x - dx * d, r.px - dpx * d
    jx = ((1 + ax * ax) / bx * x * x + 2 * ax * x * px + bx * px * px) / 2
    jy = ((1 + ay * ay) / by * r.y ** 2 + 2 * ay * r.y * r.py + by * r.py ** 2) / 2
    return np.where(np.abs(jx) > np.abs(jy), jx, jy)[:, :NA], r.turn  # the plane with the amplitude


def synchrotron(r):
    """Per closed-orbit particle: <ptau^2> over the last 5 % of the records / the first 5 % - 1."""
    pt = r.ptau[:, NA:]
    w = max(len(pt) // 20, 1)
    return list(np.mean(pt[-w:] ** 2, axis=0) / np.mean(pt[:w] ** 2, axis=0) - 1)


def track(turns, **kw):
    p = beam()
    t0 = time.perf_counter()
    r = ring.track(p, turns, monitor_every=EVERY, with_progress=False, **kw)
    return actions(r) + (time.perf_counter() - t0, synchrotron(r))


def drift(j, turn, span):
    """Per particle: the straight line's slope times span over J, and its standard error."""
    out = []
    for k in range(j.shape[1]):
        a = np.vstack([turn, np.ones_like(turn)]).T.astype(float)
        coef, res, *_ = np.linalg.lstsq(a, j[:, k], rcond=None)
        resid = j[:, k] - a @ coef
        cov = np.linalg.inv(a.T @ a) * (resid @ resid) / max(len(turn) - 2, 1)
        m = np.mean(j[:, k])
        out.append((coef[0] * span / m, np.sqrt(cov[0, 0]) * span / m))
    return out


forms = {"taylor": {}, "symplectic": {}}
je, te, we, _ = track(SHORT)
result = {"short": SHORT, "long": LONG, "every": EVERY, "order": ORDER, "element_seconds": we,
          "element_drift": drift(je, te, LONG)}
for f in forms:
    # The shadow check's spin tolerance opened: these particles are at 1 cm (the orbit
    # check, 1e-6 relative, still holds).
    kw = dict(mode="map", map_order=ORDER, map_form=f, map_tolerance=1e-5)
    jm, tm, wm, _ = track(SHORT, **kw)
    forms[f]["vs_element"] = float(np.max(np.abs(jm - je) / np.abs(je)))
    jl, tl, wl, forms[f]["synchrotron"] = track(LONG, **kw)
    forms[f]["drift"] = drift(jl, tl, LONG)
    forms[f]["seconds"] = wl
result["forms"] = forms

print(f"order {ORDER}; J against element mode over {SHORT:.0e} turns; drift of J over {LONG:.0e} turns "
      f"(per particle: 1 cm x, 1 cm y, 7 mm both, 1 cm x at ptau 3e-4)")
print("| form | max abs(J - J_element)/J | drift of J over the long run, per particle (relative) | wall (s) |")
print("|---|---|---|---|")
for f, v in forms.items():
    cells = ", ".join(f"{a:+.1e} ± {e:.0e}" for a, e in v["drift"])
    print(f"| {f} | {v['vs_element']:.1e} | {cells} | {v['seconds']:.0f} |")
cells = ", ".join(f"{a:+.1e} ± {e:.0e}" for a, e in result["element_drift"])
print(f"| element, its {SHORT:.0e} turns' slope extrapolated | | {cells} | {we:.0f} |")
print()
print(f"particles on their closed orbits (delta {', '.join('%g' % d for d in CLOSED)}): <ptau^2>, last 5 % of "
      f"{LONG:.0e} turns against the first 5 %")
print("| form | relative change, per particle |")
print("|---|---|")
for f, v in forms.items():
    print(f"| {f} | {', '.join('%+.1e' % c for c in v['synchrotron'])} |")
print(json.dumps(result))
