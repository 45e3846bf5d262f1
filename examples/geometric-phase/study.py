"""Geometric phase: the numbers of every run in OUT, table.md and geometric_phase.png.
Usage: python3 study.py OUT

Rotations about different axes do not commute: the offset deflectors turn the in-plane
spin back and forth (about y) and the longitudinal field turns it about s; in the order
the ring meets them the product of these small rotations leaves a rotation about the
radial axis, which turns a longitudinal spin vertically (a geometric, or Berry, phase;
A. J. Silenko, Phys. Rev. Accel. Beams 20, 2017, "Berry phases in an electric-dipole-moment
experiment in an all-electric storage ring", arXiv:1710.01609)."""
import json
import os
import sys

RUNS = ("offsets_only", "field_only", "both", "field_doubled", "offsets_flipped", "pid_beam", "pid_beam_field_only")


def metrics(out):
    m = {}
    for r in RUNS:
        s = json.load(open(os.path.join(out, r, "summary.json")))
        b = s["beams"]
        m[r] = {"cw": b["cw"]["vertical_spin_rate_mean"], "ccw": b["ccw"]["vertical_spin_rate_mean"],
                "edm_estimate": s["edm_estimate"], "sum": s["vertical_spin_rate_sum"],
                "lost": b["cw"]["lost"] + b["ccw"]["lost"]}
    return m


def table(m):
    lines = ["| run | cw ds_y/dt (rad/s) | ccw ds_y/dt (rad/s) | (cw - ccw)/2 (rad/s) | (cw + ccw)/2 (rad/s) |",
             "|---|---|---|---|---|"]
    for r in RUNS:
        x = m[r]
        lines.append(f"| {r} | {x['cw']:.4e} | {x['ccw']:.4e} | {x['edm_estimate']:.3e} | {x['sum']:.4e} |")
    return "\n".join(lines) + "\n"


def figure(out, path):
    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 1, figsize=(6.5, 3.8))
    for r, ls in (("both", "-"), ("field_doubled", "--"), ("offsets_only", ":"), ("field_only", "-.")):
        with h5py.File(os.path.join(out, r, "run.h5"), "r") as h:
            t = h["/turn/time"][:] * 1e3
            for root, col in (("", "C0"), ("/ccw", "C3")):
                ax.plot(t, h[root + "/turn/mean_sy"][:] * 1e15, ls, color=col, lw=0.9,
                        label=f"{'cw' if not root else 'ccw'}, {r}")
    ax.set(xlabel="time (ms)", ylabel="s_y (1e-15, lab frame, up)",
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
