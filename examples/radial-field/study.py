"""Radial magnetic field with both beams: the numbers of every run in OUT, table.md and
radial_field.png. Usage: python3 study.py OUT

Linear closed-orbit theory (Courant & Snyder; e.g. S. Y. Lee, Accelerator Physics, the
closed orbit of distributed dipole errors): a uniform kick density theta' = q B_r/p0
(1/m; the vertical Lorentz force of B_r on a particle moving along s) gives at s = 0
  y_co(0) = theta' sqrt(beta_y(0)) / (2 sin(pi Q_y)) * Integral sqrt(beta_y(s)) cos(pi Q_y - 2 pi mu_y(s)) ds,
mu_y in turns, evaluated here on the ideal ring's Twiss functions (sextant optics
--twiss): within the deflectors and drifts (vertically drifts, the cylindrical field has
no E_y) beta(s) = beta0 - 2 alpha0 u + gamma0 u^2 and 2 pi mu = 2 pi mu0 + atan(gamma0 u -
alpha0) - atan(-alpha0) exactly, 200 Simpson intervals per element; within the 0.2-0.4 m
quadrupoles (phase advance 2.5e-4 turns) the trapezoid on the end values. The
counter-clockwise beam sees the same B_r in its own frame (x out, y down): its own
closed orbit from its own ring's Twiss functions, and minus that in the lab."""
import csv
import json
import math
import os
import sys

FIELDS = ("0", "1e-12", "1e-11", "1e-10", "1e-09")  # T, the scan's points in order
KS = (-0.003, -0.002, -0.0016, -0.001, 0.0, 0.001)  # T/m^2, run.sh's KS_VALUES in order
SIGMAS = (5e-5, 1e-4, 1.5e-4)  # beam.momentum.sigma: sigma_scan's points and the k_s scan's point at 0
VOLTAGES = (945.0, 1890.0, 3780.0)  # V: voltage_scan's points and the same point
C = 299792458.0
MP = 1.67262192369e-27  # proton mass, kg (CODATA 2018)
QE = 1.602176634e-19


def twiss(path):
    return [{k: (v if k == "name" else float(v)) for k, v in r.items()} for r in csv.DictReader(open(path))]


def simpson(f, a, b, n=200):
    h = (b - a) / n
    s = f(a) + f(b) + sum((4 if i % 2 else 2) * f(a + i * h) for i in range(1, n))
    return s * h / 3


def closed_orbit_integral(rows, q):
    """Integral of sqrt(beta) cos(pi Q - 2 pi mu) ds over the ring (m^(3/2))."""
    total = 0.0
    for a, b in zip(rows[:-1], rows[1:]):
        L = b["s"] - a["s"]
        if L <= 0:
            continue
        if b["name"].startswith(("DEF", "O")):
            b0, a0 = a["beta_y"], a["alpha_y"]
            g0 = (1 + a0 * a0) / b0
            phi0 = 2 * math.pi * a["mu_y"]

            def f(u):
                beta = b0 - 2 * a0 * u + g0 * u * u
                phi = phi0 + math.atan(g0 * u - a0) - math.atan(-a0)
                return math.sqrt(beta) * math.cos(math.pi * q - phi)
            total += simpson(f, 0.0, L)
        else:
            fa = math.sqrt(a["beta_y"]) * math.cos(math.pi * q - 2 * math.pi * a["mu_y"])
            fb = math.sqrt(b["beta_y"]) * math.cos(math.pi * q - 2 * math.pi * b["mu_y"])
            total += 0.5 * L * (fa + fb)
    return total


def theory(out, b_r):
    o = json.load(open(os.path.join(out, "optics.json")))
    theta = b_r / (o["p0_MeV"] * 1e6 / C)  # q B_r / p0 with p0 in eV/c: 1/m
    y = {}
    for d in ("cw", "ccw"):
        rows = twiss(os.path.join(out, f"twiss_{d}.csv"))
        q = rows[-1]["mu_y"]
        own = theta * math.sqrt(rows[0]["beta_y"]) / (2 * math.sin(math.pi * q)) * closed_orbit_integral(rows, q)
        y[d] = own if d == "cw" else -own
    return y


def naive_rate(out, b_r):
    """The vertical spin rate B_r would give a longitudinal spin without the closed orbit's
    compensation: (q/m)(G + 1/gamma) B_r (Thomas-BMT, B transverse to beta)."""
    o = json.load(open(os.path.join(out, "optics.json")))
    return QE / MP * (1.792847356 + 1 / o["gamma"]) * b_r


