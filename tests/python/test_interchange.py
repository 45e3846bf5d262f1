"""Lattice interchange (docs/interchange.md): PALS read and written, Bmad and MAD-X exports.

- PALS round trip: `sextant lattice export --format pals`, then a run from that file gives
  the same bits as the preset's run (particles.csv, timeseries.csv, every summary value
  but the wall time), for the default ring and for one with soft edges, monitors and a
  sextupole strength; exporting the imported ring gives the same text again.
- A PALS file written by hand (pals/fodo.pals.yaml): its tunes against thick-lens
  matrices (1e-9) and against thin-lens theory within that theory's error.
- Every error path of the reader: exit code 2 and a message naming file, line and rule.
- Bmad and MAD-X exports of the default ring equal the committed golden files and pass a
  structural check (element count, total length, bend-angle sum 2 pi).
Run by ctest (the python test) with SEXTANT_BIN set."""
import json
import math
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

SX = os.environ.get("SEXTANT_BIN", "build/sextant")
HERE = Path(__file__).resolve().parent
SHORT = ["--set", "tracking.duration=0.002"]


def sx(*args, check=True):
    return subprocess.run([SX, *args], check=check, capture_output=True, text=True)


def same_run(a, b):
    for f in ("particles.csv", "timeseries.csv"):
        assert (a / f).read_bytes() == (b / f).read_bytes(), f
    sa, sb = json.loads((a / "summary.json").read_text()), json.loads((b / "summary.json").read_text())
    # How long, how fast against the beam's clock, and on how many threads (chosen by speed).
    for k in ("wall_seconds", "threads_used", "real_time_factor"):
        sa.pop(k), sb.pop(k)
    assert sa == sb


@pytest.mark.slow
@pytest.mark.parametrize("sets", [[], ["--set", "ring.deflector.edge=soft", "--set", "ring.monitors=true",
                                       "--set", "ring.sextupole.strength=0.003"]], ids=["default", "soft-monitors-ks"])
def test_pals_round_trip_same_bits(tmp_path, sets):
    pals = tmp_path / "h.pals.yaml"
    sx("lattice", "export", "--format", "pals", "-o", str(pals), *sets)
    # 16 particles of the beam's spread: every element and the beam's whole momentum range
    # (the soft edges' 2 ms of 74 particles took 12 s a run).
    few = ["--set", "beam.particles=16"]
    sx("run", *SHORT, *few, *sets, "-o", str(tmp_path / "preset"))
    sx("run", *SHORT, *few, *sets, "--set", "ring.preset=file", "--set", f"ring.lattice_file={pals}",
       "-o", str(tmp_path / "file"))
    same_run(tmp_path / "preset", tmp_path / "file")
    # import(export(ring)) exports to the same text (the origin line aside)
    again = tmp_path / "again.pals.yaml"
    sx("lattice", "export", "--format", "pals", "-o", str(again), *sets, "--set", "ring.preset=file",
       "--set", f"ring.lattice_file={pals}")
    strip = lambda p: [l for l in p.read_text().splitlines() if not l.startswith("# PALS lattice written")]
    assert strip(pals) == strip(again)
    # optics of the file equal the preset's
    o1 = json.loads(sx("optics", "--json", *sets).stdout)
    o2 = json.loads(sx("optics", "--json", *sets, "--set", "ring.preset=file",
                       "--set", f"ring.lattice_file={pals}").stdout)
    assert o1 == o2


def thick_tune(k, lq, ld, cells):
    def quad(k):
        s = math.sqrt(abs(k))
        if k > 0:
            return np.array([[math.cos(s * lq), math.sin(s * lq) / s], [-s * math.sin(s * lq), math.cos(s * lq)]])
        return np.array([[math.cosh(s * lq), math.sinh(s * lq) / s], [s * math.sinh(s * lq), math.cosh(s * lq)]])
    drift = np.array([[1.0, ld], [0.0, 1.0]])
    m = drift @ quad(-k) @ drift @ quad(k)
    return cells * math.acos(np.trace(m) / 2) / (2 * math.pi)


