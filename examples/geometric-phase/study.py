"""Geometric phase: the numbers of every run in OUT, a spin-only estimate, table.md and
geometric_phase.png.
Usage: python3 study.py OUT

Rotations about different axes do not commute. An offset deflector changes the kinetic
energy on the design orbit by q E0 dx (the orbit sits dx inside the moved electrodes'
axis), so in it the spin is no longer frozen and turns about y by alpha relative to the
momentum; a longitudinal field B_s turns it about s by beta = (1 + G) B_s L / (B rho).
Round the ring the spin meets R_y(alpha) R_s(beta) R_y(-alpha) R_s(-beta) (DEF0, O0b,
DEF1, O1b), whose product is a rotation about the radial axis by alpha beta per turn to
lowest order: it turns a longitudinal spin vertically at alpha beta f_rev, odd in the
offsets and in the field (a geometric, or Berry, phase; A. J. Silenko, "Berry phases in
an electric-dipole-moment experiment in an all-electric storage ring",
arXiv:1710.01609). With both fields between the same two deflectors the two field
rotations are adjacent, R_s(beta) R_s(-beta) = 1, and the product vanishes to this order."""
import csv
import json
import math
import os
import sys

RUNS = ("interleaved", "offsets_only", "field_only", "offsets_flipped", "field_flipped", "field_doubled",
        "quads_reversed", "same_gap")
EDM_SIGNAL = 1.150187e-9  # rad/s, d = 1e-29 e cm ring average (docs/theory.md, "The vertical spin rate")
DX, BS = 1e-4, 1e-6       # the offsets (m) and the field (T) of the interleaved case


def metrics(out):
    m = {}
    for r in RUNS:
        s = json.load(open(os.path.join(out, r, "summary.json")))
        b = s["beams"]
        m[r] = {"cw": b["cw"]["vertical_spin_rate_mean"], "ccw": b["ccw"]["vertical_spin_rate_mean"],
                "edm_estimate": s["edm_estimate"], "sum": s["vertical_spin_rate_sum"],
                "lost": b["cw"]["lost"] + b["ccw"]["lost"]}
    i, q = m["interleaved"], m["quads_reversed"]
    m["four_way"] = (i["cw"] + q["cw"] - i["ccw"] - q["ccw"]) / 4
    m["estimate"] = estimate(out)
    return m


def estimate(out):
    """alpha beta f_rev from the ring's geometry and the frozen-spin condition alone."""
    o = json.load(open(os.path.join(out, "optics.json")))
    rows = list(csv.DictReader(open(os.path.join(out, "twiss.csv"))))
    s = {r["name"]: float(r["s"]) for r in rows}  # the s at each element's exit (its last row)
    L_def = s["DEF1"] - s["O0b"]                  # DEF1 follows O0b
    L_drift = s["O0b"] - s["QF0"]                 # O0b follows the second half of QF0
    n_def = sum(1 for r in rows if r["name"].startswith("DEF"))
    R = n_def * L_def / (2 * math.pi)             # the deflectors make the 2 pi
    gamma, p0 = o["gamma"], o["p0_MeV"] * 1e6     # eV/c
    beta = math.sqrt(1 - 1 / gamma**2)
    mc2 = p0 / (beta * gamma)                      # eV
    G = 1 / (gamma**2 - 1)                         # frozen spin (magic) in an electric ring
    E0 = p0 * beta / R                             # V/m: q E0 = p v / R
    g1 = gamma + E0 * DX / mc2                     # the kinetic energy in the offset deflector
    alpha = E0 * L_def / mc2 * (G - 1 / (g1**2 - 1))  # the spin's turn about y relative to the momentum
    b_rho = p0 / 299792458.0                       # T m
    beta_s = (1 + G) * BS * L_drift / b_rho
    return {"E0": E0, "alpha": alpha, "beta_s": beta_s, "rate": alpha * beta_s * o["revolution_frequency"]}


def table(m):
    lines = ["| run | cw ds_y/dt (rad/s) | ccw ds_y/dt (rad/s) | (cw - ccw)/2 (rad/s) | (cw + ccw)/2 (rad/s) |",
             "|---|---|---|---|---|"]
    for r in RUNS:
        x = m[r]
        lines.append(f"| {r} | {x['cw']:.4e} | {x['ccw']:.4e} | {x['edm_estimate']:.4e} | {x['sum']:.4e} |")
    e = m["estimate"]
    lines.append("")
    lines.append(f"four-way (cw(+k) + cw(-k) - ccw(+k) - ccw(-k))/4 = {m['four_way']:.4e} rad/s; spin-only "
                 f"estimate alpha beta f_rev = {e['alpha']:.4e} x {e['beta_s']:.4e} x f_rev = {e['rate']:.4e} rad/s")
    return "\n".join(lines) + "\n"


def figure(out, path):
    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 1, figsize=(6.5, 3.8))
    for r, ls in (("interleaved", "-"), ("offsets_flipped", "--"), ("field_doubled", ":"), ("same_gap", "-.")):
        with h5py.File(os.path.join(out, r, "run.h5"), "r") as h:
            t = h["/turn/time"][:] * 1e3
            for root, col in (("", "C0"), ("/ccw", "C3")):
                ax.plot(t, h[root + "/turn/mean_sy"][:] * 1e9, ls, color=col, lw=0.9,
                        label=f"{'cw' if not root else 'ccw'}, {r}")
    ax.set(xlabel="time (ms)", ylabel="s_y (1e-9, lab frame, up)",
           title="offset deflectors + longitudinal field: s_y of a longitudinal spin")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "examples"))
    from study_io import write_study
    out = sys.argv[1]
    m = metrics(out)
    write_study(out, m, table(m), lambda p: figure(out, p), "geometric_phase.png")