def metrics(out):
    m = {"points": []}
    for i, f in enumerate(FIELDS):
        s = json.load(open(os.path.join(out, "scan", "points", f"{i:03d}", "summary.json")))
        b = s["beams"]
        th = theory(out, float(f))
        sep_theory = th["cw"] - th["ccw"]
        m["points"].append({
            "b_r": float(f), "separation": s["vertical_orbit_separation"], "separation_theory": sep_theory,
            "y_cw": b["cw"]["mean_y"], "y_ccw": b["ccw"]["mean_y"], "y_cw_theory": th["cw"], "y_ccw_theory": th["ccw"],
            "cw": b["cw"]["vertical_spin_rate_mean"], "ccw": b["ccw"]["vertical_spin_rate_mean"],
            "edm_estimate": s["edm_estimate"], "sum": s["vertical_spin_rate_sum"],
            "rms_cw": b["cw"]["vertical_spin_rate_rms"], "naive": naive_rate(out, float(f)),
            "sct_cw": b["cw"]["spin_coherence_time"], "sct_ccw": b["ccw"]["spin_coherence_time"]})
    one = json.load(open(os.path.join(out, "one_particle", "summary.json")))["beams"]
    lg = json.load(open(os.path.join(out, "long", "summary.json")))
    m["long_edm_estimate"] = lg["edm_estimate"]
    m["one_particle"] = {"cw": one["cw"]["vertical_spin_rate_mean"], "ccw": one["ccw"]["vertical_spin_rate_mean"]}
    m["loop_ks"] = json.load(open(os.path.join(out, "scan", "points", "004", "summary.json")))["final_sextupole_strength"]
    m["ks_scan"] = ks_scan(out)
    m["spread"] = [spread_point(out, "sigma_scan", 0, 1890.0), spread_point(out, "ks_scan", KS.index(0.0), 1890.0),
                   spread_point(out, "sigma_scan", 1, 1890.0)]
    m["voltage"] = [spread_point(out, "voltage_scan", 0, 945.0), spread_point(out, "ks_scan", KS.index(0.0), 1890.0),
                    spread_point(out, "voltage_scan", 1, 3780.0)]
    return m


def spread_point(out, scan, i, volts):
    """One beam run at 1 nT, k_s = 0, the loop off: each beam's tracked rate against the
    prediction from the spin optics at its voltage. Every particle starts at tau = 0 on
    the closed orbit of its delta, so its synchrotron amplitude is |delta| and its
    averaged vertical rate vertical_rate + K delta^2: the beam's mean is
    vertical_rate + K <delta^2> (the first-order part averages out over the oscillation),
    with K the formula's (averaged_vertical_rate_per_delta_hat2) or the tracked one
    (tracked_averaged_...: the formula leaves out a term here, docs/theory.md)."""
    d = os.path.join(out, scan, "points", f"{i:03d}")
    s = json.load(open(os.path.join(d, "summary.json")))
    rows = list(csv.DictReader(open(os.path.join(d, "particles.csv"))))
    so = json.load(open(os.path.join(out, f"spin_optics_{volts:g}.json")))["spin"]
    r = {"volts": volts,
         "edm_estimate": s["edm_estimate"], "sum": s["vertical_spin_rate_sum"]}
    for beam in ("cw", "ccw"):
        d2 = [float(p["delta"]) ** 2 for p in rows if p["beam"] == beam]
        m2 = sum(d2) / len(d2)
        o = so[beam]
        r[beam] = s["beams"][beam]["vertical_spin_rate_mean"]
        r[beam + "_lost"] = s["beams"][beam]["lost"]
        r[beam + "_delta2"] = m2
        r[beam + "_k_formula"] = o["averaged_vertical_rate_per_delta_hat2"]
        r[beam + "_k_tracked"] = o["tracked_averaged_vertical_rate_per_delta_hat2"]
        r[beam + "_formula"] = o["vertical_rate"] + o["averaged_vertical_rate_per_delta_hat2"] * m2
        r[beam + "_predicted"] = o["vertical_rate"] + o["tracked_averaged_vertical_rate_per_delta_hat2"] * m2
        r[beam + "_formula_off"] = o["averaged_formula_off"]
    r["predicted"] = (r["cw_predicted"] - r["ccw_predicted"]) / 2
    r["formula"] = (r["cw_formula"] - r["ccw_formula"]) / 2
    r["predicted_sum"] = (r["cw_predicted"] + r["ccw_predicted"]) / 2
    return r


