#!/usr/bin/python3
"""Table 1 and fig. 5 of the paper beside sextant's: rate changes from the optimum at
delta = 0, 1e-4, 2e-4, from each run's quadratic fit of the per-particle rates.
Usage: table.py OUT_DIR GRADIENT_FOR_QX"""
import json
import os
import sys

# The package as built (with its C++ module) by the README's set-up.
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "build", "python"))
from sextant.plot import plt, read_csv  # noqa: E402

out, gq = sys.argv[1], float(sys.argv[2])
cases = [("ks_plus_1pct", "k_s x 1.01", ("negligible", "-0.2", "-0.7")),
         ("kq_minus_0p1pct", "k_q x 0.999 (Q_x -0.0063 %)", ("", "", "")),
         ("qx_minus_0p1pct", f"Q_x x 0.999 (k_q = {gq:.6f} T/m)", ("negligible", "-0.3", "-1")),
         ("rf_plus_1ppb", "RF frequency +1 ppb", ("all rates much higher", "", ""))]


def fit(name):
    return json.load(open(os.path.join(out, name, "summary.json")))["rate_vs_delta"]


def at(c, d):
    return c["c0"] + c["slope"] * d + c["curvature"] * d * d


base = fit("optimum")
lines = ["| change | paper (delta = 0 / 1e-4 / 2e-4), mrad/s | sextant (delta = 0 / 1e-4 / 2e-4), mrad/s |",
         "|---|---|---|"]
for name, label, paper in cases:
    c = fit(name)
    ours = " / ".join(f"{1e3 * (at(c, d) - at(base, d)):+.3f}" for d in (0.0, 1e-4, 2e-4))
    lines.append(f"| {label} | {' / '.join(p for p in paper if p) or '-'} | {ours} |")
table = "\n".join(lines)
print(table)
open(os.path.join(out, "table.md"), "w").write(table + "\n")
fig, ax = plt.subplots(figsize=(6, 4))
for name, label in [("optimum", "optimum k_s")] + [(n, lab) for n, lab, _ in cases]:
    p = read_csv(os.path.join(out, name, "particles.csv"))
    ax.plot([d * 1e4 for d in p["delta"]], [r * 1e3 for r in p["spin_rate"]], "o-", ms=2, lw=0.7, label=label)
ax.set_xlabel(r"$\Delta p/p_0$ [$10^{-4}$]")
ax.set_ylabel(r"$d\theta/dt$ [mrad/s] ($s_x$ outward)")
ax.grid(alpha=0.3)
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(os.path.join(out, "sensitivity.png"), dpi=110)
print(f"figure: {out}/sensitivity.png")
