"""`sextant optics --tfs`: the MAD-X TFS layout read back with pandas, header values equal
to `sextant optics --json`, columns equal to the --twiss CSV, and the rules tfs-pandas
(github pylhc/tfs, the reader of the LHC optics tools) enforces when it validates a
frame for MAD-X: a TYPE header, string column names without spaces, no NaN, and an index
by NAME with no repeats. Run by ctest (the python test) with SEXTANT_BIN set."""
import json
import os
import subprocess

import numpy as np
import pandas as pd
import pytest

SX = os.environ.get("SEXTANT_BIN", "build/sextant")


def read_tfs(path):
    """A TFS file as (header dict, pandas DataFrame), with the formats its lines declare."""
    header, names, skip = {}, None, 0
    with open(path) as f:
        for line in f:
            if line.startswith("@"):
                key, fmt, value = line[1:].split(None, 2)
                value = value.strip()
                header[key] = value.strip('"') if fmt.endswith("s") else float(value)
            elif line.startswith("*"):
                names = line[1:].split()
            elif line.startswith("$"):
                formats = line[1:].split()
                assert len(formats) == len(names)
                assert formats[:2] == ["%s", "%s"] and all(x == "%le" for x in formats[2:])
            else:
                break
            skip += 1
    table = pd.read_csv(path, sep=r"\s+", skiprows=skip, names=names, quotechar='"')
    return header, table


@pytest.fixture(scope="module")
def optics(tmp_path_factory):
    d = tmp_path_factory.mktemp("tfs")
    subprocess.run([SX, "optics", "--tfs", str(d / "t.tfs"), "--twiss", str(d / "t.csv")], check=True,
                   capture_output=True)
    j = json.loads(subprocess.run([SX, "optics", "--json"], check=True, capture_output=True, text=True).stdout)
    return read_tfs(d / "t.tfs"), pd.read_csv(d / "t.csv"), j


def test_tfs_header_equals_optics_json(optics):
    (h, _), _, j = optics
    assert h["TYPE"] == "TWISS" and h["PARTICLE"] == "PROTON"
    for key, name in (("Q1", "qx"), ("Q2", "qy"), ("DQ1_DELTA", "chromaticity_x"), ("DQ2_DELTA", "chromaticity_y"),
                      ("LENGTH", "circumference"), ("ETA", "slip_factor"), ("GAMMATR", "gamma_transition"),
                      ("QS", "synchrotron_tune"), ("GAMMA", "gamma")):
        assert h[key] == pytest.approx(j[name], rel=1e-13, abs=1e-15), key
    # MAD-X's chromaticity is dQ/dPT = (1/beta0) dQ/d(delta).
    beta0 = np.sqrt(1 - 1 / j["gamma"] ** 2)
    assert h["DQ1"] == pytest.approx(j["chromaticity_x"] / beta0, rel=1e-13)
    assert h["DQ2"] == pytest.approx(j["chromaticity_y"] / beta0, rel=1e-13)
    # alpha_c = eta + 1/gamma^2 and gamma_t = 1/sqrt(alpha_c); PC and ENERGY in GeV.
    assert h["ALFA"] == pytest.approx(j["slip_factor"] + 1 / j["gamma"] ** 2, rel=1e-13)
    assert h["GAMMATR"] == pytest.approx(h["ALFA"] ** -0.5, rel=1e-12)
    assert h["PC"] == pytest.approx(j["p0_MeV"] * 1e-3, rel=1e-13)
    assert h["ENERGY"] == pytest.approx(np.hypot(h["PC"], h["MASS"]), rel=1e-13)


