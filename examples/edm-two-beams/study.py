"""Two beams and the EDM: the numbers of every run in OUT, table.md and edm_two_beams.png.
Usage: python3 study.py OUT

The analytic estimate (docs/theory.md, "The vertical spin rate"): the EDM term of the
Thomas-BMT equation turns a longitudinal spin about the radial axis at
-eta e E0/(2 m c) inside the deflectors and not outside, so the ring average is that
times the fraction f = 48 x 6.85 m / 696 m of the orbit in the deflectors:
  ds_y/dt = -f eta E0 c/(2 m c^2/e),  eta = 4 (d/e) m c/hbar,  E0 = p0 c beta0/(e R),
R = 48 x 6.85 m/(2 pi); for the counter-clockwise beam, whose spin points the other way
along s for the same helicity, the opposite sign (in the lab frame, s_y up)."""
import json
import math
import os
import sys

MC2 = 938.27208816e6  # proton rest energy, eV (CODATA 2018)
HBARC = 197.3269804e-15  # MeV m (CODATA 2018)
C = 299792458.0
RUNS = ("edm", "no_edm", "edm_reversed")


def analytic(out, d_e_cm=1e-29):
    o = json.load(open(os.path.join(out, "optics.json")))
    beta0 = math.sqrt(1 - 1 / o["gamma"] ** 2)
    e0 = o["p0_MeV"] * 1e6 * beta0 / (48 * 6.85 / (2 * math.pi))
    eta = 4 * d_e_cm * 1e-2 / (HBARC / (MC2 * 1e-6))
    return -(48 * 6.85 / 696.0) * eta * e0 * C / (2 * MC2)


def metrics(out):
    m = {"analytic": analytic(out)}
    for r in RUNS:
        s = json.load(open(os.path.join(out, r, "summary.json")))
        b = s["beams"]
        m[r] = {"cw": b["cw"]["vertical_spin_rate_mean"], "ccw": b["ccw"]["vertical_spin_rate_mean"],
                "edm_estimate": s["edm_estimate"], "sct_cw": b["cw"]["spin_coherence_time"],
                "sct_ccw": b["ccw"]["spin_coherence_time"], "ks": s["final_sextupole_strength"],
                "lost": b["cw"]["lost"] + b["ccw"]["lost"], "wall": s["wall_seconds"],
                "rms_cw": b["cw"]["spin_rate_rms"], "rms_ccw": b["ccw"]["spin_rate_rms"]}
        try:
            import h5py
            with h5py.File(os.path.join(out, r, "run.h5"), "r") as h:
                m[r]["sy_end_cw"] = float(h["/turn/mean_sy"][-1])
                m[r]["sy_end_ccw"] = float(h["/ccw/turn/mean_sy"][-1])
        except ImportError:
            pass
    e, rv = m["edm"], m["edm_reversed"]
    m["four_way"] = (e["cw"] + rv["cw"] - e["ccw"] - rv["ccw"]) / 4
    return m


def table(m):
    a = m["analytic"]
    lines = [f"Analytic ring average for d = 1e-29 e cm: {a:.5e} rad/s (cw), {-a:.5e} rad/s (ccw).", "",
             "| run | cw ds_y/dt (rad/s) | ccw ds_y/dt (rad/s) | (cw - ccw)/2 (rad/s) | SCT cw / ccw (s) "
             "| final k_s (T/m^2) | <s_y> at 20 ms cw / ccw |",
             "|---|---|---|---|---|---|---|"]
    for r in RUNS:
        x = m[r]
        sy = f"{x['sy_end_cw']:.3e} / {x['sy_end_ccw']:.3e}" if "sy_end_cw" in x else "-"
        lines.append(f"| {r} | {x['cw']:.5e} | {x['ccw']:.5e} | {x['edm_estimate']:.5e} | "
                     f"{x['sct_cw']:.0f} / {x['sct_ccw']:.0f} | {x['ks']:.6f} | {sy} |")
    lines += ["", f"Four-way combination (CW(+k) + CW(-k) - CCW(+k) - CCW(-k))/4 = {m['four_way']:.5e} rad/s."]
    return "\n".join(lines) + "\n"


def figure(out, m, path):
    import h5py
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for r, ls in (("edm", "-"), ("no_edm", ":")):
        with h5py.File(os.path.join(out, r, "run.h5"), "r") as h:
            t = h["/turn/time"][:]
            for root, col in (("", "C0"), ("/ccw", "C3")):
                name = "cw" if root == "" else "ccw"
                ax[0].plot(t * 1e3, h[root + "/turn/mean_sy"][:] * 1e12, ls, color=col, label=f"{name}, {r}")
                if r == "edm":
                    ax[1].plot(t * 1e3, h[root + "/turn/mean_sx"][:], color=col, lw=0.8, label=name)
    t = [0, 20e-3]
    for sign, name in ((1, "cw"), (-1, "ccw")):
        ax[0].plot([x * 1e3 for x in t], [sign * m["analytic"] * x * 1e12 for x in t], "k--", lw=0.7)
    ax[0].set(xlabel="time (ms)", ylabel="<s_y> (1e-12, lab frame, up)",
              title="vertical spin: EDM 1e-29 e cm (solid), none (dotted); dashed: analytic")
    ax[1].set(xlabel="time (ms)", ylabel="<s_x>", title="in-plane spin of each beam (loop on both beams' mean)")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "examples"))
    from study_io import write_study
    out = sys.argv[1]
    m = metrics(out)
    write_study(out, m, table(m), lambda p: figure(out, m, p), "edm_two_beams.png")
