"""Geometric phase on both rings: the numbers of every run in OUT/RING, a spin-only
estimate on each beam's closed orbit, table.md and geometric_phase.png.
Usage: python3 study.py OUT

Rotations about different axes do not commute. An offset deflector changes the kinetic
energy on the design orbit by q E0 dx (the orbit sits dx inside the moved electrodes'
axis), so in it the spin is no longer frozen and turns about y relative to the momentum;
a longitudinal field B_s turns it about s by beta = (1 + G) B_s L / (B rho). With the
spin longitudinal, a turn about s by beta (the +B_s drift), a turn about y by a2 (all
that lies between the two drifts), a turn about s by -beta (the -B_s drift) and a turn
about y by a1 = (net in-plane turn) - a2 compose, to second order, to a rotation about
the radial axis by a2 beta per turn: a longitudinal spin turns vertically at
a2 beta f_rev, odd in the offsets and in the field (a geometric, or Berry, phase;
A. J. Silenko, "Berry phases in an electric-dipole-moment experiment in an all-electric
storage ring", arXiv:1710.01609).

a2 sums the turns about y relative to the momentum between the drifts, in each beam's
order of travel, on its own closed orbit (the optics' x_co, with the offsets on):
- a deflector bends the momentum by theta = L/R and the spin by theta (1 + gamma beta^2
  (G - 1/(gamma1^2 - 1))), T-BMT in a radial E; gamma1 is the Lorentz factor there,
  gamma + q E0 (dx - x_co)/(m c^2) (zero relative turn at the frozen-spin gamma);
- a quadrupole on the orbit x_co kicks the momentum by -(k/B rho) L x_co and the spin by
  G gamma times more (T-BMT in a transverse B). The ccw beam sees every quadrupole with
  its sign changed (docs/theory.md, "Two beams"), and has its own closed orbit: so the
  quadrupole between the drifts adds to one beam's a2 and takes from the other's.
Signs (T-BMT, q > 0): Omega = -(q/(gamma m)) (1 + G) B_par for the field, so the cw beam's
s_y grows at +a2 beta f_rev with a2 counted positive outward (from s towards +x); the
ccw beam, tracked in the lab frame turned by pi about x, meets the field of its own
sign in the other order and its lab s_y grows at -a2 beta f_rev."""
import csv
import json
import math
import os
import sys

RINGS = ("hybrid696", "pedm800")
RUNS = ("interleaved", "offsets_only", "field_only", "offsets_flipped", "field_flipped", "field_doubled",
        "offsets_tenth", "quads_reversed", "upstream_drifts", "same_gap")
# The cases estimated: the drift with +B_s, the drift with -B_s (in the cw order).
FIELDS = {"interleaved": ("O0b", "O1b"), "upstream_drifts": ("O0a", "O1a"), "same_gap": ("O0a", "O0b")}
GRADIENT = {"hybrid696": 0.05, "pedm800": 0.2048}  # T/m, as run.sh sets them
EDM_SIGNAL = 1.150187e-9  # rad/s, d = 1e-29 e cm ring average (docs/theory.md, "The vertical spin rate")
DX = {"DEF0": 1e-4, "DEF1": -1e-4}  # the offsets (m)
BS = 1e-6                 # the field (T)


def metrics(out):
    m = {}
    for ring in RINGS:
        d = m[ring] = {}
        for r in RUNS:
            s = json.load(open(os.path.join(out, ring, r, "summary.json")))
            b = s["beams"]
            d[r] = {"cw": b["cw"]["vertical_spin_rate_mean"], "ccw": b["ccw"]["vertical_spin_rate_mean"],
                    "edm_estimate": s["edm_estimate"], "sum": s["vertical_spin_rate_sum"],
                    "lost": b["cw"]["lost"] + b["ccw"]["lost"]}
        i, q = d["interleaved"], d["quads_reversed"]
        d["four_way"] = (i["cw"] + q["cw"] - i["ccw"] - q["ccw"]) / 4
        d["estimate"] = {case: estimate(os.path.join(out, ring), ring, *fields) for case, fields in FIELDS.items()}
    return m


