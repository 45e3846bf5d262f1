"""The ring-level Python API (Xsuite-shaped): Ring.preset / Ring.from_file, ring.twiss()
(numpy columns, scalars, to_pandas, to_tfs sharing the TFS writer of `sextant optics
--tfs`), ring.build_particles, ring.track (turn-by-turn numpy arrays, tqdm progress).
Run by ctest (the python test) with SEXTANT_BIN and PYTHONPATH set."""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sextant

SX = os.environ.get("SEXTANT_BIN", "build/sextant")
HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def ring():
    return sextant.Ring.preset("hybrid696")


def test_twiss_matches_the_command_line(ring, tmp_path):
    t = ring.twiss()
    o = json.loads(subprocess.run([SX, "optics", "--json"], check=True, capture_output=True, text=True).stdout)
    assert t.qx == o["qx"] and t.qy == o["qy"] and t.slip_factor == o["slip_factor"]
    assert t.dqx == o["chromaticity_x"] and t.circumference == o["circumference"]
    assert len(t) == 196 and t.s[0] == 0.0 and t.s[-1] == pytest.approx(696.0)
    for c in ("betx", "alfx", "mux", "bety", "alfy", "muy", "dx", "dpx", "dy", "dpy", "x", "px", "y", "py"):
        assert isinstance(t[c], np.ndarray) and t[c].shape == (196,)
    # the phase advance over the ring is the tune (both from central-difference maps, steps 1e-6:
    # they agree to 3.4e-9)
    assert t.mux[-1] == pytest.approx(t.qx, abs=1e-8)
    df = t.to_pandas()
    assert list(df.columns) == ["name", "s", "betx", "alfx", "mux", "bety", "alfy", "muy", "dx", "dpx", "dy", "dpy",
                                "x", "px", "y", "py"]
    assert df.attrs["qx"] == t.qx
    subprocess.run([SX, "optics", "--tfs", str(tmp_path / "cli.tfs")], check=True)
    assert t.to_tfs(tmp_path / "py.tfs") == (tmp_path / "cli.tfs").read_text()
    assert (tmp_path / "py.tfs").read_text() == (tmp_path / "cli.tfs").read_text()


def test_preset_keywords_and_from_file(tmp_path):
    g = sextant.Ring.preset("hybrid696", ring__quadrupole__gradient=0.04)
    assert g.twiss().qx == pytest.approx(1.9035, abs=5e-4)  # docs/reference-optics.md
    pedm = sextant.Ring.preset("pedm800").twiss()  # the published tunes (docs/reference-optics.md)
    assert (pedm.qx, pedm.qy, pedm.circumference) == (pytest.approx(2.699, abs=5e-4), pytest.approx(2.245, abs=5e-4),
                                                      pytest.approx(800.0, abs=1e-9))
    fodo = sextant.Ring.from_file(HERE / "pals" / "fodo.pals.yaml", set={"ring.rf.enabled": False})
    assert "focusing" in fodo.knobs
    assert fodo.twiss().qx == pytest.approx(0.639047577, abs=1e-8)  # thick-lens value (test_interchange)
    yaml_ring = sextant.Ring.from_file(HERE.parent / "cli" / "hybrid696_ring.yaml")
    assert yaml_ring.twiss().qy == pytest.approx(sextant.Ring.preset().twiss().qy, abs=1e-9)


def test_build_particles(ring):
    p = ring.build_particles(delta=[-1e-4, 0.0, 1e-4], x=1e-3, spin=(1.0, 0.0, 1.0))
    assert len(p) == 3
    assert np.array_equal(p.x, [1e-3] * 3)
    assert np.allclose(p.sx, 2 ** -0.5) and np.allclose(p.ss, 2 ** -0.5)
    d = [sextant._sextant.delta_from_ptau(ring, v) for v in p.ptau]
    assert np.allclose(d, [-1e-4, 0, 1e-4], rtol=0, atol=1e-15)  # round-off of the square roots
    with pytest.raises(sextant.InputError, match="spin 'sideways'"):
        ring.build_particles(spin="sideways")
    with pytest.raises(sextant.InputError, match="finite"):
        ring.build_particles(delta=float("nan"))


def test_track_turn_by_turn(ring, capsys):
    a = ring.build_particles(delta=[-1e-4, 1e-4])
    b = ring.build_particles(delta=[-1e-4, 1e-4])
    res = ring.track(a, 50, monitor_every=20, with_progress=True)
    assert list(res.turn) == [0, 20, 40, 50]
    # Particle first, as Xsuite's monitors: (particles, records).
    assert res.x.shape == (2, 4) and res.sx.shape == (2, 4) and res.lost.shape == (2, 4)
    assert res.spin_rate.shape == (2,) and "2 particles x 4 records" in repr(res)
    assert res.time[1] == pytest.approx(20 / ring.revolution_frequency)
    sextant.track(ring, b, 50)  # the older entry point tracks to the same bits
    assert np.array_equal(res.sx[:, -1], b.sx) and np.array_equal(res.x[:, -1], b.x)
    assert np.array_equal(res.sx[:, -1], a.sx)  # in place
    assert res.ss[0, 0] == 1.0 and abs(res.sx[0, -1]) > 0
    err = capsys.readouterr().err
    assert "track" in err and "100%" in err  # the tqdm bar
    with pytest.raises(sextant.InputError, match="monitor_every"):
        ring.track(a, 10, monitor_every=0)