def ks_scan(out):
    """The false EDM (cw - ccw)/2 at 1 nT against a fixed k_s, and a straight line through
    it: a sextupole's field on an off-momentum orbit x = D delta is k_s (D delta)^2, even in
    delta and linear in k_s, so the momentum spread's even part moves linearly with k_s at
    lowest order. The line's R^2, largest residual and zero crossing."""
    ys = [json.load(open(os.path.join(out, "ks_scan", "points", f"{i:03d}", "summary.json")))["edm_estimate"]
          for i in range(len(KS))]
    n = len(KS)
    mx, my = sum(KS) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in KS)
    slope = sum((x - mx) * (y - my) for x, y in zip(KS, ys)) / sxx
    c0 = my - slope * mx
    res = [y - (c0 + slope * x) for x, y in zip(KS, ys)]
    r2 = 1 - sum(r * r for r in res) / sum((y - my) ** 2 for y in ys)
    return {"ks": list(KS), "edm_estimate": ys, "slope": slope, "at_zero": c0, "r2": r2,
            "max_residual": max(abs(r) for r in res), "residuals": res, "zero_crossing": -c0 / slope}


def table(m):
    lines = ["| B_r | separation tracked (m) | linear theory (m) | tracked/theory - 1 | cw ds_y/dt (rad/s) "
             "| ccw ds_y/dt (rad/s) | (cw - ccw)/2 (rad/s) | (cw + ccw)/2 (rad/s) | uncompensated (q/m)(G+1/gamma)B_r (rad/s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for p in m["points"]:
        rel = p["separation"] / p["separation_theory"] - 1 if p["b_r"] else float("nan")
        lines.append(f"| {p['b_r']:g} T | {p['separation']:.5e} | {p['separation_theory']:.5e} | {rel:.1e} | "
                     f"{p['cw']:.4e} | {p['ccw']:.4e} | {p['edm_estimate']:.4e} | {p['sum']:.3e} | {p['naive']:.4e} |")
    o = m["one_particle"]
    lines += ["", f"One particle at delta = 0 on its closed orbit, B_r = 1 nT: cw {o['cw']:.2e}, ccw {o['ccw']:.2e} rad/s."]
    k = m["ks_scan"]
    lines += ["", "| k_s (T/m^2), loop off, 1 nT | (cw - ccw)/2 (rad/s) | residual of the line (rad/s) |", "|---|---|---|"]
    lines += [f"| {x:g} | {y:.4e} | {r:.2e} |" for x, y, r in zip(k["ks"], k["edm_estimate"], k["residuals"])]
    lines += ["", f"Line: {k['at_zero']:.4e} + {k['slope']:.4e} k_s rad/s (R^2 = {k['r2']:.6f}), zero at "
              f"k_s = {k['zero_crossing']:.3e} T/m^2; the loop ends at k_s = {m['loop_ks']:.3e} T/m^2."]
    lines += ["", "| sigma_delta | V_RF (V) | <delta^2> | (cw - ccw)/2 tracked (rad/s) | predicted, tracked K | "
              "tracked/predicted - 1 | predicted, formula K | (cw + ccw)/2 tracked (rad/s) | predicted |",
              "|---|---|---|---|---|---|---|---|---|"]
    for p, sig in list(zip(m["spread"], SIGMAS)) + list(zip(m["voltage"], (1e-4,) * 3)):
        lines.append(f"| {sig:g} | {p['volts']:g} | {p['cw_delta2']:.4e} | {p['edm_estimate']:.4e} | {p['predicted']:.4e} | "
                     f"{p['edm_estimate'] / p['predicted'] - 1:+.4f} | {p['formula']:.4e} | {p['sum']:.3e} | "
                     f"{p['predicted_sum']:.3e} |")
    lines += ["", "K (rad/s per delta_hat^2), cw / ccw, formula and tracked: " + "; ".join(
        f"{p['volts']:g} V: {p['cw_k_formula']:.4f} / {p['ccw_k_formula']:.4f}, {p['cw_k_tracked']:.4f} / "
        f"{p['ccw_k_tracked']:.4f}" for p in m["voltage"])]
    return "\n".join(lines) + "\n"


def figure(m, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pts = [p for p in m["points"] if p["b_r"] > 0]
    b = [p["b_r"] * 1e12 for p in pts]
    fig, ax = plt.subplots(1, 4, figsize=(19, 3.8))
    ax[0].loglog(b, [p["separation"] for p in pts], "o", label="tracked (mean over the turns)")
    ax[0].loglog(b, [p["separation_theory"] for p in pts], "k-", lw=0.8, label="linear closed-orbit theory")
    ax[0].set(xlabel="B_r (pT)", ylabel="cw - ccw vertical position at s = 0 (m)")
    ax[1].loglog(b, [abs(p["cw"]) for p in pts], "o", color="C0", label="|cw ds_y/dt|")
    ax[1].loglog(b, [abs(p["ccw"]) for p in pts], "s", color="C3", mfc="none", label="|ccw ds_y/dt|")
    ax[1].loglog(b, [abs(p["sum"]) for p in pts], "^", color="C2", label="|(cw + ccw)/2|")
    ax[1].loglog(b, [abs(p["naive"]) for p in pts], "k--", lw=0.8, label="(q/m)(G + 1/gamma) B_r, uncompensated")
    ax[1].axhline(1.15e-9, color="grey", lw=0.6)
    ax[1].text(b[0], 1.5e-9, "EDM 1e-29 e cm", fontsize=7, color="grey")
    ax[1].set(xlabel="B_r (pT)", ylabel="vertical spin rate (rad/s)")
    k = m["ks_scan"]
    ks = [x * 1e3 for x in k["ks"]]
    ax[2].plot(ks, [y * 1e9 for y in k["edm_estimate"]], "o", label="(cw - ccw)/2, loop off")
    ax[2].plot(ks, [(k["at_zero"] + k["slope"] * x * 1e-3) * 1e9 for x in ks], "k-", lw=0.8,
               label=f"line, R^2 = {k['r2']:.6f}")
    ax[2].axvline(m["loop_ks"] * 1e3, color="grey", lw=0.6, ls="--")
    ax[2].text(m["loop_ks"] * 1e3, 0.5, " loop's k_s", fontsize=7, color="grey")
    ax[2].axhline(0, color="grey", lw=0.4)
    ax[2].set(xlabel="k_s (1e-3 T/m^2)", ylabel="false EDM (cw - ccw)/2 at 1 nT (1e-9 rad/s)")
    inset = ax[2].inset_axes([0.62, 0.1, 0.35, 0.3])
    inset.plot(ks, [r * 1e12 for r in k["residuals"]], "o", ms=3)
    inset.axhline(0, color="grey", lw=0.4)
    inset.set_title("residual (1e-12 rad/s)", fontsize=6)
    inset.tick_params(labelsize=5)
    sp = m["spread"]
    d2 = [q["cw_delta2"] * 1e9 for q in sp]
    ax[3].plot(d2, [q["edm_estimate"] * 1e9 for q in sp], "o", label="tracked, 1890 V (sigma 0.5, 1, 1.5e-4)")
    ax[3].plot([m["voltage"][0]["cw_delta2"] * 1e9] * 2, [q["edm_estimate"] * 1e9 for q in (m["voltage"][0], m["voltage"][2])],
               "s", mfc="none", label="tracked, 945 and 3780 V")
    line = [0.0] + d2
    k_t = 0.5 * (sp[1]["cw_k_tracked"] - sp[1]["ccw_k_tracked"]) * 1e-9
    k_f = 0.5 * (sp[1]["cw_k_formula"] - sp[1]["ccw_k_formula"]) * 1e-9
    ax[3].plot(line, [k_t * x * 1e9 for x in line], "k-", lw=0.8, label="(K_cw - K_ccw)/2 <delta^2>, tracked K")
    ax[3].plot(line, [k_f * x * 1e9 for x in line], "k--", lw=0.8, label="the same, the formula's K")
    ax[3].set(xlabel="<delta^2> (1e-9)", ylabel="false EDM (cw - ccw)/2 at 1 nT, k_s = 0 (1e-9 rad/s)")
    for a in ax:
        a.legend(fontsize=7, loc="upper left" if a in (ax[2], ax[3]) else "best")
    fig.suptitle("uniform radial field, both beams, 20 ms, launched on their closed orbits (left two: the PID beam, 74 "
                 "particles; right two: 32 particles, the loop off)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "examples"))
    from study_io import write_study
    out = sys.argv[1]
    m = metrics(out)
    write_study(out, m, table(m), lambda p: figure(m, p), "radial_field.png")
