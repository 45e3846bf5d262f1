"""Random quadrupole misalignments with both beams: the numbers of every scan in OUT,
table.md and quad_misalignment.png. Usage: python3 study.py OUT

Per seed: each beam's mean vertical spin rate (lab frame, s_y up), the combinations
(cw - ccw)/2 and the four-way (CW(+k) + CW(-k) - CCW(+k) - CCW(-k))/4 over the two
quadrupole polarities, and the mean vertical separation of the beams at s = 0. Per rms:
the rms of each over the 20 seeds, and the power of sigma each follows (a least-squares
line through the three rms in log-log)."""
import json
import math
import os
import sys

RMS = ("1e-6", "1e-5", "1e-4")
SEEDS = 20
QUANTITIES = ("cw", "ccw", "sum", "edm_estimate", "four_way", "separation")


def seeds(out, pol, rms):
    rows = []
    for i in range(SEEDS):
        s = json.load(open(os.path.join(out, f"{pol}_{rms}", "points", f"{i:03d}", "summary.json")))
        b = s["beams"]
        rows.append({"cw": b["cw"]["vertical_spin_rate_mean"], "ccw": b["ccw"]["vertical_spin_rate_mean"],
                     "sum": s["vertical_spin_rate_sum"], "edm_estimate": s["edm_estimate"],
                     "separation": s["vertical_orbit_separation"], "lost": b["cw"]["lost"] + b["ccw"]["lost"]})
    return rows


def rms_of(v):
    return math.sqrt(sum(x * x for x in v) / len(v))


def metrics(out):
    m = {"rms": {}}
    for r in RMS:
        n, rv = seeds(out, "normal", r), seeds(out, "reversed", r)
        for a, b in zip(n, rv):
            a["four_way"] = (a["cw"] + b["cw"] - a["ccw"] - b["ccw"]) / 4
        m["rms"][r] = {q: rms_of([x[q] for x in n]) for q in QUANTITIES}
        m["rms"][r]["lost"] = sum(x["lost"] + y["lost"] for x, y in zip(n, rv))
        m["rms"][r]["seeds"] = n
    xs = [math.log(float(r)) for r in RMS]
    m["power"] = {}
    for q in QUANTITIES:
        ys = [math.log(m["rms"][r][q]) for r in RMS]
        xm, ym = sum(xs) / 3, sum(ys) / 3
        m["power"][q] = sum((x - xm) * (y - ym) for x, y in zip(xs, ys)) / sum((x - xm) ** 2 for x in xs)
    return m


def table(m):
    lines = ["| rms offset | cw (rad/s) | ccw (rad/s) | (cw + ccw)/2 | (cw - ccw)/2 | four-way | separation (m) |",
             "|---|---|---|---|---|---|---|"]
    for r in RMS:
        x = m["rms"][r]
        lines.append(f"| {float(r) * 1e6:g} um | {x['cw']:.3e} | {x['ccw']:.3e} | {x['sum']:.3e} | "
                     f"{x['edm_estimate']:.3e} | {x['four_way']:.3e} | {x['separation']:.3e} |")
    lines.append("| power of sigma | " + " | ".join(f"{m['power'][q]:.2f}" for q in QUANTITIES) + " |")
    return "\n".join(lines) + "\n"


def figure(m, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s = [float(r) * 1e6 for r in RMS]
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for q, mk, lab in (("cw", "o", "cw"), ("ccw", "s", "ccw"), ("sum", "^", "(cw + ccw)/2"),
                       ("edm_estimate", "v", "(cw - ccw)/2"), ("four_way", "D", "four-way")):
        ax[0].loglog(s, [m["rms"][r][q] for r in RMS], mk + "-", label=f"{lab} (power {m['power'][q]:.2f})")
    ax[0].axhline(1.15e-9, color="grey", lw=0.6)
    ax[0].set(xlabel="rms quadrupole offset, x and y (um)", ylabel="rms over 20 seeds (rad/s)")
    for r, col in zip(RMS, ("C0", "C1", "C2")):
        sd = m["rms"][r]["seeds"]
        ax[1].loglog([abs(x["separation"]) for x in sd], [abs(x["edm_estimate"]) for x in sd], "o", color=col, ms=3,
                     label=f"{float(r) * 1e6:g} um")
    ax[1].set(xlabel="|cw - ccw vertical separation at s = 0| (m)", ylabel="|(cw - ccw)/2| per seed (rad/s)")
    for a in ax:
        a.legend(fontsize=7)
    fig.suptitle("random quadrupole offsets, both beams (16 particles, 5 ms, no sextupoles); grey: EDM 1e-29 e cm")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "examples"))
    from study_io import write_study
    out = sys.argv[1]
    m = metrics(out)
    write_study(out, m, table(m), lambda p: figure(m, p), "quad_misalignment.png")