def test_progress_for_run_and_scan(capsys):
    sextant.run(set={"tracking.duration": 5e-4, "output.figures": False}, with_progress=True)
    assert "run" in capsys.readouterr().err
    sextant.run(set={"tracking.duration": 5e-4, "output.figures": False}, with_progress=False)
    assert "%" not in capsys.readouterr().err


def test_map_mode_from_python_matches_the_elements():
    """tracking.mode = map: Run.map reports the maps (two segments either side of the RF
    cavity, one build in the knob box), and the PID run agrees with element tracking."""
    keys = {"tracking.duration": 0.002, "beam.particles": 8}
    e = sextant.run(set=keys)
    m = sextant.run(set={**keys, "tracking.mode": "map"})
    assert e.map is None
    assert m.map["segments"] == 2 and m.map["elements_tracked"] == 1
    assert m.map["builds"] == 1 and m.map["rebuilds_knob"] == 0 and m.map["rebuilds_ring"] == 0
    assert m.map["build_seconds"] > 0
    # summary.json's map object, the same mechanism: the form, the order, the domain check.
    assert m.map["form"] == "symplectic" and m.map["order"] == 3 and m.map["outside_domain"] == 0
    assert m.map["domain"]["passed"] is True
    assert abs(m.final_sextupole_strength - e.final_sextupole_strength) < 1e-6 * abs(e.final_sextupole_strength)
    assert abs(m.spin_rate_mean - e.spin_rate_mean) < 1e-7
    assert e.threads_used != ""
    assert m.turn_stride == 1 and len(m.turns_data["mean_sx"]) == m.turns + 1  # every turn up to 2^20


@pytest.mark.slow  # three tracked runs compared: the main build runs it
def test_track_in_map_mode_in_both_forms():
    """Ring.track(mode="map") tracks with the maps (tracking.mode = map), in either form
    (tracking.map.form), and agrees with element tracking; bad arguments are refused."""
    ring = sextant.Ring.from_scenario(sextant.scenario(""))

    def beam():
        p = sextant.Particles(3)
        p.x[:] = [3e-3, 0.0, 1e-3]
        p.y[:] = [0.0, 2e-3, 1e-3]
        return p

    e = ring.track(beam(), 300, monitor_every=100, with_progress=False)
    for form in ("taylor", "symplectic"):
        m = ring.track(beam(), 300, monitor_every=100, with_progress=False, mode="map", map_form=form)
        assert np.max(np.abs(m.x - e.x)) < 1e-9 and np.max(np.abs(m.y - e.y)) < 1e-9, form
        assert 0 < np.max(np.abs(m.x - e.x)), form  # the maps, not the elements
    with pytest.raises(sextant.InputError, match="mode"):
        ring.track(beam(), 10, mode="maps")
    with pytest.raises(sextant.InputError, match="map_form"):
        ring.track(beam(), 10, mode="map", map_form="lie")
    with pytest.raises(sextant.InputError, match="order"):
        ring.track(beam(), 10, mode="map", map_order=7)


def test_one_version_everywhere():
    # CMakeLists.txt's project VERSION is the one place; the program and the module are
    # built with it, and pip's metadata takes it (setup.py; tests/cli/test_pip_install.sh).
    import re
    with open(os.path.join(os.path.dirname(__file__), "..", "..", "CMakeLists.txt")) as f:
        want = re.search(r"project\(sextant VERSION ([0-9.]+)", f.read()).group(1)
    assert sextant.__version__ == want
    out = subprocess.run([SX, "--version"], check=True, capture_output=True, text=True).stdout
    assert out.startswith(f"sextant {want} (")


