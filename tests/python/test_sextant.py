"""Python interface: same numbers as the command line, documented shapes, clear errors.
Run by ctest (tests/CMakeLists.txt) with PYTHONPATH=build/python and SEXTANT_BIN set."""
import json
import math
import os
import signal
import threading
import time
import subprocess

import numpy as np
import pytest

import sextant

SX = os.environ.get("SEXTANT_BIN", "build/sextant")
SHORT = {"beam.particles": 6, "tracking.duration": 2e-3}


def test_run_equals_cli(tmp_path):
    cli = tmp_path / "cli"
    subprocess.run([SX, "run", "--set", "beam.particles=6", "--set", "tracking.duration=2e-3", "-o", str(cli)],
                   check=True, capture_output=True)
    s = json.load(open(cli / "summary.json"))
    r = sextant.run(set=SHORT, output=tmp_path / "py")
    for k in ("spin_rate_mean", "spin_rate_rms", "final_sextupole_strength", "turns"):
        assert getattr(r, k) == s[k], k
    p = json.load(open(tmp_path / "py" / "summary.json"))
    assert p["spin_rate_mean"] == s["spin_rate_mean"]
    assert (tmp_path / "py" / "run.h5").exists()


def test_arrays_have_documented_shapes_and_units():
    r = sextant.run(set=SHORT)
    n, turns = 6, r.turns
    assert turns == math.ceil(2e-3 * 257743.6)  # turns for 2 ms at f_rev = 257.74 kHz
    for c in sextant.PARTICLE_COLUMNS:
        assert r.particles[c].shape == (n,), c
    assert r.turns_data["time"].shape == (turns + 1,)
    assert r.turns_data["time"][1] == pytest.approx(1 / 257743.6, rel=1e-5)  # s
    sx = r.record("sx")
    assert sx.shape == (turns + 1, n)
    assert not sx.flags.owndata  # a view into the C++ result
    assert np.allclose(sx[-1], r.particles["sx"])
    periods = turns // 26
    assert r.control["ks_set"].shape == (periods,)
    assert np.all(np.abs(r.particles["delta"]) <= 2e-4)
    assert r.particles["delta"] == pytest.approx(-r.particles["delta"][::-1])  # symmetric quantiles


def test_bad_input_raises_with_the_cli_message():
    with pytest.raises(sextant.InputError, match="did you mean 'ring.sextupole.strength'"):
        sextant.run(set={"ring.sextupole.strenght": 1.0})
    with pytest.raises(ValueError, match="expects a finite number"):
        sextant.scenario(set={"tracking.duration": "soon"})
    with pytest.raises(sextant.InputError, match="cannot open"):
        sextant.run("/nonexistent/scenario.yaml")
    r = subprocess.run([SX, "run", "--set", "ring.sextupole.strenght=1"], capture_output=True, text=True)
    assert r.returncode == 2
    with pytest.raises(sextant.InputError) as e:
        sextant.run(set={"ring.sextupole.strenght": 1})
    assert str(e.value) in r.stderr


def test_optics_matches_reference():
    o = sextant.optics()
    assert o["qx"] == pytest.approx(1.9246, abs=2e-4)  # docs/reference-optics.md
    assert o["slip_factor"] == pytest.approx(0.0874, abs=2e-4)


def test_ring_element_by_element_and_zero_copy_beam():
    # A pure magnetic ring of 8 sector dipoles: the spin tune is G gamma, so a
    # longitudinal spin turns by 2 pi G gamma in the frame per turn.
    ring = sextant.Ring("proton", momentum=700.740)
    R = 10.0
    for i in range(8):
        ring.append(sextant.SectorDipole(f"B{i}", length=2 * math.pi * R / 8, radius=R))
    ring.prepare()
    assert ring.circumference == pytest.approx(2 * math.pi * R)
    beam = sextant.Particles(1)
    beam.x[:] = 0.0  # writes into the C++ arrays
    sextant.track(ring, beam, 1)
    G, gamma = 1.792847356, 1.248107
    angle = math.atan2(beam.sx[0], beam.ss[0])
    expected = math.remainder(2 * math.pi * G * gamma, 2 * math.pi)  # 2 pi * 0.2377 per turn
    assert abs(abs(angle) - abs(expected)) < 1e-5
    x = beam.x
    x[0] = 1e-3
    assert beam.x[0] == 1e-3  # the same memory


