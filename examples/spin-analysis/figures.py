"""The figures of examples/spin-analysis from run.sh's outputs: python3 figures.py OUT
(writes OUT/spin_analysis.png: the predicted SCT over the two families' plane along the
optimiser's path, and predicted against tracked SCT at every setting)."""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out = sys.argv[1]
one = json.load(open(os.path.join(out, "one_family.json")))
two = json.load(open(os.path.join(out, "two_families.json")))
fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
qf = [h["knobs"][0] * 1e3 for h in two["history"]]
qd = [h["knobs"][1] * 1e3 for h in two["history"]]
sct = [h["predicted_spin_coherence_time"] for h in two["history"]]
a.plot(qf, qd, "-", color="0.7", lw=0.8)
p = a.scatter(qf, qd, c=sct, cmap="viridis", norm=matplotlib.colors.LogNorm(), s=18, zorder=3)
fig.colorbar(p, ax=a, label="predicted SCT (s)")
k1 = one["knobs"][0]["optimum"] * 1e3
lim = [min(qf + qd) - 0.5, max(qf + qd) + 0.5]
a.plot(lim, lim, "k--", lw=0.8, label="one family (qf = qd = k_s)")
a.plot([k1], [k1], "rs", label=f"one-family optimum {one['optimum']['predicted_spin_coherence_time']:.0f} s")
k2 = [k["optimum"] * 1e3 for k in two["knobs"]]
a.plot([k2[0]], [k2[1]], "r*", ms=12, label=f"two-family optimum {two['optimum']['predicted_spin_coherence_time']:.0f} s")
a.set_xlabel("sextupole.qf (1e-3 T/m^2)")
a.set_ylabel("sextupole.qd (1e-3 T/m^2)")
a.set_title(f"the minimiser's {two['evaluations']} evaluations (BOBYQA)", fontsize=9)
a.legend(fontsize=7)
labels, pred, track = [], [], []
for ks in ("-0.003", "-0.0014", "0"):
    labels.append(f"k_s {ks}")
    pred.append(json.load(open(os.path.join(out, f"predicted_{ks}.json")))["spin"]["cw"]["predicted_spin_coherence_time"])
import csv  # noqa: E402

for r in csv.DictReader(open(os.path.join(out, "scan", "scan.csv"))):
    track.append(float(r["spin_coherence_time"]))
for name, o in (("one family", one), ("two families", two)):
    labels.append(name + "\noptimum")
    pred.append(o["optimum"]["predicted_spin_coherence_time"])
    track.append(o["confirm"]["spin_coherence_time"])
x = range(len(labels))
b.bar([i - 0.2 for i in x], pred, 0.4, label="predicted (spin optics)")
b.bar([i + 0.2 for i in x], track, 0.4, label="tracked (20 ms, element mode)")
b.set_yscale("log")
b.set_xticks(list(x))
b.set_xticklabels(labels, fontsize=7)
b.set_ylabel("spin coherence time (s)")
b.legend(fontsize=8)
b.set_title("emittances 1e-7 m rad (x and y), sigma_delta 1e-4", fontsize=9)
fig.tight_layout()
fig.savefig(os.path.join(out, "spin_analysis.png"), dpi=110)
print(os.path.join(out, "spin_analysis.png"))