def test_the_module_loaded_is_the_level_the_launcher_starts(tmp_path):
    """The package loads the core built for this CPU with the launcher's own choice
    (sextant/_level.py over the C function): the module and the program name the same
    level and lanes; SEXTANT_LEVEL forces a level, and one not built is refused at import
    with the launcher's reason (docs/developing.md, "Builds for every x86-64 CPU")."""
    from sextant import _level
    levels = _level.built_levels()
    assert sextant._sextant.__level__ == _level.choose() and sextant._sextant.__level__ in levels
    assert sextant._sextant.simd_lanes in (2, 4, 8)
    out = subprocess.run([SX, "--version"], check=True, capture_output=True, text=True).stdout
    assert out.rstrip().endswith(f"; {sextant._sextant.__level__}, {sextant._sextant.simd_lanes} SIMD lanes)")
    assert _level.choose(levels, forced=levels[0]) == levels[0]
    with pytest.raises(ImportError, match="SEXTANT_LEVEL=x86-64-v9 is not a level of this build"):
        _level.choose(levels, forced="x86-64-v9")
    env = dict(os.environ, SEXTANT_LEVEL="x86-64-v9")
    r = subprocess.run(["/usr/bin/python3", "-c", "import sextant"], env=env, capture_output=True, text=True)
    assert r.returncode != 0 and "ImportError: sextant: SEXTANT_LEVEL=x86-64-v9 is not a level of this build" in r.stderr
    # A run records the level it used.
    run = sextant.run(set={"tracking.duration": 2e-5, "beam.particles": 2}, output=str(tmp_path / "r"))
    with open(tmp_path / "r" / "provenance.json") as f:
        prov = json.load(f)
    assert prov["build_level"] == sextant._sextant.__level__ and prov["simd_lanes"] == sextant._sextant.simd_lanes
    assert run.turns > 0


def test_a_ring_built_in_python_is_saved_and_read_back_to_the_same_bits(tmp_path):
    """Ring.to_file writes PALS (as `sextant lattice export`): a ring built element by
    element in Python reads back with Ring.from_file to the same Twiss table, bit for bit;
    bmad and madx are written too, an unknown format refused. Rings and beams print what
    they are."""
    ring = sextant.Ring()
    for i in range(4):
        ring.append(sextant.Quadrupole(f"QF{i}", length=0.4, gradient=0.05, family="F", sextupole=0.01))
        ring.append(sextant.Drift(f"A{i}", length=5.0))
        ring.append(sextant.Quadrupole(f"QD{i}", length=0.4, gradient=-0.05, family="D"))
        ring.append(sextant.Drift(f"B{i}", length=5.0))
    path = tmp_path / "fodo.pals.yaml"
    ring.to_file(path)
    back = sextant.Ring.from_file(path)
    assert back.element_names == ring.element_names
    a, b = ring.twiss(), back.twiss()
    for c in ("s", "betx", "bety", "mux", "muy", "dx"):
        assert np.array_equal(getattr(a, c), getattr(b, c)), c
    assert a.qx == b.qx and a.qy == b.qy
    for fmt, ext in (("bmad", "bmad"), ("madx", "madx")):
        ring.to_file(tmp_path / f"fodo.{ext}", format=fmt)
        assert (tmp_path / f"fodo.{ext}").stat().st_size > 0
    with pytest.raises(sextant.InputError, match="format 'xsuite'"):
        ring.to_file(tmp_path / "x", format="xsuite")
    assert repr(ring).startswith("<sextant.Ring 17 elements, 43.2 m") and "imperfections.vertical_field" in repr(ring)
    # read from a file the ring gets the family knobs of its F and D quadrupoles
    assert "sextupole.qf" in back.knobs and "sextupole.qf" in repr(back)
    assert repr(ring.build_particles(delta=[0.0, 1e-4])) == "<sextant.Particles 2 particles, 0 lost>"


def test_beam_from_normalised_emittances_and_a_matched_bunch():
    # The scenario's beam builder from Python: normalised emittance (beta gamma eps), a
    # waterbag (nothing beyond J_x/eps_x + J_y/eps_y = 3) and a bunch matched to the
    # bucket on the 800 m ring (docs/theory.md, "Initial beam from emittances").
    keys = {"ring.preset": "pedm800", "beam.particles": 500, "beam.momentum.sigma": 0,
            "beam.transverse.normalized_emittance_x": 7.468413279e-7, "beam.transverse.emittance_y": 5e-7,
            "beam.transverse.distribution": "waterbag"}
    sc = sextant.scenario(set=keys)
    ring = sextant.Ring.from_scenario(sc)
    tw = ring.twiss()
    b = sextant.Particles.from_scenario(sc, ring)
    bx, ax, by, ay = tw.betx[0], tw.alfx[0], tw.bety[0], tw.alfy[0]
    jx = 0.5 * ((1 + ax * ax) / bx * b.x ** 2 + 2 * ax * b.x * b.px + bx * b.px ** 2)
    jy = 0.5 * ((1 + ay * ay) / by * b.y ** 2 + 2 * ay * b.y * b.py + by * b.py ** 2)
    assert jx.mean() == pytest.approx(1e-6, rel=0.1)  # eps_n / (beta gamma), 500 particles
    assert jy.mean() == pytest.approx(5e-7, rel=0.1)
    assert (jx / 1e-6 + jy / 5e-7).max() <= 3 + 1e-6
    sc = sextant.scenario(set={"ring.preset": "pedm800", "beam.particles": 500,
                               "beam.longitudinal.distribution": "gaussian"})
    b = sextant.Particles.from_scenario(sc, ring)
    assert float(np.std(b.tau)) > 0 and float(np.std(b.ptau)) > 0
