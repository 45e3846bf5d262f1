"""The EDM signal on the ideal ring (docs/theory.md, "The vertical spin rate"): the vertical
spin rate of a longitudinal spin, ds_y/dt, fitted per particle free of the in-plane
precession (summary.json beams.cw.vertical_spin_rate_mean, particles.csv
vertical_spin_rate).

Analytic estimate. The EDM term of the Thomas-BMT equation in sextant's (Jackson's) sign,
dS/dt = (eta q/(2 m c)) S x (E + c beta x B), with S = s_hat and the deflectors' field
E = -E0 x_hat gives ds_y/dt = -eta q E0/(2 m c) inside the deflectors and 0 outside; the
reference speed is the same everywhere (zero potential on the design orbit), so the ring
average is the fraction f = 48 x 6.85 m / 696 m of the time spent in the deflectors:
  ds_y/dt = -f eta E0 c/(2 m c^2/e),  eta = 4 (d/e)/lambda_C,  lambda_C = hbar c/(m c^2),
E0 = p0 c beta0/(e R), R = 48 x 6.85 m/(2 pi). For d = 1e-29 e cm: -1.1502e-9 rad/s.
Run by ctest (the python test) with SEXTANT_BIN set."""
import csv
import json
import math
import os
import subprocess

import pytest

SX = os.environ.get("SEXTANT_BIN", "build/sextant")
RUN = ["--set", "tracking.duration=0.005", "--set", "output.figures=false"]
MC2 = 938.27208816e6  # proton rest energy, eV (CODATA 2018)
HBARC = 197.3269804e-15  # MeV m (CODATA 2018)
C = 299792458.0


def run(tmp_path, name, *sets, check=True):
    out = tmp_path / name
    r = subprocess.run([SX, "run", *RUN, *sets, "-o", str(out)], capture_output=True, text=True)
    if check:
        assert r.returncode == 0, r.stderr
        return json.loads((out / "summary.json").read_text()), list(csv.DictReader(open(out / "particles.csv")))
    return r


def analytic_rate(d_e_cm):
    o = json.loads(subprocess.run([SX, "optics", "--json"], check=True, capture_output=True, text=True).stdout)
    beta0 = math.sqrt(1 - 1 / o["gamma"] ** 2)
    radius = 48 * 6.85 / (2 * math.pi)
    e0 = o["p0_MeV"] * 1e6 * beta0 / radius  # V/m
    eta = 4 * d_e_cm * 1e-2 / (HBARC / (MC2 * 1e-6))
    f = 48 * 6.85 / 696.0
    return -f * eta * e0 * C / (2 * MC2)


@pytest.mark.slow  # a physics comparison over whole runs: the main build runs it
def test_ideal_ring_without_edm_has_no_vertical_rate(tmp_path):
    s, parts = run(tmp_path, "off")
    assert abs(s["beams"]["cw"]["vertical_spin_rate_mean"]) < 1e-13
    assert max(abs(float(p["vertical_spin_rate"])) for p in parts) < 1e-13


@pytest.mark.slow  # a physics comparison over whole runs: the main build runs it
def test_edm_rate_against_the_ring_average(tmp_path):
    expected = analytic_rate(1e-29)
    assert expected == pytest.approx(-1.1502e-9, rel=1e-4)
    s, parts = run(tmp_path, "edm", "--set", "species.edm=1e-29")
    got = s["beams"]["cw"]["vertical_spin_rate_mean"]
    assert abs(got / expected - 1) < 1e-3, (got, expected)
    # every particle of the beam (PID on, in-plane spin moving) sees the same rate
    rates = [float(p["vertical_spin_rate"]) for p in parts]
    assert max(abs(r / expected - 1) for r in rates) < 1e-3
    assert "edm_estimate" not in s  # one beam: no CW - CCW combination


@pytest.mark.slow
def test_edm_rate_converges_in_step_size(tmp_path):
    a, _ = run(tmp_path, "s1", "--set", "species.edm=1e-29")
    b, _ = run(tmp_path, "s2", "--set", "species.edm=1e-29", "--set", "integrator.deflector_steps=2",
               "--set", "integrator.magnet_steps=2")
    ra, rb = (x["beams"]["cw"]["vertical_spin_rate_mean"] for x in (a, b))
    assert abs(ra / rb - 1) < 1e-3, (ra, rb)


@pytest.mark.slow
def test_edm_and_eta_are_the_same_physics(tmp_path):
    eta = 4 * 1e-29 * 1e-2 / (HBARC / (MC2 * 1e-6))
    a, _ = run(tmp_path, "d", "--set", "species.edm=1e-29")
    b, _ = run(tmp_path, "eta", "--set", f"species.edm_eta={eta!r}")
    ra, rb = (x["beams"]["cw"]["vertical_spin_rate_mean"] for x in (a, b))
    assert abs(ra / rb - 1) < 1e-9
    r = run(tmp_path, "both", "--set", "species.edm=1e-29", "--set", "species.edm_eta=1e-14", check=False)
    assert r.returncode == 2 and "species.edm" in r.stderr and "set one of them" in r.stderr
