"""Two beams (beam.direction = cw | ccw | both; docs/theory.md, "Two beams"): the
counter-clockwise beam sees the ring reversed, with the magnetic forces reversed and the
electric ones as they are, and every result is reported in the lab frame (y, s_y up).

What fixes the expected values:
- an EDM turns same-helicity spins of the two beams vertically in opposite senses, so
  CW = -CCW = the ring-average estimate of test_edm.py (-1.1502e-9 rad/s for 1e-29 e cm),
  and edm_estimate = (CW - CCW)/2 equals it;
- a uniform radial field pushes the beams apart vertically (the Lorentz force on the
  reversed velocity is reversed): the tracked separation is the difference of the two
  closed orbits that `sextant optics` finds for each direction;
- a vertical field (B_y) turns the in-plane spins of the two beams in opposite senses;
- the beams are independent: with the polarimeter on one beam, that beam's results are
  bit for bit those of a run that stores it alone, on any thread count.
Run by ctest (the python test) with SEXTANT_BIN set."""
import csv
import json
import os
import subprocess

import pytest

from test_edm import analytic_rate

SX = os.environ.get("SEXTANT_BIN", "build/sextant")
RUN = ["--set", "tracking.duration=0.005", "--set", "output.figures=false"]


def run(tmp_path, name, *sets, check=True):
    out = tmp_path / name
    r = subprocess.run([SX, "run", "-q", *RUN, *sets, "-o", str(out)], capture_output=True, text=True)
    if not check:
        return r
    assert r.returncode == 0, r.stderr
    return json.loads((out / "summary.json").read_text()), list(csv.DictReader(open(out / "particles.csv")))


def rows(parts, beam):
    keep = ["delta", "spin_rate", "sx_rate", "sx", "sy", "ss", "vertical_spin_rate", "lost_turn"]
    return [[p[k] for k in keep] for p in parts if p["beam"] == beam]


@pytest.mark.slow
def test_edm_gives_opposite_vertical_rates(tmp_path):
    expected = analytic_rate(1e-29)
    s, parts = run(tmp_path, "edm", "--set", "beam.direction=both", "--set", "species.edm=1e-29")
    cw, ccw = s["beams"]["cw"]["vertical_spin_rate_mean"], s["beams"]["ccw"]["vertical_spin_rate_mean"]
    assert abs(cw / expected - 1) < 1e-3, (cw, expected)
    assert abs(-ccw / expected - 1) < 1e-3, (ccw, expected)
    assert abs(s["edm_estimate"] / expected - 1) < 1e-3
    assert abs(s["vertical_spin_rate_sum"]) < 1e-6 * abs(expected)
    assert len(rows(parts, "cw")) == len(rows(parts, "ccw")) == 74
    assert s["beams"]["cw"]["particles"] == s["beams"]["ccw"]["particles"] == 74
    assert s["vertical_orbit_separation"] == 0.0
    assert s["complete"]


@pytest.mark.slow
def test_ideal_ring_both_beams_no_vertical_rate(tmp_path):
    s, parts = run(tmp_path, "off", "--set", "beam.direction=both")
    for b in ("cw", "ccw"):
        assert abs(s["beams"][b]["vertical_spin_rate_mean"]) < 1e-13
    assert max(abs(float(p["vertical_spin_rate"])) for p in parts) < 1e-13


@pytest.mark.slow
def test_radial_field_separation_is_the_two_closed_orbits(tmp_path):
    sets = ["--set", "ring.imperfections.radial_field=1e-10"]
    s, _ = run(tmp_path, "br", "--set", "beam.direction=both", "--set", "beam.launch=closed_orbit",
               "--set", "control.pid.enabled=false", *sets)
    y = {}
    for d in ("cw", "ccw"):
        o = subprocess.run([SX, "optics", "--json", "--set", "beam.direction=" + d, *sets], check=True,
                           capture_output=True, text=True)
        y[d] = json.loads(o.stdout)["closed_orbit"]["y0"]
    assert y["cw"] > 0 > y["ccw"]
    expected = y["cw"] - y["ccw"]
    assert abs(s["vertical_orbit_separation"] / expected - 1) < 1e-4, (s["vertical_orbit_separation"], expected)
    assert abs(s["beams"]["cw"]["mean_y"] / y["cw"] - 1) < 1e-4


def test_vertical_field_turns_the_beams_oppositely(tmp_path):
    base = ["--set", "beam.direction=both", "--set", "beam.particles=1", "--set", "beam.momentum.delta=0",
            "--set", "ring.rf.enabled=false", "--set", "control.pid.enabled=false", "--set", "beam.launch=closed_orbit"]
    s0, _ = run(tmp_path, "b0", *base)
    s1, _ = run(tmp_path, "b1", *base, "--set", "ring.imperfections.vertical_field=1e-9")
    d = {b: s1["beams"][b]["spin_rate_mean"] - s0["beams"][b]["spin_rate_mean"] for b in ("cw", "ccw")}
    assert abs(d["cw"]) > 1e-3  # rad/s per nT: far above the fit's resolution
    assert abs(d["ccw"] / d["cw"] + 1) < 1e-2, d