def test_hand_written_fodo_tunes():
    """pals/fodo.pals.yaml: 8 cells, |Kn1| = 1 /m^2, quads 0.1 m, lens centres 5 m apart.
    Thin lens (f = 1/(K l) = 10 m): cos mu = 1 - L^2/(2 f^2), Q = 0.643445. A thick quad is
    a thin lens of 1/f' = sqrt(K) sin(sqrt(K) l) between drifts only up to O(K l^2) in
    the cell's focusing, so the thin-lens tune is good to about K l^2 = 1e-2 relative
    (measured: 6.8e-3); thick-lens matrices are exact for the linear map (1e-9)."""
    out = sx("optics", "--json", "--set", "ring.preset=file", "--set",
             f"ring.lattice_file={HERE / 'pals' / 'fodo.pals.yaml'}", "--set", "ring.rf.enabled=false").stdout
    o = json.loads(out)
    thin = 8 * math.acos(1 - 5.0 ** 2 / (2 * 10.0 ** 2)) / (2 * math.pi)
    assert abs(thin - 0.643445) < 1e-6
    thick = thick_tune(1.0, 0.1, 4.9, 8)
    for q in (o["qx"], o["qy"]):
        assert abs(q - thick) < 1e-9
        assert abs(q - thin) / thin < 1e-2
    assert o["circumference"] == pytest.approx(80.0, abs=1e-12)


def test_hand_written_fodo_controller_is_a_knob(tmp_path):
    """The Controller `focusing` is a knob: setting it moves both quadrupoles (patterns with
    '.*' and '|' select them)."""
    text = (HERE / "pals" / "fodo.pals.yaml").read_text().replace("k: 1.0", "k: 0.9")
    text = text.replace("parameter: qf>MagneticMultipoleP.Kn1", "parameter: 'q.*f|nothing\\.here>MagneticMultipoleP.Kn1'")
    f = tmp_path / "fodo.pals.yaml"
    f.write_text(text)
    o = json.loads(sx("optics", "--json", "--set", "ring.preset=file", "--set", f"ring.lattice_file={f}",
                      "--set", "ring.rf.enabled=false").stdout)
    assert abs(o["qx"] - thick_tune(0.9, 0.1, 4.9, 8)) < 1e-9


FODO_HEAD = """PALS:
  facility:
    - d:
        kind: Drift
        length: 2.0
"""


def bad_file(tmp_path, body, name="bad.pals.yaml"):
    f = tmp_path / name
    f.write_text(body)
    return f


def use_line(*entries):
    lines = "".join(f"          - {e}\n" for e in entries)
    return f"""    - ring:
        kind: BeamLine
        line:
{lines}    - use: ring
"""


