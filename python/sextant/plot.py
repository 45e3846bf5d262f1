#!/usr/bin/python3
"""Standard figures of a sextant run or scan directory (PNG, matplotlib).

Usage: /usr/bin/python3 python/sextant/plot.py DIR      (what `sextant plot DIR` runs)
       from sextant.plot import plot_dir; plot_dir("DIR")

Run directory:  spin_rate_vs_delta.png (the rates with the summary's quadratic and a cubic
                fit, their R^2, the cubic's residuals, the fit window in synchrotron
                periods), mean_sx.png, polarization.png, sx_per_particle.png
                (needs run.h5 and python3-h5py), ks.png (controlled runs); time in ms, in s
                for runs of over 10 s
Scan directory: rate_vs_param.png (the linear fit of scan.json and a quadratic, with their
                R^2; the zero crossing of the quadratic where the points curve),
                rate_vs_delta_points.png (each point's rates vs delta)
Signs: sextant's s_x points radially outward (Jackson's T-BMT sign); the paper's values
compare as printed (docs/theory.md, "Reading the paper's signs").
Figures are in sextant's signs; the axis labels say so.
"""
import csv
import json
import os
import sys

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_dir", "plot_run", "plot_scan", "read_csv", "polyfit_r2", "scan_zero_crossing", "fit_window_note"]


def polyfit_r2(x, y, degree):
    """Least-squares polynomial of `degree` through (x, y): (coefficients, lowest order
    first; R^2; residuals). The figures fit the function the physics gives: a particle's
    rate, averaged over a window of a non-integer number of synchrotron periods, is a
    smooth function of its delta whose odd part does not average away, so a cubic is the
    lowest order that follows it (the summary's quadratic is drawn beside it); a scan's
    rate is smooth in the knob, linear to first order, and its curvature shows in a
    quadratic. The residuals are one per point, NaN where x or y is not finite (a lost
    particle), so they plot against x as given."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.isfinite(x) & np.isfinite(y)
    residuals = np.full(x.shape, np.nan)
    x, y = x[keep], y[keep]
    if x.size <= degree:
        return None, float("nan"), residuals
    scale = max(np.max(np.abs(x)), 1e-300)
    c = np.polynomial.polynomial.polyfit(x / scale, y, degree)
    res = y - np.polynomial.polynomial.polyval(x / scale, c)
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / ss if ss > 0 else 1.0
    residuals[keep] = res
    return c / scale ** np.arange(degree + 1), r2, residuals


def fit_window_note(summary):
    """What the rate figure says of its fit window: its length in synchrotron periods and,
    under 10, why its rates keep part of the oscillation (the run warns of it too)."""
    periods = summary.get("fit_synchrotron_periods")
    if periods is None:
        return ""
    note = f"; fit window {periods:.3g} synchrotron periods"
    if periods < 10:
        note += " (< 10: each rate keeps part of its synchrotron oscillation, within spin_rate_error)"
    return note


def scan_zero_crossing(x, y):
    """(value, model) of a scan's zero crossing: the quadratic's root nearest the data when
    a quadratic fits visibly better than the line (R^2 closer to 1 by a factor of 10 in
    1 - R^2) and has a real root within the scanned range widened by its span, else the
    line's; (None, None) without a crossing."""
    lin, r2l, _ = polyfit_r2(x, y, 1)
    quad, r2q, _ = polyfit_r2(x, y, 2) if len(x) >= 4 else (None, float("nan"), None)
    lo, hi = float(np.min(x)), float(np.max(x))
    if quad is not None and (1 - r2q) * 10 < (1 - r2l) and quad[2] != 0:
        roots = [r.real for r in np.roots(quad[::-1]) if abs(r.imag) < 1e-12 * max(1.0, abs(r.real))]
        roots = [r for r in roots if lo - (hi - lo) <= r <= hi + (hi - lo)]
        if roots:
            mid = 0.5 * (lo + hi)
            return min(roots, key=lambda r: abs(r - mid)), "quadratic"
    if lin is not None and lin[1] != 0:
        return -lin[0] / lin[1], "linear"
    return None, None


def _value(text):
    try:
        return float(text)
    except ValueError:
        return text


