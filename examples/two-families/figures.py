"""The figure of examples/two-families: each loop's sextupole families against time, for
both rings (python3 figures.py OUT)."""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out = sys.argv[1]
cases = {"one": "one family", "shared": "two families, one signal", "matrix": "two families, two signals",
         "lockin": "two signals, lock-in"}
fig, axes = plt.subplots(1, 2, figsize=(11, 4))
for ax, ring in zip(axes, ("hybrid696", "pedm800")):
    for case, label in cases.items():
        run = os.path.join(out, ring, case)
        rows = list(csv.DictReader(open(os.path.join(run, "timeseries.csv"))))
        sct = json.load(open(os.path.join(run, "summary.json")))["beams"]["cw"]["spin_coherence_time"]
        t = [float(r["time"]) for r in rows]
        line, = ax.plot(t, [float(r["ks_applied"]) for r in rows], label=f"{label}: SCT {sct:.3g} s")
        if "ks_applied_2" in rows[0]:
            ax.plot(t, [float(r["ks_applied_2"]) for r in rows], ls="--", color=line.get_color())
    ax.set_title(f"{ring} (dashed: sextupole.qd)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("k_s (T/m^2)")
    ax.set_xscale("log")
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(out, "two_families.png"), dpi=110)