ERRORS = [
    ("kind", FODO_HEAD + """    - s:
        kind: Solenoid
        length: 1
""" + use_line("d", "s"), r"bad.pals.yaml:\d+: element 's': kind 'Solenoid' is not supported \(sextant models Drift, Bend"),
    ("pole face", FODO_HEAD + """    - b:
        kind: Bend
        length: 1
        BendP: {radius_ref: 10, e1: 0.1}
""" + use_line("d", "b"), r"bad.pals.yaml:\d+: element 'b': BendP.e1 = 0.1 is not modelled by sextant"),
    ("skew", FODO_HEAD + """    - q:
        kind: Quadrupole
        length: 1
        MagneticMultipoleP: {Bs1: 0.2}
""" + use_line("d", "q"), r"element 'q': MagneticMultipoleP.Bs1 is not modelled by sextant \(it reads Bn1"),
    ("expression", FODO_HEAD + """    - q:
        kind: Quadrupole
        length: 1
        MagneticMultipoleP: {Bn1: "2 * k"}
""" + use_line("d", "q"), r"expects a number, got '2 \* k' \(sextant reads numbers; it does not evaluate"),
    ("thick rf", FODO_HEAD + """    - c:
        kind: RFCavity
        length: 0.5
        RFP: {voltage: 1000, harmon: 1}
""" + use_line("d", "c"), r"element 'c': sextant's RF cavity is thin"),
    ("group", FODO_HEAD + """    - q:
        kind: Quadrupole
        length: 1
        ApertureP: {x_limits: [-1, 1]}
""" + use_line("d", "q"), r"element 'q' \(Quadrupole\): 'ApertureP' is not modelled by sextant"),
    ("undefined", FODO_HEAD + use_line("d", "nowhere"), r"bad.pals.yaml:\d+: line entry 'nowhere' is not defined"),
    ("no use", FODO_HEAD, r"the facility has no Lattice and no 'use: NAME'"),
    ("reference", FODO_HEAD + """    - b0:
        kind: BeginningEle
        ReferenceP: {species_ref: proton, pc_ref: 1.0e9, E_tot_ref: 2.0e9}
""" + use_line("b0", "d"), r"pc_ref and E_tot_ref disagree"),
    ("species", FODO_HEAD + """    - b0:
        kind: BeginningEle
        ReferenceP: {species_ref: muon}
""" + use_line("b0", "d"), r"reference species is 'muon' but the scenario's is 'proton' \(sextant knows proton, deuteron, "
                           r"electron and positron; species.name = custom for another\)"),
    ("bend without field", FODO_HEAD + """    - b:
        kind: Bend
        length: 1
        BendP: {radius_ref: 10, Kn0_from_g_ref: false}
""" + use_line("d", "b"), r"element 'b': a Bend needs a bending field"),
    ("two branches", FODO_HEAD + """    - l:
        kind: Lattice
        branches: [d, d]
    - use: l
""", r"Lattice 'l': sextant tracks one ring \(exactly one branch\)"),
    ("controller target", FODO_HEAD + """    - k:
        kind: Controller
        variables: {v: 1}
        controls:
          - {parameter: "d>BendP.g_ref", expression: v}
""" + use_line("d"), r"Controller 'k': sextant cannot drive BendP.g_ref"),
    ("controller expression", FODO_HEAD + """    - k:
        kind: Controller
        variables: {v: 1}
        controls:
          - {parameter: "d>MagneticMultipoleP.Bn1", expression: "v^2"}
""" + use_line("d"), r"Controller 'k': sextant reads expressions 'c \* v'"),
    ("controller on a drift", FODO_HEAD + """    - k:
        kind: Controller
        variables: {v: 1}
        controls:
          - {parameter: "d>MagneticMultipoleP.Bn1", expression: v}
""" + use_line("d"), r"Controller 'k': element 'd' \(drift\) has no MagneticMultipoleP.Bn1"),
    ("controller pattern", FODO_HEAD + """    - k:
        kind: Controller
        variables: {v: 1}
        controls:
          - {parameter: "[d]>MagneticMultipoleP.Bn1", expression: v}
""" + use_line("d"), r"pattern '\[d\]': sextant reads patterns of names with '.', '.\*', '\|'"),
    ("repeat", FODO_HEAD + use_line("d: {repeat: 0}"), r"'repeat' expects a non-zero integer from -200000 to 200000"),
    # Extension labels that cover the standard's own names made them vanish (exit 0), and
    # sextant's own prefix hid a typo.
    ("empty prefix", FODO_HEAD.replace("PALS:\n", "PALS:\n  extension_labels:\n    prefixes: {'': x}\n") +
     use_line("d"), r"an empty label would cover every key"),
    ("suffix P", FODO_HEAD.replace("PALS:\n", "PALS:\n  extension_labels:\n    suffixes: {P: x}\n") +
     use_line("d"), r"'P' would cover PALS's own 'ApertureP'"),
    ("sextant_ typo", FODO_HEAD + """    - q:
        kind: Quadrupole
        length: 1
        MagneticMultipoleP: {Kn1: 0.1}
        sextant_p: {type: quadrupole}
""" + use_line("d", "q"), r"'sextant_p' is not modelled by sextant"),
    # A Controller named like a built-in knob replaced it: --set ring.imperfections.vertical_field
    # then set a quadrupole gradient.
    ("controller named like a built-in knob", FODO_HEAD + """    - q:
        kind: Quadrupole
        length: 1
        MagneticMultipoleP: {Kn1: 0.1}
    - imperfections.vertical_field:
        kind: Controller
        variables: {v: 0.1}
        controls:
          - {parameter: "q>MagneticMultipoleP.Kn1", expression: v}
""" + use_line("d", "q"), r"Controller 'imperfections.vertical_field' has the name of a built-in knob of sextant "
                          r"\(which sets the ring's vertical_field\)"),
]