def read_csv(path):
    """A CSV file as a dict of column name -> list of values (numbers where possible)."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: [_value(r[k]) for r in rows] for k in rows[0]}


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return os.path.basename(path)


def _time_axis(t_max):
    """(scale, label) of a time axis: ms up to 10 s of storage, s beyond."""
    return (1.0, "t [s]") if t_max > 10.0 else (1e3, "t [ms]")


def plot_run(run_dir):
    """Figures of one run directory; returns the file names written."""
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    out = []
    p = read_csv(os.path.join(run_dir, "particles.csv"))
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(6, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    d = [x * 1e4 for x in p["delta"]]
    ax.plot(d, [r * 1e3 for r in p["spin_rate"]], "o", ms=4, label="particles")
    c = summary.get("rate_vs_delta")
    cubic, r2c, res = polyfit_r2(p["delta"], p["spin_rate"], 3)
    if c and len(d) > 2:
        lo, hi = min(p["delta"]), max(p["delta"])
        xs = np.linspace(lo, hi, 101)
        r2q = c.get("r2")
        ax.plot(xs * 1e4, 1e3 * (c["c0"] + c["slope"] * xs + c["curvature"] * xs * xs), "-", lw=1,
                label="quadratic (summary.json)" + (f", R$^2$ = {r2q:.4f}" if r2q is not None else ""))
        if cubic is not None:
            ax.plot(xs * 1e4, 1e3 * np.polynomial.polynomial.polyval(xs, cubic), "--", lw=1,
                    label=f"cubic, R$^2$ = {r2c:.4f}")
            axr.plot(d, res * 1e3, "o", ms=3)
        ax.legend(fontsize=8)
    axr.axhline(0, color="k", lw=0.5)
    axr.set_ylabel("cubic\nresidual", fontsize=8)
    axr.set_xlabel(r"$\Delta p/p_0$ [$10^{-4}$]")
    axr.grid(alpha=0.3)
    ax.set_ylabel(r"$d\theta/dt$ [mrad/s] ($\theta$ = atan2($s_x$, $s_s$), $s_x$ outward)")
    window = fit_window_note(summary)
    ax.set_title(f"mean {summary['spin_rate_mean']:.3g} rad/s, rms {summary['spin_rate_rms']:.3g} rad/s "
                 f"({summary.get('rate_fit', 'linear')} fit){window}", fontsize=8, wrap=True)
    ax.grid(alpha=0.3)
    out.append(_save(fig, os.path.join(run_dir, "spin_rate_vs_delta.png")))

    t = read_csv(os.path.join(run_dir, "timeseries.csv"))
    if t:
        fig, ax = plt.subplots(figsize=(6, 4))
        scale, tlabel = _time_axis(max(t["time"]))
        ms = [x * scale for x in t["time"]]
        ax.plot(ms, [s * 1e6 for s in t["mean_sx"]], lw=1, zorder=3, label=r"$\langle s_x\rangle$ per period")
        if "window_sx" in t and t["window_sx"] != t["mean_sx"]:
            ax.plot(ms, [s * 1e6 for s in t["window_sx"]], lw=1.2, zorder=4, label="polarimeter window (cumulative)")
        if any(v != 0 for v in t["noise"]):
            # Behind the lines (a long run has thousands of readings).
            ax.plot(ms, [s * 1e6 for s in t["measured_sx"]], ".", ms=2 if len(ms) < 2000 else 1, alpha=0.5,
                    zorder=2, label="measured (with noise)")
        ax.set_xlabel(tlabel)
        ax.set_ylabel(r"$\langle s_x \rangle$ [$\mu$rad] ($s_x$ outward)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        out.append(_save(fig, os.path.join(run_dir, "mean_sx.png")))
        if "polarization" in t:
            # The beam's polarization |<s>| and its in-plane part at each sample: what the
            # spread of the particles' precession rates (the spin coherence time) costs.
            fig, ax = plt.subplots(figsize=(6, 4))
            loss = [1.0 - v for v in t["polarization"]]
            ax.plot(ms, loss, lw=1, label=r"$1 - |\langle \vec s\rangle|$")
            if "inplane_polarization" in t:
                ax.plot(ms, [1.0 - v for v in t["inplane_polarization"]], lw=1, ls="--",
                        label=r"$1 - |\langle (s_x, s_s)\rangle|$")
            if any(v > 0 for v in loss):
                ax.set_yscale("log")
            ax.set_xlabel(tlabel)
            ax.set_ylabel("depolarization")
            pol, sct = summary.get("polarization"), summary.get("spin_coherence_time")
            if isinstance(pol, float) and isinstance(sct, float):
                ax.set_title(f"final polarization {pol:.6f}, spin coherence time {sct:.3g} s", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            out.append(_save(fig, os.path.join(run_dir, "polarization.png")))
        if summary.get("pid_enabled"):
            fig, ax = plt.subplots(figsize=(6, 4))
            ax.plot(ms, [k * 1e3 for k in t["ks_set"]], lw=1, label="set")
            ax.plot(ms, [k * 1e3 for k in t["ks_applied"]], lw=1, ls="--", label="applied")
            ax.set_xlabel(tlabel)
            ax.set_ylabel(r"$k_s$ [$10^{-3}$ T/m$^2$] (sextant sign)")
            ax.set_title(f"final k_s = {summary['final_sextupole_strength']:.5g} T/m^2", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            out.append(_save(fig, os.path.join(run_dir, "ks.png")))

    h5 = os.path.join(run_dir, "run.h5")
    if os.path.exists(h5):
        try:
            import h5py
        except ImportError:
            h5py = None
            print("note: python3-h5py missing: no sx_per_particle.png", file=sys.stderr)
        if h5py is not None:
            with h5py.File(h5, "r") as f:
                if "particles/sx" in f:
                    turns = f["particles/turns"][:]
                    sx = f["particles/sx"][:]
                    d0 = f["particles/delta0"][:]
                    T = f.attrs["revolution_period"]
                    fig, ax = plt.subplots(figsize=(6, 4))
                    scale, tlabel = _time_axis(float(turns[-1]) * T if len(turns) else 0.0)
                    cmap = plt.get_cmap("coolwarm")
                    span = max(abs(d0).max(), 1e-30)
                    step = max(1, sx.shape[0] // 2000)
                    for i in range(sx.shape[1]):
                        ax.plot(turns[::step] * T * scale, sx[::step, i] * 1e3, lw=0.6,
                                color=cmap(0.5 + 0.5 * d0[i] / span))
                    ax.set_xlabel(tlabel)
                    ax.set_ylabel(r"$s_x$ [mrad] ($s_x$ outward); colour: $\Delta p/p_0$")
                    ax.grid(alpha=0.3)
                    out.append(_save(fig, os.path.join(run_dir, "sx_per_particle.png")))
    return out


def plot_scan(scan_dir):
    """Figures of a scan directory; returns the file names written."""
    meta = json.load(open(os.path.join(scan_dir, "scan.json")))
    key = meta.get("column", meta["parameter"])
    s = read_csv(os.path.join(scan_dir, "scan.csv"))
    out = []
    fig, ax = plt.subplots(figsize=(6, 4))
    x = s[key]
    ax.errorbar(x, [v * 1e3 for v in s["spin_rate_mean"]], yerr=[v * 1e3 for v in s["spin_rate_rms"]], fmt="o",
                ms=4, capsize=2, label="beam mean (bars: rms over particles)")
    f = meta["fit"]
    lo, hi = min(x), max(x)
    ax.plot([lo, hi], [1e3 * (f["intercept"] + f["slope"] * v) for v in (lo, hi)], "-", lw=1,
            label=f"linear fit (scan.json), R$^2$ = {f['r2']:.4f}")
    quad, r2q, _ = polyfit_r2(x, s["spin_rate_mean"], 2) if len(x) >= 4 else (None, None, None)
    if quad is not None:
        xs = np.linspace(lo, hi, 101)
        ax.plot(xs, 1e3 * np.polynomial.polynomial.polyval(xs, quad), "--", lw=1,
                label=f"quadratic fit, R$^2$ = {r2q:.4f}")
    zc, model = scan_zero_crossing(x, s["spin_rate_mean"])
    if zc is not None:
        ax.axvline(zc, color="gray", lw=0.8, ls=":")
        ax.set_title(f"zero crossing ({model} fit) at {key} = {zc:.5g}", fontsize=9)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(key)
    ax.set_ylabel(r"$d\theta/dt$ [mrad/s] ($s_x$ outward)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    out.append(_save(fig, os.path.join(scan_dir, "rate_vs_param.png")))
    pts = os.path.join(scan_dir, "points")
    if os.path.isdir(pts):
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, val in zip(sorted(os.listdir(pts)), x):
            p = read_csv(os.path.join(pts, name, "particles.csv"))
            ax.plot([d * 1e4 for d in p["delta"]], [r * 1e3 for r in p["spin_rate"]], "o-", ms=2, lw=0.7,
                    label=f"{val:.4g}")
        ax.set_xlabel(r"$\Delta p/p_0$ [$10^{-4}$]")
        ax.set_ylabel(r"$d\theta/dt$ [mrad/s] ($s_x$ outward)")
        ax.legend(title=key, fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        out.append(_save(fig, os.path.join(scan_dir, "rate_vs_delta_points.png")))
    return out


def plot_dir(path):
    """Figures of a run or scan directory (decided by scan.json / summary.json)."""
    if os.path.exists(os.path.join(path, "scan.json")):
        return plot_scan(path)
    if os.path.exists(os.path.join(path, "summary.json")):
        return plot_run(path)
    raise FileNotFoundError(f"{path}: neither a run directory (summary.json) nor a scan directory (scan.json)")


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        files = plot_dir(argv[1])
    except (FileNotFoundError, KeyError, json.JSONDecodeError) as e:
        print(f"sextant plot: error: {e}", file=sys.stderr)
        return 2
    print(f"figures in {argv[1]}/: {', '.join(files)}")
    return 0


def cli():
    """The `sextant-plot DIR` console script (pip install)."""
    sys.exit(main(sys.argv))


if __name__ == "__main__":
    sys.exit(main(sys.argv))