def test_scan_matches_cli(tmp_path):
    s = sextant.scan(None, "ring.sextupole.strength", [-0.004, 0.0], set={"beam.particles": 4,
                     "tracking.duration": 1e-3, "control.pid.enabled": False})
    assert s.values.tolist() == [-0.004, 0.0]
    assert s.spin_rate_mean.shape == (2,)
    assert s.fit[1] > 0  # d(rate)/dk_s > 0 in sextant's signs


def test_elements_take_their_table_and_a_changed_ring_is_prepared_again():
    # Keywords from each type's parameter table, validated as in ring files.
    q = sextant.Quadrupole("Q", length=0.4, gradient=0.05, family="F")
    assert q.family == "F" and q.length == 0.4 and q.steps == 1
    with pytest.raises(sextant.InputError, match="length"):
        sextant.Quadrupole("Q", length=-1.0)
    with pytest.raises(sextant.InputError, match="steps"):
        sextant.Quadrupole("Q", length=0.4, steps=0.5)  # an integer, never truncated
    with pytest.raises(sextant.InputError, match="needs 'radius'"):
        sextant.Deflector("D", length=1.0)
    with pytest.raises(sextant.InputError, match="no elements"):
        sextant.track(sextant.Ring(), sextant.Particles(1), 1)

    def ring_of_bends():
        ring = sextant.Ring("proton", momentum=700.740)
        for i in range(8):
            ring.append(sextant.SectorDipole(f"B{i}", length=2 * math.pi * 10.0 / 8, radius=10.0))
        return ring

    # Appended and never prepared: tracked as prepared (not as drifts).
    a, b = ring_of_bends(), ring_of_bends()
    b.prepare()
    pa, pb = sextant.Particles(1), sextant.Particles(1)
    pa.x[:] = pb.x[:] = 1e-3
    sextant.track(a, pa, 3)
    sextant.track(b, pb, 3)
    assert pa.sx[0] == pb.sx[0] and pa.x[0] == pb.x[0]
    assert pa.sx[0] != 0.0  # the spin turned by G gamma per turn


def test_misuse_is_an_input_error_not_a_crash():
    # Each of these crashed the interpreter (SIGSEGV) before.
    with pytest.raises(sextant.InputError, match="no values"):
        sextant.scan(None, "ring.sextupole.strength", [])
    with pytest.raises(sextant.InputError, match="threads"):
        sextant.run(set=SHORT, threads=10**6)
    ring = sextant.Ring.from_scenario(sextant.scenario(None, SHORT))
    with pytest.raises(sextant.InputError, match="threads"):
        sextant.track(ring, sextant.Particles(2), 1, threads=100000)


def test_ring_of_an_unknown_species_is_refused():
    # Ring("electron") used to build a proton ring without a word; electrons are known now.
    with pytest.raises(sextant.InputError, match="species 'muon' is not known"):
        sextant.Ring("muon")
    # The magic momentum of an all-electric ring, gamma^2 = 1 + 1/G, with the electron's
    # G = 1.15965218128e-3 (CODATA 2018): gamma = 29.38 (p = 15.0 MeV/c).
    assert sextant.Ring("electron").gamma0 == pytest.approx((1 + 1 / 1.15965218128e-3) ** 0.5, rel=1e-12)


def test_ctrl_c_stops_a_run_promptly_and_keeps_its_partial_outputs(tmp_path):
    # Ctrl-C landed only after the whole run, and the run was discarded.
    # The signal comes once the run is tracking (its scenario.yaml written, then 4 s for the
    # set-up: the loop-sign check's tracking takes over a second under the sanitizers; a
    # Ctrl-C during the set-up raises KeyboardInterrupt with no outputs), not at a fixed time.
    out = tmp_path / "run"
    sent = []

    def interrupt():
        deadline = time.monotonic() + 120
        while not (out / "scenario.yaml").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(4.0)
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Thread(target=interrupt, daemon=True)
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        sextant.run(set={"tracking.duration": 5, "output.figures": False}, output=str(out))
    timer.join()
    assert time.monotonic() - sent[0] < 7  # 5 s of storage takes minutes
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["interrupted"] is True
    assert 0 < summary["turns"] < 5 * summary["revolution_frequency"]


def test_python_errors_name_the_set_keyword_not_the_command_line():
    # They said "--set tracking.durationn: unknown key ...", the command line's option.
    with pytest.raises(sextant.InputError, match=r"^set tracking.durationn: unknown key 'tracking.durationn'; "
                                                 r"did you mean 'tracking.duration'\?") as e:
        sextant.scenario(None, {"tracking.durationn": 1e-3})
    assert "--set" not in str(e.value)
    assert sextant.scenario(None, {"tracking.duration": 1e-3}).origin("tracking.duration") == "set"