@pytest.mark.parametrize("body,message", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_reader_errors(tmp_path, body, message):
    f = bad_file(tmp_path, body)
    r = sx("optics", "--json", "--set", "ring.preset=file", "--set", f"ring.lattice_file={f}", check=False)
    assert r.returncode == 2, r.stderr
    assert re.search(message, r.stderr), r.stderr


def test_sextant_group_must_agree(tmp_path):
    """An edit of a PALS value without its sextant_P twin is an error, not a choice."""
    pals = tmp_path / "h.pals.yaml"
    sx("lattice", "export", "--format", "pals", "-o", str(pals))
    text = pals.read_text().replace("Bn1: 0.05  # T/m", "Bn1: 0.06  # T/m", 1)
    edited = bad_file(tmp_path, text, "edited.pals.yaml")
    r = sx("optics", "--json", "--set", "ring.preset=file", "--set", f"ring.lattice_file={edited}", check=False)
    assert r.returncode == 2
    assert re.search(r"edited.pals.yaml:\d+: element 'QF0': the PALS value of Bn1 \(the gradient\) \(0.06\) "
                     r"disagrees with sextant_P \(0.05\)", r.stderr), r.stderr


def structure(path, code):
    """(element count, total length, bend-angle sum) of an exported Bmad or MAD-X file."""
    text = path.read_text()
    body = "\n".join(l.split("!")[0] for l in text.splitlines())
    defs = {}
    for m in re.finditer(r"^(\w+)[ \t]*:[ \t]*(\w+)[ \t]*,?([^;\n]*)", body, re.M):
        name, kind, attrs = m.group(1), m.group(2).lower(), m.group(3)
        if kind == "line":
            continue
        a = dict((k.strip().lower(), v.strip()) for k, v in re.findall(r"(\w+)\s*=\s*([^,;{}]+)", attrs))
        length = float(a.get("l", 0))
        angle = float(a["angle"]) if "angle" in a else float(a.get("g", 0)) * length
        defs[name.upper()] = (length, angle)
    line = re.search(r"line\s*=\s*\(([^)]*)\)", body, re.I | re.S).group(1)
    names = [n.strip().upper() for n in line.replace("&", " ").split(",") if n.strip()]
    return len(names), sum(defs[n][0] for n in names), sum(defs[n][1] for n in names)


def madx_linear(path, gamma):
    """Linear optics of an exported MAD-X file with MAD's thick-element matrices (sector
    bends with K1, quadrupoles, drifts; thin elements are identities): Q1, Q2, ALFA, ETA."""
    body = "\n".join(l.split("!")[0] for l in open(path).read().splitlines())
    defs = {}
    for m in re.finditer(r"^(\w+)[ \t]*:[ \t]*(\w+)[ \t]*,?([^;\n]*)", body, re.M):
        a = dict((k.strip().upper(), v.strip()) for k, v in re.findall(r"(\w+)\s*=\s*([^,;{}]+)", m.group(3)))
        defs[m.group(1).upper()] = (m.group(2).upper(), float(a.get("L", 0)), float(a.get("ANGLE", 0)), float(a.get("K1", 0)))
    line = re.search(r"LINE\s*=\s*\(([^)]*)\)", body, re.S).group(1)
    names = [n.strip().upper() for n in line.split(",") if n.strip()]
    def block(k, L, h):
        if abs(k) < 1e-300:
            return np.array([[1, L, h * L * L / 2], [0, 1, h * L], [0, 0, 1]])
        s = math.sqrt(abs(k))
        if k > 0:
            c, sn, d = math.cos(s * L), math.sin(s * L) / s, -s * math.sin(s * L)
        else:
            c, sn, d = math.cosh(s * L), math.sinh(s * L) / s, s * math.sinh(s * L)
        return np.array([[c, sn, h * (1 - c) / k], [d, c, h * sn], [0, 0, 1]])
    mx, my = np.eye(3), np.eye(3)
    segs = []
    for n in names:
        kind, L, ang, k1 = defs[n]
        h = ang / L if L else 0.0
        kx, ky = (h * h + k1, -k1) if kind == "SBEND" else ((k1, -k1) if kind == "QUADRUPOLE" else (0.0, 0.0))
        bx, by = block(kx, L, h), block(ky, L, 0.0)
        segs.append((bx, kx, L, h))
        mx, my = bx @ mx, by @ my
    def tune(m1, plane):
        # periodic Twiss, then the phase advance element by element (integer part included)
        m = m1[:2, :2]
        cmu = np.trace(m) / 2
        smu = math.copysign(math.sqrt(1 - cmu * cmu), m[0, 1])
        beta, alpha = m[0, 1] / smu, (m[0, 0] - m[1, 1]) / (2 * smu)
        mu = 0.0
        for n in names:
            kind, L, ang, k1 = defs[n]
            h = ang / L if L else 0.0
            k = (h * h + k1 if plane == 0 else -k1) if kind == "SBEND" else ((k1 if plane == 0 else -k1) if kind == "QUADRUPOLE" else 0.0)
            b = block(k, L, h if plane == 0 else 0.0)[:2, :2]
            mu += math.atan2(b[0, 1], beta * b[0, 0] - alpha * b[0, 1])
            gamma_t = (1 + alpha * alpha) / beta
            beta, alpha = (b[0, 0] ** 2 * beta - 2 * b[0, 0] * b[0, 1] * alpha + b[0, 1] ** 2 * gamma_t,
                           -b[0, 0] * b[1, 0] * beta + (b[0, 0] * b[1, 1] + b[0, 1] * b[1, 0]) * alpha - b[0, 1] * b[1, 1] * gamma_t)
        return mu / (2 * math.pi)
    q = [tune(mx, 0), tune(my, 1)]
    # periodic dispersion, then alpha_c = (1/C) int h D ds
    D = np.linalg.solve(np.eye(2) - mx[:2, :2], mx[:2, 2])
    v = np.array([D[0], D[1], 1.0]); integral = 0.0; C = 0.0
    for bx, kx, L, h in segs:
        if h:
            s = math.sqrt(kx); S = math.sin(s * L) / s; Cc = math.cos(s * L)
            integral += h * (v[0] * S + v[1] * (1 - Cc) / kx + h * (L - S) / kx)
        v = bx @ v; C += L
    alfa = integral / C
    return q, alfa, alfa - 1 / gamma ** 2


def test_madx_stand_in_linear_optics():
    """What MAD-X should show for the stand-in of the paper's ring, from MAD's thick-element
    matrices applied to the golden file (MAD-X itself is not available here; the method
    gives Q1 = 1 and ALFA = 1 for a ring of sector bends alone). Vertical: the stand-in's
    K1 reproduces the deflectors' vertical focusing, so Q2 equals sextant's. Horizontal:
    the electric bend's extra focusing and dispersion are gone, so Q1 and the slip factor
    differ (numbers in docs/interchange.md)."""
    o = json.loads(sx("optics", "--json").stdout)
    (q1, q2), alfa, eta = madx_linear(HERE / "pals" / "hybrid696.madx", o["gamma"])
    assert abs(q2 - o["qy"]) < 1e-9
    assert abs(q1 - 1.5300) < 1e-4 and abs(o["qx"] - 1.9246) < 1e-4
    assert abs(alfa - 0.4278) < 1e-4 and abs(eta - (-0.2141)) < 1e-4
    assert o["slip_factor"] > 0 > eta  # the stand-in is below transition, the ring above


@pytest.mark.parametrize("fmt,golden", [("bmad", "hybrid696.bmad"), ("madx", "hybrid696.madx")])
def test_bmad_madx_exports(tmp_path, fmt, golden):
    out = tmp_path / golden
    sx("lattice", "export", "--format", fmt, "-o", str(out))
    assert out.read_text() == (HERE / "pals" / golden).read_text(), \
        f"export differs from tests/python/pals/{golden} (regenerate: sextant lattice export --format {fmt} -o ...)"
    n, length, angle = structure(out, fmt)
    assert n == 195  # polarimeter, 48 x (deflector, drift, quad, drift), one split quad and the cavity
    assert length == pytest.approx(696.0, abs=1e-9)
    assert angle == pytest.approx(2 * math.pi, abs=1e-12)
