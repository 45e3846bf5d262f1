"""The ring.knobs value that sets a run's sextupole families at their mean over the
spin-rate fit's window (timeseries.csv ks_applied from summary.json fit_start_time on):
the setting whose predicted rates the tracked ones average to, the rates being linear in
the knobs. python3 final_knobs.py RUN_DIR"""
import csv
import json
import os
import sys


def window_mean(run):
    """[(knob, mean over the fit window)] for each family of the run in RUN_DIR."""
    s = json.load(open(os.path.join(run, "summary.json")))
    rows = [r for r in csv.DictReader(open(os.path.join(run, "timeseries.csv")))
            if float(r["time"]) >= s["fit_start_time"]]
    cols = ["ks_applied"] + [f"ks_applied_{i + 1}" for i in range(1, len(s["families"]))]
    return [(f["knob"], sum(float(r[c]) for r in rows) / len(rows)) for f, c in zip(s["families"], cols)]


if __name__ == "__main__":
    print(",".join(f"{k}={v!r}" for k, v in window_mean(sys.argv[1])))
