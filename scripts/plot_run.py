#!/usr/bin/python3
"""Figures of a sextant run directory: per-particle spin rate vs delta, and <s_x>(t).

Usage: /usr/bin/python3 scripts/plot_run.py RUN_DIR
Sign convention: our s_x points radially outward (the paper's points inward).
"""
import csv
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _value(text):
    try:
        return float(text)
    except ValueError:
        return text


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: [_value(r[k]) for r in rows] for k in rows[0]} if rows else {}


def main(run_dir):
    summary = json.load(open(f"{run_dir}/summary.json"))
    p = read_csv(f"{run_dir}/particles.csv")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([d * 1e4 for d in p["delta"]], [r * 1e3 for r in p["spin_rate"]], "o", ms=4)
    ax.set_xlabel(r"$\Delta p/p_0$ [$10^{-4}$]")
    ax.set_ylabel(r"$d\theta/dt$ [mrad/s]  ($\theta$ = atan2($s_x$, $s_s$))")
    ax.set_title(f"spin rate per particle, {summary['turns']} turns; mean {summary['spin_rate_mean']:.3g} rad/s")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(f"{run_dir}/spin_rate_vs_delta.png", dpi=120)
    t = read_csv(f"{run_dir}/timeseries.csv")
    if t:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([x * 1e3 for x in t["time"]], [s * 1e6 for s in t["mean_sx"]])
        ax.set_xlabel("t [ms]")
        ax.set_ylabel(r"$\langle s_x \rangle$ [$\mu$rad] (outward)")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(f"{run_dir}/mean_sx.png", dpi=120)
    print(f"figures in {run_dir}/: spin_rate_vs_delta.png, mean_sx.png")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
