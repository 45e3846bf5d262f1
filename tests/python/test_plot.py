"""The standard figures' fits (python/sextant/plot.py): the rate figure fits a cubic beside
the summary's quadratic and says how long its window is; a scan's zero crossing comes from
a quadratic where the points curve (a straight line through curved points gave its
crossing as the result)."""
import json
import os
import subprocess

import numpy as np
import pytest

from sextant.plot import fit_window_note, plot_dir, polyfit_r2, scan_zero_crossing

SX = os.environ.get("SEXTANT_BIN", "build/sextant")


def test_polyfit_r2_recovers_a_cubic_and_its_r2():
    x = np.linspace(-3e-4, 3e-4, 21)
    y = 1e-3 + 2.0 * x + 50.0 * x ** 2 - 4e7 * x ** 3
    c, r2, res = polyfit_r2(x, y, 3)
    assert np.allclose(c, [1e-3, 2.0, 50.0, -4e7], rtol=1e-8, atol=1e-15)
    assert r2 == pytest.approx(1.0, abs=1e-12) and np.max(np.abs(res)) < 1e-15
    _, r2q, _ = polyfit_r2(x, y, 2)
    assert r2q < 0.99  # the quadratic misses the odd part


def test_lost_particles_leave_the_fit_and_keep_their_place():
    # A lost particle's rate is NaN in particles.csv: the fit leaves it out, its residual
    # is NaN in its place (the rate figure plots residuals against every delta).
    x = np.linspace(-3e-4, 3e-4, 21)
    y = 1e-3 + 2.0 * x - 4e7 * x ** 3
    y[[3, 10]] = np.nan
    c, r2, res = polyfit_r2(x, y, 3)
    assert res.shape == x.shape and np.isnan(res[[3, 10]]).all()
    assert np.nanmax(np.abs(res)) < 1e-15 and np.allclose(c, [1e-3, 2.0, 0.0, -4e7], rtol=1e-8, atol=1e-8)


def test_a_curved_scan_crosses_zero_where_its_quadratic_does():
    x = np.linspace(0.0, 2.0, 7)
    y = (x - 1.2) * (x + 5.0)  # the line through these crosses elsewhere
    zc, model = scan_zero_crossing(x, y)
    assert model == "quadratic" and zc == pytest.approx(1.2, rel=1e-10)
    lin = np.polyfit(x, y, 1)
    assert abs(-lin[1] / lin[0] - 1.2) > 0.05
    zc, model = scan_zero_crossing(x, 3.0 * (x - 0.7) + 1e-9 * np.sin(x))
    assert model == "linear" and zc == pytest.approx(0.7, rel=1e-6)


def test_the_rate_figure_says_when_its_window_is_short():
    assert "< 10" in fit_window_note({"fit_synchrotron_periods": 5.8})
    assert "synchrotron periods" in fit_window_note({"fit_synchrotron_periods": 25.0})
    assert "< 10" not in fit_window_note({"fit_synchrotron_periods": 25.0})
    assert fit_window_note({"fit_synchrotron_periods": None}) == ""


@pytest.mark.slow  # a run and a scan drawn: the main build runs it
def test_figures_of_a_run_and_a_scan_are_drawn(tmp_path):
    run = tmp_path / "run"
    subprocess.run([SX, "run", "--set", "tracking.duration=0.002", "--set", "output.figures=false", "-o", str(run)],
                   check=True, capture_output=True)
    names = plot_dir(str(run))
    assert "spin_rate_vs_delta.png" in names and (run / "spin_rate_vs_delta.png").stat().st_size > 0
    scenario = tmp_path / "s.yaml"
    scenario.write_text("tracking:\n  duration: 0.002\n")
    scan = tmp_path / "scan"
    subprocess.run([SX, "scan", str(scenario), "--param", "ring.sextupole.strength", "--values", "-0.004:0:4",
                    "--set", "output.figures=false", "-o", str(scan)], check=True, capture_output=True)
    assert "rate_vs_param.png" in plot_dir(str(scan))
    assert json.loads((scan / "scan.json").read_text())["points"] == 4