def test_tfs_columns_equal_the_twiss_csv(optics):
    (h, t), csv, j = optics
    assert list(t.columns) == ["NAME", "KEYWORD", "S", "L", "BETX", "ALFX", "MUX", "BETY", "ALFY", "MUY", "X", "PX",
                               "Y", "PY", "DX", "DPX", "DY", "DPY", "DX_DELTA", "DPX_DELTA", "DY_DELTA", "DPY_DELTA"]
    # RING$START, the 195 elements of the paper's ring, RING$END (MAD-X's sequence markers).
    assert len(t) == len(csv) + 1 == 197
    assert t["NAME"].iloc[0] == "RING$START" and t["NAME"].iloc[3] == "O0a" and t["NAME"].iloc[-1] == "RING$END"
    body = t.iloc[:-1]
    for tfs_col, csv_col in (("S", "s"), ("BETX", "beta_x"), ("ALFX", "alpha_x"), ("MUX", "mu_x"), ("BETY", "beta_y"),
                             ("ALFY", "alpha_y"), ("MUY", "mu_y"), ("DX_DELTA", "dx"), ("DPX_DELTA", "dpx"),
                             ("X", "x_co"), ("Y", "y_co")):
        np.testing.assert_allclose(body[tfs_col], csv[csv_col], rtol=1e-9, atol=1e-12, err_msg=tfs_col)
    beta0 = np.sqrt(1 - 1 / j["gamma"] ** 2)
    np.testing.assert_allclose(t["DX"], t["DX_DELTA"] / beta0, rtol=1e-14)
    np.testing.assert_allclose(t["DPX"], t["DPX_DELTA"] / beta0, rtol=1e-14)
    # The lengths add up to the circumference; one turn: the phase advances are the tunes.
    assert t["L"].sum() == pytest.approx(h["LENGTH"], rel=1e-13)
    assert t["S"].iloc[-1] == pytest.approx(h["LENGTH"], rel=1e-14)
    assert t["MUX"].iloc[-1] == pytest.approx(h["Q1"], rel=1e-8)
    assert t["MUY"].iloc[-1] == pytest.approx(h["Q2"], rel=1e-8)
    assert set(t["KEYWORD"]) == {"MARKER", "DEFLECTOR", "DRIFT", "QUADRUPOLE", "RFCAVITY"}


def test_tfs_follows_the_rules_of_a_reader_that_indexes_by_name(optics):
    (h, t), _, _ = optics
    assert "TYPE" in h
    assert all(isinstance(c, str) and " " not in c for c in t.columns)
    assert not t.drop(columns=["NAME", "KEYWORD"]).isna().to_numpy().any()
    frame = t.set_index("NAME", verify_integrity=True)  # raises on a repeated name
    assert frame.loc["QF0:2", "S"] > frame.loc["QF0:1", "S"]
    assert frame.loc["DEF0", "KEYWORD"] == "DEFLECTOR"


def test_python_twiss_names_and_rows_are_the_tfs_file_s():
    sextant = pytest.importorskip("sextant")
    tw = sextant.Ring.preset("hybrid696").twiss()
    assert tw.name[4] == "QF0:1" and tw.name[6] == "QF0:2"
    assert tw["betx", "QF0:2"] == tw.betx[6]
    assert tw["dy", "DEF0"] == 0.0 and tw["x", "DEF0"] == tw.x[2]
    with pytest.raises(KeyError, match="QF0:1"):
        tw["betx", "QF0"]


@pytest.mark.slow  # two spin optics with their tracked checks (a minute under the sanitizers); the writer's
# spin part runs there in the unit test Interchange.TfsSpinPartAddsHeaderLinesAndThreeColumns
def test_tfs_with_spin_has_the_spin_optics_in_its_header_and_n0_along_the_ring(tmp_path):
    """`optics --spin --tfs`: every column of the spin-optics table as a header line (its
    name upper-case; a NaN one named in SPIN_NOT_FINITE), equal to `optics --spin --json`,
    and n0 at every row as SPIN_X, SPIN_Y, SPIN_Z (Xsuite's names), equal to
    Ring.twiss(spin=True) and still readable by the rules above. An EDM of 1e-29 e cm tilts
    n0 far out of the vertical: the closed-orbit rotation is about the sum of the EDM's
    radial rate and the frozen spin's tiny residual vertical one."""
    sextant = pytest.importorskip("sextant")
    sets = ["--set", "species.edm=1e-29"]
    subprocess.run([SX, "optics", "--spin", "--tfs", str(tmp_path / "s.tfs")] + sets, check=True, capture_output=True)
    j = json.loads(subprocess.run([SX, "optics", "--spin", "--json"] + sets, check=True, capture_output=True,
                                  text=True).stdout)["spin"]["cw"]
    h, t = read_tfs(tmp_path / "s.tfs")
    not_finite = h.get("SPIN_NOT_FINITE", "").split()
    for name, value in j.items():
        key = name.upper()
        if isinstance(value, str):
            assert h.get(key, "") == value.replace('"', "'"), key
        elif value is None:
            assert key in not_finite and key not in h, key
        else:
            assert h[key] == pytest.approx(value, rel=1e-13, abs=1e-300), key
    tw = sextant.Ring.preset("hybrid696", set={"species.edm": 1e-29}).twiss(spin=True)
    for col, py in (("SPIN_X", tw.spin_x), ("SPIN_Y", tw.spin_y), ("SPIN_Z", tw.spin_z)):
        np.testing.assert_allclose(t[col], np.append(py, py[-1]), rtol=1e-13, atol=1e-15, err_msg=col)
    assert np.abs(t["SPIN_X"]).min() > 0.5  # tilted toward the radial axis
    assert not t.drop(columns=["NAME", "KEYWORD"]).isna().to_numpy().any()
    t.set_index("NAME", verify_integrity=True)
