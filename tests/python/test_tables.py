"""The result tables (run/result_tables.hpp, sextant.TABLES) against every output that
shows them: particles.csv, timeseries.csv, run.h5 (names and units), summary.json's
scalars and per-beam entries and sextant.Run, for a one-beam and a two-beam run. A column added to a
table, or dropped from one output, fails here."""
import csv
import json

import h5py
import numpy as np
import pytest

import sextant

RUNS = {
    "one": {"beam.particles": 3, "tracking.duration": 1e-3, "ring.monitors": True, "control.pid2.enabled": True,
            "control.pid.knob": "sextupole.qf"},
    "two": {"beam.particles": 3, "tracking.duration": 1e-3, "ring.monitors": True, "beam.direction": "both"},
}


def columns(table):
    return [c[0] for c in sextant.TABLES[table]]


def text(attr):
    return attr.decode() if isinstance(attr, bytes) else str(attr)


def units(table):
    return {c[0]: c[1] for c in sextant.TABLES[table]}


@pytest.mark.parametrize("which", sorted(RUNS))
def test_every_table_in_every_output(tmp_path, which):
    out = tmp_path / which
    r = sextant.run(set=RUNS[which], output=out, with_progress=False)
    beams = list(r.beams)  # names, in the run's order
    assert beams == (["cw"] if which == "one" else ["cw", "ccw"])
    n = sum(r.beams[b]["particles"] for b in beams)
    assert n == 3 * len(beams)

    # particles.csv: the particle table between index and beam, one row per particle of
    # every beam; sextant.Run the same rows.
    rows = list(csv.reader(open(out / "particles.csv")))
    assert rows[0] == ["index"] + columns("particles") + ["beam"]
    body = rows[1:]
    assert len(body) == n
    for k, name in enumerate(rows[0]):
        got = r.particles[name]
        assert len(got) == n, name
        for i, row in enumerate(body):
            if name in ("beam", "lost_element"):
                assert str(got[i]) == row[k], (name, i)
            else:
                assert float(got[i]) == pytest.approx(float(row[k]), rel=1e-11, abs=1e-300), (name, i)
    assert [row[-1] for row in body] == [b for b in beams for _ in range(3)]

    # timeseries.csv and Run.control: the control table, per-family columns for the second family.
    head = next(csv.reader(open(out / "timeseries.csv")))
    families = 2 if which == "one" else 1
    per_family = ["error", "p_term", "i_term", "d_term", "ks_set", "ks_applied", "signal"]
    assert head == columns("control") + [f"{c}_2" for c in per_family if families == 2]
    assert set(r.control) == set(head)

    # run.h5: every beam's turn, particle and monitor tables with their units; the control table.
    with h5py.File(out / "run.h5", "r") as f:
        assert text(f.attrs["beam_names"]).split(",") == beams
        for b in beams:
            root = f if b == beams[0] else f[b]
            for table, group in (("turns", "turn"), ("particles", "particle_results")):
                for name, unit in units(table).items():
                    if name == "lost_element":
                        continue  # text: particles.csv only
                    ds = root[group][name]
                    assert text(ds.attrs["unit"]) == unit, (b, table, name)
            mons = r.beam_monitors(b)
            assert len(mons) > 0 and set(mons) == set(root["monitors"])
            for m in mons:
                assert set(root["monitors"][m]) == set(columns("monitors"))
                for c in columns("monitors"):
                    assert np.array_equal(root["monitors"][m][c][:].ravel(), mons[m][c]), (b, m, c)
            tb = r.beam_turns(b)
            for c in columns("turns"):
                assert np.array_equal(root["turn"][c][:].ravel(), tb[c]), (b, c)
        assert set(head) == set(f["control"])

    # summary.json's scalars, their units and Run.summary / Run.<name>: the summary table.
    s = json.load(open(out / "summary.json"))
    optional = {"resumed_from_turn", "loop_rate_slope", "response_matrix", "response_matrix_error", "controller_period", "edm_estimate",
                "vertical_spin_rate_sum", "vertical_orbit_separation",
                "pace_factor", "pace_lag_max", "pace_lag_mean", "pace_periods", "pace_late_periods",
                "gas_angle_per_turn", "gas_energy_loss_per_turn", "gas_single_scattering_lifetime",
                "rf_noise_phase_diffusion", "rf_noise_amplitude_growth_rate",
                "ibs_rate_x", "ibs_rate_y", "ibs_rate_z", "ibs_coulomb_log", "ibs_bunch_length",
                "ibs_final_emittance_x", "ibs_final_emittance_y", "ibs_final_sigma_delta", "ibs_rate_updates",
                "polarimeter_figure_of_merit", "polarimeter_mean_analysing_power"}
    scalars = [name for name in columns("summary") if name in s]
    assert set(columns("summary")) - set(scalars) <= optional
    assert ({"edm_estimate", "vertical_orbit_separation"} <= set(scalars)) == (which == "two")
    assert set(r.summary) == set(scalars)
    for name, unit in units("summary").items():
        if name in s and unit:
            assert s["units"][name] == unit, name
    for name in scalars:
        want, got = s[name], r.summary[name]
        if name != "particles":
            assert getattr(r, name) == got or (got != got and getattr(r, name) != getattr(r, name)), name
        if name == "wall_seconds":
            continue
        if isinstance(want, (bool, str, int)) or want is None:
            assert (want is None and not np.isfinite(got)) or got == want, name
        else:
            assert got == pytest.approx(want, rel=1e-15), name
    other = set(s) - set(scalars)
    assert other <= {"units", "beams", "rate_vs_delta", "families", "numerics", "map", "warnings",
                     "spin_rate_definition", "vertical_orbit_separation_at_monitors"}, other

    # summary.json beams.NAME and Run.beams: the beam table (and the direction).
    assert set(s["beams"]) == set(beams)  # (a JSON object: its keys sorted)
    for b in beams:
        assert set(s["beams"][b]) == set(columns("beams"))
        assert set(r.beams[b]) == set(columns("beams")) | {"direction"}
        for c in columns("beams"):
            want = s["beams"][b][c]
            got = r.beams[b][c]
            assert (want is None and not np.isfinite(got)) or got == pytest.approx(want, rel=1e-15), (b, c)


def test_scan_table_in_scan_csv_and_python(tmp_path):
    out = tmp_path / "scan"
    s = sextant.scan(None, "ring.sextupole.strength", [-0.0016, -0.0014], output=out, with_progress=False,
                     set={"beam.particles": 3, "tracking.duration": 5e-4})
    rows = list(csv.reader(open(out / "scan.csv")))
    cols = columns("scan")
    assert rows[0] == ["ring.sextupole.strength"] + cols[1:]
    assert len(rows) == 3
    for k, name in enumerate(cols):
        got = getattr(s, name + ("s" if name == "value" else ""))
        assert len(got) == 2, name
        for i in range(2):
            assert float(got[i]) == pytest.approx(float(rows[1 + i][k]), rel=1e-11, abs=1e-300), (name, i)