@pytest.mark.slow
def test_each_beam_as_if_alone(tmp_path):
    # The polarimeter on one beam: that beam is the run it would be alone, bit for bit.
    _, both = run(tmp_path, "both_cw", "--set", "beam.direction=both")
    _, cw = run(tmp_path, "cw", "--set", "beam.direction=cw")
    assert rows(both, "cw") == rows(cw, "cw")
    _, both2 = run(tmp_path, "both_ccw", "--set", "beam.direction=both", "--set", "control.polarimeter.beam=ccw")
    _, ccw = run(tmp_path, "ccw", "--set", "beam.direction=ccw")
    assert rows(both2, "ccw") == rows(ccw, "ccw")
    assert rows(both2, "ccw") != rows(both, "ccw")  # another loop drove the sextupoles
    # Threads: one and two give the same bits.
    _, one = run(tmp_path, "one", "--set", "beam.direction=both", "--set", "control.polarimeter.beam=mean",
                 "--set", "tracking.threads=1")
    _, two = run(tmp_path, "two", "--set", "beam.direction=both", "--set", "control.polarimeter.beam=mean",
                 "--set", "tracking.threads=2")
    assert one == two


def test_polarimeter_must_read_a_stored_beam(tmp_path):
    for d, p in (("cw", "ccw"), ("ccw", "cw"), ("cw", "mean")):
        r = run(tmp_path, "bad_" + d + p, "--set", "beam.direction=" + d, "--set", "control.polarimeter.beam=" + p,
                check=False)
        assert r.returncode == 2, r.stderr
        assert "control.polarimeter.beam" in r.stderr


def test_exports_refuse_what_they_cannot_write(tmp_path):
    for fmt in ("pals", "bmad", "madx"):
        r = subprocess.run([SX, "lattice", "export", "--format", fmt, "-o", str(tmp_path / ("x." + fmt)),
                            "--set", "ring.errors.quadrupole.dy_rms=1e-6"], capture_output=True, text=True)
        assert r.returncode == 2 and "does not write" in r.stderr, r.stderr
        assert not (tmp_path / ("x." + fmt)).exists()


@pytest.mark.slow
def test_python_run_reports_both_beams():
    import sextant
    r = sextant.run(set={"tracking.duration": 2e-3, "output.figures": False, "beam.direction": "both",
                         "species.edm": 1e-29, "ring.imperfections.radial_field": 1e-10,
                         "beam.launch": "closed_orbit"}, with_progress=False)
    b = r.beams
    assert set(b) == {"cw", "ccw"}
    assert r.edm_estimate == pytest.approx(0.5 * (b["cw"]["vertical_spin_rate_mean"] - b["ccw"]["vertical_spin_rate_mean"]))
    assert r.vertical_orbit_separation == pytest.approx(b["cw"]["mean_y"] - b["ccw"]["mean_y"])
    assert b["cw"]["mean_y"] > 0 > b["ccw"]["mean_y"]


def _cs_integral(rows, q, weight):
    """Integral of weight(element) sqrt(beta_y) cos(pi Q - 2 pi mu_y) ds (Courant-Snyder closed
    orbit of distributed vertical kicks): exact beta and phase in the vertically drift-like
    deflectors and drifts (Simpson), the trapezoid in the short quadrupoles."""
    import math
    total = 0.0
    for k, (a, b) in enumerate(zip(rows[:-1], rows[1:])):
        L = b["s"] - a["s"]
        if L <= 0:
            continue
        w = weight(k + 1, a["s"] + 0.5 * L)
        if b["name"].startswith(("DEF", "O")):
            b0, a0 = a["beta_y"], a["alpha_y"]
            g0 = (1 + a0 * a0) / b0
            n = 100
            h = L / n

            def f(u):
                phi = 2 * math.pi * a["mu_y"] + math.atan(g0 * u - a0) - math.atan(-a0)
                return math.sqrt(b0 - 2 * a0 * u + g0 * u * u) * math.cos(math.pi * q - phi)
            total += w * h / 3 * (f(0) + f(L) + sum((4 if i % 2 else 2) * f(i * h) for i in range(1, n)))
        else:
            fa = math.sqrt(a["beta_y"]) * math.cos(math.pi * q - 2 * math.pi * a["mu_y"])
            fb = math.sqrt(b["beta_y"]) * math.cos(math.pi * q - 2 * math.pi * b["mu_y"])
            total += w * 0.5 * L * (fa + fb)
    return total


def test_harmonic_radial_field(tmp_path):
    # Harmonic 0 is the uniform field, bit for bit (each element's B_x is the ring's).
    def optics(*sets, twiss=None):
        cmd = [SX, "optics", "--json", *sets] + (["--twiss", str(twiss)] if twiss else [])
        return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    u = optics("--set", "ring.imperfections.radial_field=1e-10")["closed_orbit"]["y0"]
    h0 = optics("--set", "ring.errors.radial_field.amplitude=1e-10", "--set", "ring.errors.radial_field.harmonic=0")
    assert h0["closed_orbit"]["y0"] == u
    # Harmonics 1 and 3: the closed orbit against linear theory with the same piecewise-constant
    # field (each element's centre value), on the ideal ring's Twiss functions.
    import math
    o = optics(twiss=tmp_path / "tw.csv")
    rows = [{k: (v if k == "name" else float(v)) for k, v in r.items()} for r in csv.DictReader(open(tmp_path / "tw.csv"))]
    q = rows[-1]["mu_y"]
    brho = o["p0_MeV"] * 1e6 / 299792458.0
    C = o["circumference"]
    for n, phase in ((1, 0.0), (3, 0.7)):
        got = optics("--set", "ring.errors.radial_field.amplitude=1e-10", "--set", f"ring.errors.radial_field.harmonic={n}",
                     "--set", f"ring.errors.radial_field.phase={phase}")["closed_orbit"]["y0"]
        integral = _cs_integral(rows, q, lambda k, s: 1e-10 / brho * math.cos(2 * math.pi * n * s / C + phase))
        want = math.sqrt(rows[0]["beta_y"]) / (2 * math.sin(math.pi * q)) * integral
        assert abs(got / want - 1) < 1e-3, (n, got, want)