def estimate(out, ring, plus, minus):
    """Each beam's vertical rate from the spin-only composition on its closed orbit (the
    module's docstring), with a2's terms, and the first-order estimate from the offset
    deflector alone on the design orbit."""
    o = json.load(open(os.path.join(out, "optics.json")))
    gamma, p0 = o["gamma"], o["p0_MeV"] * 1e6      # eV/c
    beta = math.sqrt(1 - 1 / gamma**2)
    mc2 = p0 / (beta * gamma)                       # eV
    G = 1 / (gamma**2 - 1)                          # frozen spin (magic) in an electric ring
    b_rho = p0 / 299792458.0                        # T m
    f_rev = o["revolution_frequency"]
    res = {}
    for sign, beam in ((1, "cw"), (-1, "ccw")):
        rows = list(csv.DictReader(open(os.path.join(out, f"twiss_{beam}.csv"))))
        names = [r["name"] for r in rows]            # each row at an element's exit
        first, last = (plus, minus) if beam == "cw" else (minus, plus)
        n_def = sum(1 for n in names if n.startswith("DEF"))
        terms, a2 = {}, 0.0
        for k in range(names.index(first) + 1, names.index(last)):
            r, prev = rows[k], rows[k - 1]
            L = float(r["s"]) - float(prev["s"])
            x = 0.5 * (float(r["x_co"]) + float(prev["x_co"]))
            if r["name"].startswith("DEF"):
                R = n_def * L / (2 * math.pi)         # the deflectors make the 2 pi
                E0 = p0 * beta / R                     # V/m: q E0 = p v / R
                g1 = gamma + E0 * (DX.get(r["name"], 0.0) - x) / mc2
                a = -E0 * L / mc2 * (G - 1 / (g1**2 - 1))   # E0 L/(m c^2) = gamma beta^2 theta; outward
            elif r["name"].startswith("Q"):
                k_q = GRADIENT[ring] * (1 if r["name"].startswith("QF") else -1) * sign
                a = G * gamma * (-(k_q / b_rho) * L * x)
            else:
                continue
            terms[r["name"]] = terms.get(r["name"], 0.0) + a
            a2 += a
        L_field = float(rows[names.index(plus if beam == "cw" else minus)]["s"]) - float(
            rows[names.index(plus if beam == "cw" else minus) - 1]["s"])
        beta_s = (1 + G) * BS * L_field / b_rho
        x_max = max(abs(float(r["x_co"])) for r in rows)
        res[beam] = {"a2": a2, "x_co_max": x_max, "terms": terms, "beta_s": beta_s,
                     "rate": sign * a2 * beta_s * f_rev}
    # First order: DEF1's offset alone on the design orbit (x_co = 0).
    rows = list(csv.DictReader(open(os.path.join(out, "twiss_cw.csv"))))
    s = {r["name"]: float(r["s"]) for r in rows}
    L_def = s["DEF1"] - s["O0b"]
    R = sum(1 for r in rows if r["name"].startswith("DEF")) * L_def / (2 * math.pi)
    E0 = p0 * beta / R
    g1 = gamma - E0 * DX["DEF1"] / mc2
    alpha = E0 * L_def / mc2 * (G - 1 / (g1**2 - 1))
    res["E0"], res["alpha"] = E0, alpha
    res["first_order"] = alpha * res["cw"]["beta_s"] * f_rev
    res["edm_estimate"] = (res["cw"]["rate"] - res["ccw"]["rate"]) / 2
    res["sum"] = (res["cw"]["rate"] + res["ccw"]["rate"]) / 2
    return res


def table(m):
    lines = []
    for ring in RINGS:
        d = m[ring]
        lines += [f"{ring}:", "",
                  "| run | cw ds_y/dt (rad/s) | ccw ds_y/dt (rad/s) | (cw - ccw)/2 (rad/s) | (cw + ccw)/2 (rad/s) |",
                  "|---|---|---|---|---|"]
        for r in RUNS:
            x = d[r]
            lines.append(f"| {r} | {x['cw']:.4e} | {x['ccw']:.4e} | {x['edm_estimate']:.4e} | {x['sum']:.4e} |")
        lines += ["", f"four-way (cw(+k) + cw(-k) - ccw(+k) - ccw(-k))/4 = {d['four_way']:.4e} rad/s", "",
                  "| case | estimate cw | tracked cw | estimate ccw | tracked ccw | a2 cw terms (rad) | a2 ccw terms (rad) |",
                  "|---|---|---|---|---|---|---|"]
        for case, e in d["estimate"].items():
            t = {b: ", ".join(f"{n} {v:.4e}" for n, v in e[b]["terms"].items()) for b in ("cw", "ccw")}
            lines.append(f"| {case} | {e['cw']['rate']:.4e} | {d[case]['cw']:.4e} | {e['ccw']['rate']:.4e} | "
                         f"{d[case]['ccw']:.4e} | {t['cw']} | {t['ccw']} |")
        e = d["estimate"]["interleaved"]
        lines += ["", f"first order (DEF1's offset on the design orbit): E0 = {e['E0'] * 1e-6:.4f} MV/m, alpha = "
                  f"{e['alpha']:.4e} rad, beta = {e['cw']['beta_s']:.4e} rad, alpha beta f_rev = "
                  f"{e['first_order']:.4e} rad/s", ""]
    return "\n".join(lines)


def figure(out, m, path):
    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, ring in zip(axes, RINGS):
        for r, ls in (("interleaved", "-"), ("offsets_flipped", "--"), ("upstream_drifts", ":"), ("same_gap", "-.")):
            with h5py.File(os.path.join(out, ring, r, "run.h5"), "r") as h:
                t = h["/turn/time"][:] * 1e3
                for root, col in (("", "C0"), ("/ccw", "C3")):
                    ax.plot(t, h[root + "/turn/mean_sy"][:] * 1e9, ls, color=col, lw=0.9,
                            label=f"{'cw' if not root else 'ccw'}, {r}")
        ax.set(xlabel="time (ms)", ylabel="s_y (1e-9, lab frame, up)", title=f"{ring}: s_y of a longitudinal spin")
        ax.legend(fontsize=6, ncol=2)
    fig.suptitle("offset deflectors (0.1 mm) + longitudinal field (1 uT)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "examples"))
    from study_io import write_study
    out = sys.argv[1]
    m = metrics(out)
    write_study(out, m, table(m), lambda p: figure(out, m, p), "geometric_phase.png")
