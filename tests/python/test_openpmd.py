"""openPMD beams with spin (docs/interchange.md): output.openpmd writes beam.h5 as openPMD
2.0.0 with the BeamPhysics and SpeciesType extensions; beam.file starts a run from such a
file. Checked here with h5py: the required attributes and units, the records against the
run's own particles.csv, write -> read -> run giving the same bits, a file written the
way another code writes it (momentum in eV/c, no sextant records), and every error path.
Run by ctest (the python test) with SEXTANT_BIN and PYTHONPATH set."""
import json
import os
import re
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

import sextant

SX = os.environ.get("SEXTANT_BIN", "build/sextant")
SHORT = ["--set", "tracking.duration=0.002"]
C = 299792458.0
E_CHARGE = 1.602176634e-19


def sx(*args, check=True):
    return subprocess.run([SX, *args], check=check, capture_output=True, text=True)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("openpmd")
    sx("run", *SHORT, "--set", "output.openpmd=true", "--set", "output.openpmd_every=100",
       "--set", "output.figures=false", "-o", str(d / "r"))
    return d / "r"


def read_csv(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def test_required_attributes_and_units(run):
    with h5py.File(run / "beam.h5") as f:
        a = f.attrs
        assert a["openPMD"].decode() == "2.0.0"
        assert set(a["openPMDextension"].decode().split(";")) == {"BeamPhysics", "SpeciesType"}
        assert a["basePath"].decode() == "/data/%T/"
        assert a["particlesPath"].decode() == "particles/"
        assert a["iterationEncoding"].decode() == "groupBased"
        assert a["iterationFormat"].decode() == "/data/%T/"
        turns = json.loads((run / "summary.json").read_text())["turns"]
        its = sorted(int(k) for k in f["data"])
        assert its == list(range(0, turns, 100)) + ([turns] if turns % 100 else [])
        dims = {"position": [1, 0, 0, 0, 0, 0, 0], "positionOffset": [1, 0, 0, 0, 0, 0, 0],
                "momentum": [1, 1, -1, 0, 0, 0, 0], "spin": [0] * 7, "time": [0, 0, 1, 0, 0, 0, 0],
                "particleStatus": [0] * 7, "weight": [0, 0, 1, 1, 0, 0, 0]}
        for it in its:
            g = f[f"data/{it}"]
            for k in ("time", "dt", "timeUnitSI"):
                assert k in g.attrs
            p = g["particles/proton"]
            assert p.attrs["speciesType"].decode() == "proton"
            assert p.attrs["numParticles"] == 74
            for rec, dim in dims.items():
                assert list(p[rec].attrs["unitDimension"]) == dim, rec
                assert "timeOffset" in p[rec].attrs
                comps = [p[rec]] if isinstance(p[rec], h5py.Dataset) or "value" in p[rec].attrs else \
                    [p[rec][c] for c in p[rec]]
                for c in comps:
                    assert "unitSI" in c.attrs, c.name
            assert sorted(p["position"]) == ["x", "y", "z"]
            assert sorted(p["momentum"]) == ["x", "y", "z"]
            assert sorted(p["spin"]) == ["x", "y", "z"]
            # a constant record component: value and shape. BeamPhysics' weight is a
            # macro-particle's charge (C): one proton each without beam.intensity.
            assert p["weight"].attrs["value"] == E_CHARGE and list(p["weight"].attrs["shape"]) == [74]
            live = int(np.sum(p["particleStatus"][:] == 1))
            assert p.attrs["totalCharge"] == 74 * E_CHARGE and p.attrs["chargeLive"] == live * E_CHARGE
            assert p.attrs["chargeUnitSI"] == 1.0
            # openPMD's recommended particlePatches (the validator's rules): one patch of
            # every particle, offset and extent per position component, each with unitSI.
            pp = p["particlePatches"]
            assert list(pp["numParticles"][:]) == [74] and list(pp["numParticlesOffset"][:]) == [0]
            for c in ("x", "y", "z"):
                lo, ext = pp["offset"][c][0], pp["extent"][c][0]
                v = p["position"][c][:] if c != "z" else np.zeros(74)
                assert lo == v.min() and lo + ext == pytest.approx(v.max(), rel=1e-15, abs=1e-18)
                assert pp["offset"][c].attrs["unitSI"] == 1.0 and pp["extent"][c].attrs["unitSI"] == 1.0
        # openPMD's recommended author and date ("YYYY-MM-DD HH:MM:SS +ZZZZ").
        assert a["author"].decode()
        assert re.fullmatch(r"[0-9]{4}-[0-9]{2}-[0-9]{2} [0-9]{2}:[0-9]{2}:[0-9]{2} [+-][0-9]{4}", a["date"].decode())


def beamphysics_paths(f):
    """The particle groups of a file as openPMD-beamphysics finds them (its particle_paths:
    basePath's %T expanded over the groups there, then particlesPath, then one group per
    species); ParticleGroup(FILE) takes a file with exactly one."""
    base, pp = f.attrs["basePath"].decode(), f.attrs["particlesPath"].decode()
    if "%T" not in base:
        roots = [base + pp]
    else:
        head, tail = base.split("%T")
        roots = [head + t + tail + pp for t in f[head]]
    return [r + sp for r in roots for sp in f[r]]


@pytest.mark.slow
def test_a_file_per_snapshot_and_the_beam_intensity(tmp_path):
    sx("run", *SHORT, "--set", "output.openpmd=true", "--set", "output.openpmd_encoding=file",
       "--set", "beam.intensity=1e10", "--set", "output.figures=false", "-o", str(tmp_path / "r"))
    turns = json.loads((tmp_path / "r" / "summary.json").read_text())["turns"]
    files = sorted(p.name for p in (tmp_path / "r").glob("beam_*.h5"))
    assert files == sorted([f"beam_0.h5", f"beam_{turns}.h5"]) and not (tmp_path / "r" / "beam.h5").exists()
    with h5py.File(tmp_path / "r" / f"beam_{turns}.h5") as f:
        assert f.attrs["iterationEncoding"].decode() == "fileBased"
        assert f.attrs["iterationFormat"].decode() == "beam_%T.h5"
        paths = beamphysics_paths(f)
        assert paths == [f"/data/{turns}/particles/proton"]
        p = f[paths[0]]
        # 1e10 protons in 74 macro-particles: beamphysics' charge is totalCharge.
        assert p.attrs["totalCharge"] == pytest.approx(1e10 * E_CHARGE, rel=1e-15)
        assert p["weight"].attrs["value"] == pytest.approx(1e10 / 74 * E_CHARGE, rel=1e-15)
    # and a run starts from one of them, as from beam.h5
    sx("run", *SHORT, "--set", f"beam.file={tmp_path / 'r' / f'beam_{turns}.h5'}", "--set", "output.figures=false",
       "-o", str(tmp_path / "r2"))


def test_records_are_the_run(run):
    """Injection and end against particles.csv: x0, delta, the final spin; momentum in SI."""
    parts = read_csv(run / "particles.csv")
    summary = json.loads((run / "summary.json").read_text())
    with h5py.File(run / "beam.h5") as f:
        p0 = f["data/0/particles/proton"]
        x = p0["position/x"][:] * p0["position/x"].attrs["unitSI"]
        assert np.array_equal(x, parts["x0"])
        u = p0["momentum/x"].attrs["unitSI"]
        p0c_eV = 700740372.2602351  # the magic momentum of the default scenario (docs/theory.md)
        assert u == pytest.approx(p0c_eV * E_CHARGE / C, rel=1e-12)
        ptot = np.sqrt(sum((p0[f"momentum/{c}"][:] * u) ** 2 for c in "xyz"))
        assert np.allclose(ptot / (p0c_eV * E_CHARGE / C) - 1, parts["delta"], rtol=0, atol=1e-15)
        assert np.allclose(p0["spin/z"][:], 1.0) and np.allclose(p0["spin/x"][:], 0.0)
        end = f[f"data/{summary['turns']}/particles/proton"]
        for c, col in (("x", "sx"), ("y", "sy"), ("z", "ss")):
            assert np.allclose(end[f"spin/{c}"][:], parts[col], rtol=0, atol=5e-12), c
        assert np.all(end["particleStatus"][:] == 1)
        assert end["timeOffset"].attrs["value"] == pytest.approx(f[f"data/{summary['turns']}"].attrs["time"])


@pytest.mark.slow
def test_write_read_run_same_bits(run, tmp_path):
    sx("run", *SHORT, "--set", f"beam.file={run / 'beam.h5'}", "--set", "beam.file_iteration=0",
       "--set", "output.figures=false", "-o", str(tmp_path / "again"))
    for f in ("particles.csv", "timeseries.csv"):
        assert (run / f).read_bytes() == (tmp_path / "again" / f).read_bytes(), f
    # the run directory keeps its input beam
    assert (tmp_path / "again" / "inputs" / "beam-beam.h5").exists()


def test_python_write_read_exact(tmp_path):
    ring = sextant.Ring.from_scenario(sextant.scenario())
    beam = sextant.Particles.from_scenario(sextant.scenario(set={"beam.transverse.emittance_x": 1e-6}), ring)
    path = str(tmp_path / "b.h5")
    sextant.write_beam(path, ring, beam, turn=7)
    back = sextant.read_beam(path, ring)
    for c in ("x", "px", "y", "py", "tau", "ptau", "sx", "sy", "ss"):
        assert np.array_equal(getattr(back, c), getattr(beam, c)), c
    with h5py.File(path) as f:
        assert list(f["data"]) == ["7"]


def foreign_file(path, n=3, status=None, spin=(0.0, 0.0, 1.0), species="proton", extra=None):
    """A beam written the way another code writes BeamPhysics: momentum in eV/c, no
    sextant records, positions with an offset."""
    p0c = 700740372.2602351
    with h5py.File(path, "w") as f:
        f.attrs.update({"openPMD": "2.0.0", "openPMDextension": "BeamPhysics;SpeciesType",
                        "basePath": "/data/%T/", "particlesPath": "particles/", "iterationEncoding": "groupBased",
                        "iterationFormat": "/data/%T/"})
        g = f.create_group(f"data/5/particles/{species}")
        g.attrs["speciesType"] = species
        g.attrs["numParticles"] = n
        x = np.linspace(-1e-3, 1e-3, n)
        g["position/x"] = x - 1e-4
        g["positionOffset/x"] = np.full(n, 1e-4)
        g["position/y"] = np.zeros(n)
        delta = np.linspace(-1e-4, 1e-4, n)
        ev = E_CHARGE / C
        g["momentum/x"] = np.full(n, 1e-4 * p0c)
        g["momentum/y"] = np.zeros(n)
        g["momentum/z"] = np.sqrt((p0c * (1 + delta)) ** 2 - (1e-4 * p0c) ** 2)
        for c in "xyz":
            g[f"momentum/{c}"].attrs["unitSI"] = ev
        for c, v in zip("xyz", spin):
            g[f"spin/{c}"] = np.full(n, v)
        g["time"] = np.full(n, 1e-12)
        if status is not None:
            g["particleStatus"] = np.array(status)
        if extra:
            extra(g)
    return x, delta


def big_constant(g):
    """position/x a constant record declaring 1e8 particles."""
    del g["position/x"]
    c = g.create_group("position/x")
    c.attrs.update({"value": 0.0, "shape": np.array([100000000], dtype=np.uint64), "unitSI": 1.0})


def external_spin(g):
    """spin/z an external link into another file (a run directory would keep the link)."""
    other = g.file.filename + ".spin.h5"
    with h5py.File(other, "w") as o:
        o["z"] = np.ones(3)
    del g["spin/z"]
    g["spin/z"] = h5py.ExternalLink(other, "/z")


def test_foreign_file_converts(tmp_path):
    path = tmp_path / "foreign.h5"
    x, delta = foreign_file(path)
    ring = sextant.Ring.from_scenario(sextant.scenario())
    b = sextant.read_beam(str(path), ring)
    assert np.allclose(b.x, x, rtol=0, atol=1e-18)
    assert np.allclose(b.px, 1e-4, rtol=1e-13)
    got = np.array([sextant._sextant.delta_from_ptau(ring, p) for p in b.ptau])
    assert np.allclose(got, delta, rtol=0, atol=1e-14)
    assert np.allclose(b.tau, -C * 1e-12, rtol=1e-15)
    r = sx("run", *SHORT, "--set", f"beam.file={path}", "--set", "beam.particles=3", "--set", "output.figures=false",
           "-o", str(tmp_path / "r"))
    assert r.returncode == 0


def test_a_file_as_openpmd_beamphysics_writes_it_starts_a_run(tmp_path):
    # ParticleGroup.write: basePath "/" (one iteration, no %T), particlesPath "particles",
    # numpy's fixed-length strings (NULLPAD: their last character was lost), no spin.
    path = tmp_path / "bp.h5"
    x, delta = foreign_file(path, extra=lambda g: [g.__delitem__("spin")])
    with h5py.File(path, "a") as f:
        f.move("data/5/particles", "particles")
        del f["data"]
        for k, v in (("basePath", "/"), ("particlesPath", "particles"), ("openPMD", "2.0.0")):
            f.attrs[k] = np.bytes_(v)
        f["particles/proton"].attrs["speciesType"] = np.bytes_("proton")
    r = sx("run", *SHORT, "--set", f"beam.file={path}", "--set", "beam.particles=3", "--set", "beam.spin=radial",
           "--set", "control.pid.enabled=false", "--set", "output.figures=false", "-o", str(tmp_path / "r"))
    assert "has no spin record: every particle starts with beam.spin = radial" in r.stderr
    parts = read_csv(tmp_path / "r" / "particles.csv")
    np.testing.assert_allclose(parts["x0"], x, rtol=0, atol=1e-18)
    ring = sextant.Ring.from_scenario(sextant.scenario())
    with pytest.raises(sextant.InputError, match="spin/x is missing"):  # no scenario spin to take
        sextant.read_beam(str(path), ring)


ERRORS = [
    ("not hdf5", lambda p: p.write_text("not a beam"), [], r"not a readable HDF5 file"),
    ("no iteration", lambda p: foreign_file(p), ["--set", "beam.file_iteration=3"],
     r"no iteration 3 \(the file has 5\)"),
    ("species", lambda p: foreign_file(p, species="electron"), [],
     r"no particles of the scenario's species proton \(it has: electron \(electron\)\)"),
    ("lost", lambda p: foreign_file(p, status=[1, 2, 1]), [], r"1 of 3 particles are not alive"),
    ("spin", lambda p: foreign_file(p, spin=(0.0, 0.0, 0.5)), [], r"particle 0: the spin has length 0.5"),
    ("no spin", lambda p: foreign_file(p, extra=lambda g: g.__delitem__("spin/z")), [], r"spin/z is missing"),
    ("count", lambda p: foreign_file(p), ["--set", "beam.particles=4"],
     r"the file holds 3 particles, beam.particles is 4 \(set beam.particles = 3\)"),
    # Each of these was read (exit 0) or allocated gigabytes before it was refused.
    ("proton named, electron typed", lambda p: foreign_file(
        p, extra=lambda g: g.attrs.__setitem__("speciesType", "electron")), [],
     r"no particles of the scenario's species proton \(it has: proton \(electron\)\)"),
    ("unitSI a string", lambda p: foreign_file(
        p, extra=lambda g: g["position/x"].attrs.__setitem__("unitSI", "1e-3")), [],
     r"position/x: unitSI must be one number"),
    ("unitSI an array", lambda p: foreign_file(
        p, extra=lambda g: g["position/x"].attrs.__setitem__("unitSI", np.array([1e-3, 1e-3]))), [],
     r"position/x: unitSI must be one number"),
    ("constant of 1e8 particles", lambda p: foreign_file(p, extra=big_constant), [],
     r"the file holds 100000000 particles, beam.particles is 3"),
    ("external link", lambda p: foreign_file(p, extra=external_spin), [],
     r"spin/z is an HDF5 external link"),
]


@pytest.mark.parametrize("make,extra,message", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_errors(tmp_path, make, extra, message):
    path = tmp_path / "b.h5"
    make(path)
    sets = extra if any("beam.particles" in s for s in extra) else ["--set", "beam.particles=3", *extra]
    r = sx("run", *SHORT, "--set", f"beam.file={path}", *sets, "-o", str(tmp_path / "r"), check=False)
    assert r.returncode == 2, r.stderr
    assert re.search(message, r.stderr), r.stderr


def test_edited_sextant_record_is_an_error(run, tmp_path):
    path = tmp_path / "edited.h5"
    path.write_bytes((run / "beam.h5").read_bytes())
    with h5py.File(path, "r+") as f:
        f["data/0/particles/proton/position/x"][3] += 1e-3
    r = sx("run", *SHORT, "--set", f"beam.file={path}", "--set", "beam.file_iteration=0", "-o", str(tmp_path / "r"),
           check=False)
    assert r.returncode == 2
    assert "particle 3: sextantCoordinates/x" in r.stderr and "disagrees with the openPMD records" in r.stderr


@pytest.mark.parametrize("keep", [100, 3000, 20000])
def test_truncated_file_is_an_error(run, tmp_path, keep):
    """A file cut short (a copy interrupted, a full disk elsewhere): exit 2, never a crash."""
    path = tmp_path / "cut.h5"
    path.write_bytes((run / "beam.h5").read_bytes()[:keep])
    r = sx("run", *SHORT, "--set", f"beam.file={path}", "-o", str(tmp_path / "r"), check=False)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert str(path) in r.stderr


def global_heap_mutant(tmp_path, at, value=0xFF):
    """A foreign file with one byte of HDF5's global heap (where h5py keeps variable-length
    string attributes) changed: `at` bytes after the collection's GCOL signature."""
    path = tmp_path / "good.h5"
    foreign_file(path)
    data = bytearray(path.read_bytes())
    off = data.find(b"GCOL")
    assert off > 0
    data[off + at] = value
    bad = tmp_path / f"heap{at}.h5"
    bad.write_bytes(bytes(data))
    return bad


def test_a_corrupt_global_heap_is_refused_never_a_crash(tmp_path):
    """One byte in the heap made libhdf5 crash (SIGSEGV in H5HG_read) in `run` and in
    read_beam; the file is now read in a child process and a crash there is an InputError."""
    ring = sextant.Ring.from_scenario(sextant.scenario())
    corrupt = 0
    for at in range(25, 32):
        try:
            sextant.read_beam(str(global_heap_mutant(tmp_path, at)), ring)
        except sextant.InputError as e:
            corrupt += "corrupt HDF5 file" in str(e)
    assert corrupt >= 1
    r = sx("run", *SHORT, "--set", f"beam.file={global_heap_mutant(tmp_path, 26)}", "--set", "beam.particles=3",
           "-o", str(tmp_path / "r"), check=False)
    assert r.returncode == 2 and "corrupt HDF5 file" in r.stderr, (r.returncode, r.stderr)


def test_a_signal_ends_a_hanging_read_within_a_second(tmp_path):
    """Another byte made libhdf5 loop forever, signals ignored."""
    bad = global_heap_mutant(tmp_path, 24)
    scenario = tmp_path / "s.yaml"
    scenario.write_text("tracking:\n  duration: 1.0e-4\n")
    # check keeps the default SIGINT action (it dies of it, its reader child with it); run
    # ends the read and reports it (exit 130).
    for cmd, codes in ((["check"], (-signal.SIGINT,)), (["run", "-o", str(tmp_path / "r")], (130,))):
        p = subprocess.Popen([SX, *cmd, str(scenario), "--set", f"beam.file={bad}", "--set", "beam.particles=3"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(1.0)
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        try:
            err = p.communicate(timeout=5)[1]
        finally:
            p.kill()
        assert time.monotonic() - t0 < 1.5, (cmd, err)
        assert p.returncode in codes, (cmd, p.returncode, err)
