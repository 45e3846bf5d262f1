"""The README's tables of the full fill from the run.sh output: python3 check.py OUT

The README has the numbers of two runs of the same fill: its first 20 s (what ctest
runs, stopped and resumed on the way) and the whole 1000 s (run.sh without arguments,
half an hour). This asserts the table of whichever of them OUT holds."""
import csv
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
from readme_check import check, done, out_dir, require, summary, timeseries  # noqa: E402

# storage (s) -> the README's numbers
TABLES = {
    1000: {"updates": "20000", "turns": "257743585", "ks": "-0.00160711", "ks_mean": "-0.0016483",
           "ks_lo": "-0.00190", "ks_hi": "-0.00138", "sx_mean": "2.74", "drift": "1.3e-9",
           "mean": "-2.0e-7", "rms": "1.70e-2", "sct": "5.9e4", "pol": "0.999930", "outer": "2.0e-5"},
    20: {"outer": "1.2e-6", "updates": "400", "turns": "5154872", "ks": "-0.00172830", "ks_mean": "-0.0016488",
         "ks_lo": "-0.00178", "ks_hi": "-0.00147", "sx_mean": "2.75", "drift": "-1.4e-6",
         "mean": "-1.4e-3", "rms": "1.08e-2", "sct": "9.3e4", "pol": "0.999963"},
}

s = summary()
storage = round(s["duration"])
if storage not in TABLES:
    sys.exit(f"check.py: the README has numbers for {sorted(TABLES)} s of storage; {out_dir()} holds {storage} s")
want = TABLES[storage]
ts = timeseries()
half = len(ts["time"]) // 2
ks2, sx2 = ts["ks_applied"][half:], ts["mean_sx"][half:]
name = f"{storage} s"
require(f"{name}: complete", s["complete"] and not s["interrupted"])
check(f"{name}: turns", s["turns"], want["turns"])
check(f"{name}: updates", len(ts["time"]), want["updates"])
check(f"{name}: final k_s (T/m^2)", s["final_sextupole_strength"], want["ks"])
check(f"{name}: mean k_s over the second half (T/m^2)", sum(ks2) / len(ks2), want["ks_mean"])
check(f"{name}: lowest k_s over the second half (T/m^2)", min(ks2), want["ks_lo"])
check(f"{name}: highest k_s over the second half (T/m^2)", max(ks2), want["ks_hi"])
check(f"{name}: mean <s_x> over the second half (mrad)", sum(sx2) / len(sx2), want["sx_mean"], 1e3)
check(f"{name}: d<s_x>/dt over the fit window (rad/s)", s["sx_drift"], want["drift"])
check(f"{name}: rate mean (mrad/s)", s["spin_rate_mean"], want["mean"], 1e3)
check(f"{name}: rate rms (mrad/s)", s["spin_rate_rms"], want["rms"], 1e3)
check(f"{name}: spin coherence time (s)", s["spin_coherence_time"], want["sct"])
check(f"{name}: final polarization", s["polarization"], want["pol"])
check(f"{name}: k_s after 3 updates (T/m^2)", ts["ks_applied"][2], "-0.00166")
# The outer particles' rates about a smooth curve in delta (a quartic through them).
rows = list(csv.DictReader(open(os.path.join(out_dir(), "particles.csv"))))
delta = np.array([float(r["delta"]) for r in rows])
rate = np.array([float(r["spin_rate"]) for r in rows])
outer = np.abs(delta) >= 1e-4
resid = rate[outer] - np.polyval(np.polyfit(delta[outer], rate[outer], 4), delta[outer])
check(f"{name}: scatter of the rates for |delta| >= 1e-4 (rad/s)", resid.std(), want["outer"])
if storage == 1000:
    n = len(ts["time"])
    for q in range(4):
        block = ts["ks_applied"][q * n // 4:(q + 1) * n // 4]
        check(f"{name}: mean k_s over quarter {q + 1} (T/m^2)", sum(block) / len(block), "-0.0016483", tol=2e-7,
              why="the README's -0.0016483 +- 0.0000002")
    ks2a = np.array(ks2)
    check(f"{name}: rms of k_s over the second half (T/m^2)", ks2a.std(), "6.9e-5")
    t = np.array(ts["time"])
    loss = 1.0 - np.array(ts["polarization"])
    check(f"{name}: depolarization in the first 5 s", loss[t < 5].mean(), "4.4e-5")
    check(f"{name}: depolarization at the end", loss[-1], "1.1e-4")
    with h5py.File(os.path.join(out_dir(), "run.h5"), "r") as f:
        x, dl, d0 = f["particles/x"][:], f["particles/delta"][:], f["particles/delta0"][:]
        sx = f["particles/sx"][:]
    big = np.abs(d0) > 5e-5
    require(f"{name}: 1000 records", x.shape[0] == 1000, str(x.shape))
    check(f"{name}: particles with |delta| > 5e-5", int(big.sum()), "44")
    rx = np.abs(x[750:]).max(0)[big] / np.abs(x[1:250]).max(0)[big]
    rd = np.abs(dl[750:]).max(0)[big] / np.abs(dl[1:250]).max(0)[big]
    check(f"{name}: largest |x|, last over first quarter, lowest", rx.min(), "0.974")
    check(f"{name}: largest |x|, last over first quarter, highest", rx.max(), "1.019")
    check(f"{name}: largest |x|, last over first quarter, median", float(np.median(rx)), "0.9993")
    check(f"{name}: largest |delta|, last over first quarter, lowest", rd.min(), "0.992")
    check(f"{name}: largest |delta|, last over first quarter, highest", rd.max(), "1.003")
    ends = [int(np.argmin(d0)), int(np.argmax(d0))]
    check(f"{name}: s_x excursion of the outermost particles, first 100 s (mrad)",
          max((sx[1:101, i].max() - sx[1:101, i].min()) / 2 for i in ends), "29", 1e3)
require(f"{name}: no particle lost", s["lost"] == 0, str(s["lost"]))
require(f"{name}: every step converged",
        all(v == 0 for v in s["numerics"].values()) and all(v == 0 for v in s["map"]["build_numerics"].values()),
        str(s["numerics"]))
# One set of maps per start (a resumed run's counts cover the whole run, the resume's own
# build included), never rebuilt.
require(f"{name}: one set of maps per start, never rebuilt",
        (s["map"]["builds"] == 1 or ("resumed_from_turn" in s and s["map"]["builds"] >= 2))
        and s["map"]["rebuilds_knob"] == 0 and s["map"]["rebuilds_ring"] == 0, str(s["map"]))
done()
