"""Spin on the closed orbit (docs/theory.md, "Spin on the closed orbit"): `sextant optics
--spin --json` and Ring.spin_optics against their table (TABLES["spin_optics"]), the EDM
signal against the analytic ring average (test_edm.analytic_rate, derived there), the two
beams' lab-frame signs, and the in-plane rate against tracking a particle on its closed
orbit. Run by ctest (the python test) with SEXTANT_BIN set."""
import json
import os
import subprocess

import numpy as np
import pytest

import sextant
from test_edm import analytic_rate

SX = os.environ.get("SEXTANT_BIN", "build/sextant")


def spin(*sets):
    args = [SX, "optics", "--spin", "--json"]
    for s in sets:
        args += ["--set", s]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)["spin"]


@pytest.mark.slow  # several spin optics of 1 s each: the main build runs it
def test_every_column_for_each_beam_and_python_gives_the_same():
    names = [c[0] for c in sextant.TABLES["spin_optics"]]
    both = spin("beam.direction=both", "species.edm=1e-29")
    assert sorted(both) == ["ccw", "cw"]
    for beam in both.values():
        assert sorted(beam) == sorted(names)
    ring = sextant.Ring.preset("hybrid696", set={"species.edm": 1e-29})
    for direction in ("cw", "ccw"):
        py = ring.spin_optics(direction=direction)
        assert sorted(py) == sorted(names)
        # The beam's predicted rates: optics --spin predicts the scenario's beam, a Ring
        # has none (it says so).
        beam_keys = [k for k in names if "predicted" in k]
        assert both[direction]["predicted_particles"] == 74 and both[direction]["spin_rates_not_predicted"] == ""
        assert both[direction]["predicted_spin_coherence_time"] > 0
        assert py["predicted_particles"] == 0 and py["spin_rates_not_predicted"] == "no beam given"
        assert np.isnan(py["predicted_spin_coherence_time"])
        for k in names:
            if k in beam_keys:
                continue
            if isinstance(py[k], float) and np.isnan(py[k]):
                assert both[direction][k] is None, k
            else:
                assert py[k] == both[direction][k], (direction, k)
    with pytest.raises(sextant.InputError, match="direction"):
        ring.spin_optics(direction="up")


@pytest.mark.slow  # several spin optics of 1 s each: the main build runs it
def test_edm_signal_against_the_ring_average_and_opposite_in_the_two_beams():
    expected = analytic_rate(1e-29)
    both = spin("beam.direction=both", "species.edm=1e-29")
    cw, ccw = both["cw"]["vertical_rate"], both["ccw"]["vertical_rate"]
    # The ring average is exact on the design orbit (the deflectors' field is uniform along
    # it, zero potential): they agree to round-off (measured 4e-16).
    assert abs(cw / expected - 1) < 1e-12, (cw, expected)
    assert abs(ccw / -expected - 1) < 1e-12, (ccw, expected)
    assert abs(cw + ccw) < 1e-12 * abs(cw)
    # The axis tilts to the radial: n0 is mostly radial once the EDM rate exceeds the
    # in-plane one on the design orbit.
    assert abs(both["cw"]["n0_x"]) > 0.9
    off = spin()["cw"]
    assert off["vertical_rate"] == 0.0
    assert off["rate_x"] == 0.0 and off["rate_s"] == 0.0


@pytest.mark.slow  # a tracked particle against the spin optics: the main build runs it
def test_in_plane_rate_against_a_tracked_particle_on_its_closed_orbit():
    """RF off: a particle at delta on its closed orbit turns at Omega_y(delta); the
    closed-orbit expansion in_plane_rate + d delta + d2 delta^2/2 gives it to third order
    (measured: 8.5e-9 relative).
    The particle starts at x = D delta (its closed orbit to first order; the second-order
    offset leaves a betatron amplitude of ~1e-8 m)."""
    ring = sextant.Ring.preset("hybrid696", set={"ring.rf.enabled": False})
    so = ring.spin_optics()
    tw = ring.twiss()
    delta = 1e-4
    p = ring.build_particles(delta=delta, x=tw.dx[0] * delta, px=tw.dpx[0] * delta)
    rate = ring.track(p, 2000, monitor_every=2000, with_progress=False).spin_rate[0]
    predicted = so["in_plane_rate"] + so["d_in_plane_rate_ddelta"] * delta + \
        0.5 * so["d2_in_plane_rate_ddelta2"] * delta ** 2
    # -51.05 rad/s (tests/benchmarks SpinTune.ClosedOrbitRateInHybrid696MatchesFirstOrderEstimate)
    assert rate == pytest.approx(-51.05, abs=0.05)
    assert abs(rate - predicted) < 1e-7 * abs(rate), (rate, predicted)  # measured 8.5e-9


@pytest.mark.slow  # several spin optics of 1 s each: the main build runs it
def test_the_same_bits_on_one_thread_and_two():
    """The betatron terms' tracking runs in parallel, each run by itself and summed in one
    order: the JSON is the same whatever the thread count."""
    out = []
    for n in ("1", "2"):
        r = subprocess.run([SX, "optics", "--spin", "--json"], capture_output=True, text=True,
                           env={**os.environ, "OMP_NUM_THREADS": n})
        assert r.returncode == 0, r.stderr
        out.append(r.stdout)
    assert out[0] == out[1]


SMALL_RING = {"ring.cells": 12, "ring.circumference": 174, "ring.rf.harmonic": 20, "control.pid.enabled": False,
              "beam.particles": 24, "beam.transverse.emittance_x": 1e-9, "beam.transverse.emittance_y": 1e-9}


@pytest.mark.slow  # an optimisation and two short tracked runs: the main build runs it
def test_optimize_from_python_and_the_cli_agree_and_the_tracked_run_confirms_it():
    """sextant.optimize and `sextant optimize --json` are one computation (the same
    optimum to the bit); the confirming run's SCT agrees with the prediction (10 %), and
    Ring.predicted_sct at the optimum is the reported one. A 12-cell version of the
    paper's ring (0.4 s per evaluation; its optimum near -0.03 T/m^2)."""
    sets = dict(SMALL_RING, **{"tracking.duration": 0.005})
    py = sextant.optimize(knobs="sextupole.strength=-0.05:0.01", set=sets)
    args = [SX, "optimize", "--json", "--knobs", "sextupole.strength=-0.05:0.01"]
    for k, v in sets.items():
        args += ["--set", f"{k}={str(v).lower() if isinstance(v, bool) else v}"]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    cli = json.loads(r.stdout)
    assert py["knobs"] == cli["knobs"]
    assert py["converged"] and py["objective"] == "sct"
    (k,) = py["knobs"]
    assert -0.05 < k["optimum"] < 0.01 and k["start"] == 0.0
    assert len(py["history"]) == py["evaluations"] >= 3
    best = max(h["predicted_spin_coherence_time"] for h in py["history"])
    assert py["optimum"]["predicted_spin_coherence_time"] == pytest.approx(best, rel=1e-12)
    assert py["optimum"]["predicted_spin_coherence_time"] > 10 * py["start"]["predicted_spin_coherence_time"]
    # The tracked run at the optimum (its ring.knobs in the JSON) confirms it.
    assert py["ring_knobs"] == f"sextupole.strength={k['optimum']!r}"
    assert py["confirmed"], py["verdict"]
    assert abs(py["sct_ratio"] - 1) < 0.1
    assert py["confirm"]["spin_coherence_time"] == pytest.approx(
        py["sct_ratio"] * py["optimum"]["predicted_spin_coherence_time"], rel=1e-12)
    # Ring.predicted_sct at the optimum's ring.knobs: the optimum's prediction, for the
    # beam the optimiser held fixed (matched to the start's ring: the finite-difference
    # Twiss functions it is matched with move by 1e-9 with the sextupoles).
    start = sextant.scenario(None, sets)
    beam = sextant.Particles.from_scenario(start, sextant.Ring.from_scenario(start))
    ring = sextant.Ring.from_scenario(sextant.scenario(None, dict(sets, **{"ring.knobs": py["ring_knobs"]})))
    assert ring.predicted_sct(beam) == pytest.approx(py["optimum"]["predicted_spin_coherence_time"], rel=1e-12)
    d = ring.spin_optics(beam=beam)
    assert len(d["predicted_rates"]) == 24
    assert np.std(d["predicted_rates"]) == pytest.approx(d["predicted_spin_rate_rms"], rel=1e-12)


def test_optimize_refuses_a_knob_without_bounds_and_an_unpredictable_beam():
    with pytest.raises(sextant.InputError, match="needs its bounds"):
        sextant.optimize(knobs="rf.voltage", set=SMALL_RING, confirm_duration=0)
    with pytest.raises(sextant.InputError, match="no RF"):
        sextant.optimize(knobs="sextupole.qf", set=dict(SMALL_RING, **{"ring.rf.enabled": False}),
                         confirm_duration=0)
    ring = sextant.Ring.preset("hybrid696", set=dict(SMALL_RING, **{"ring.rf.enabled": False}))
    with pytest.raises(sextant.InputError, match="no RF"):
        ring.predicted_sct(ring.build_particles(delta=[1e-4, -1e-4]))


def test_twiss_with_spin_closes_n0_and_says_when_it_has_no_direction():
    """Ring.twiss(spin=True): where nothing turns the spin on the closed orbit (a ring of
    quadrupoles and drifts: no field on the axis) the one-turn rotation is the identity and
    n0 has no direction (NaN columns and the reason); with a uniform vertical field of
    1 nT on the small hybrid ring the spin precesses about the vertical, so n0 is vertical
    everywhere, unit, and closed after one turn."""
    fodo = sextant.Ring()
    for i in range(4):
        fodo.append(sextant.Quadrupole(f"QF{i}", length=0.4, gradient=0.05, family="F"))
        fodo.append(sextant.Drift(f"A{i}", length=5.0))
        fodo.append(sextant.Quadrupole(f"QD{i}", length=0.4, gradient=-0.05, family="D"))
        fodo.append(sextant.Drift(f"B{i}", length=5.0))
    frozen = fodo.twiss(spin=True)
    assert np.all(np.isnan(frozen.spin_y)) and "identity" in frozen.spin_axis_undefined
    assert frozen.spin_tune == 0.0
    ring = sextant.Ring.preset("hybrid696", set=dict(SMALL_RING, **{"ring.imperfections.vertical_field": 1e-9}))
    tw = ring.twiss(spin=True)
    assert tw.spin_axis_undefined == "" and len(tw.spin_x) == len(tw.s)
    n = np.stack([tw.spin_x, tw.spin_y, tw.spin_z])
    assert np.allclose(np.linalg.norm(n, axis=0), 1.0, atol=1e-12)
    assert np.all(np.abs(tw.spin_y) > 1 - 1e-9)
    assert np.allclose(n[:, -1], n[:, 0], atol=1e-12)
    assert tw.spin_tune == pytest.approx(tw.spin_optics["spin_tune"], rel=1e-15)
    assert tw.spin_tune * 2 * np.pi / tw.spin_optics["turn_time"] == pytest.approx(
        abs(tw.spin_optics["in_plane_rate"]), rel=1e-9)
    assert list(tw.to_pandas().columns[-3:]) == ["spin_x", "spin_y", "spin_z"]


def test_spin_tune_vs_delta_and_actions_against_the_spin_optics():
    """Ring.spin_tune_vs: the closed orbits' rates at delta = 0, +-1e-4 give the spin
    optics' in-plane rate and (by their central difference) its delta derivative within
    its truncation estimate; the action dependence is the spin optics' K_x, K_y."""
    ring = sextant.Ring.preset("hybrid696", set=SMALL_RING)
    so = ring.spin_optics()
    v = ring.spin_tune_vs(delta=[-5e-5, 0.0, 5e-5])
    assert v["in_plane_rate"][1] == so["in_plane_rate"]
    assert v["spin_tune"][1] == so["spin_tune"]
    # A three-point difference at half the spin optics' step: its truncation is a quarter
    # of the three-point one at the full step, which is the reported error of the
    # five-point derivative.
    d1 = (v["in_plane_rate"][2] - v["in_plane_rate"][0]) / 1e-4
    assert abs(d1 - so["d_in_plane_rate_ddelta"]) < 0.5 * so["d_in_plane_rate_ddelta_error"]
    a = ring.spin_tune_vs(jx=[0.0, 1e-8], jy=[2e-8, 0.0])
    assert a["averaged_in_plane_rate"] == pytest.approx(
        [so["in_plane_rate"] + 2e-8 * so["averaged_in_plane_rate_per_jy"],
         so["in_plane_rate"] + 1e-8 * so["averaged_in_plane_rate_per_jx"]], rel=1e-14)
    z = ring.spin_tune_vs(jz=3e-8)
    assert z["averaged_in_plane_rate"] == pytest.approx(
        so["in_plane_rate"] + 3e-8 * so["averaged_in_plane_rate_per_jz"], rel=1e-14)


@pytest.mark.slow  # two spin optics of 2 s each: the main build runs it
def test_optics_warns_where_the_averaged_formula_is_off():
    """The synchrotron-averaged K is measured beside the formula (docs/theory.md, "Spin on
    the closed orbit"): with a radial field of 1 nT the formula's vertical K is 20 % below
    the tracked one, and optics --spin says so on stderr and in averaged_formula_off; on
    the ideal ring both agree and nothing is said."""
    for sets, off in ((["ring.imperfections.radial_field=1e-9"], True), ([], False)):
        args = [SX, "optics", "--spin", "--json"] + [a for s in sets for a in ("--set", s)]
        r = subprocess.run(args, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        cw = json.loads(r.stdout)["spin"]["cw"]
        assert cw["averaged_not_tracked"] == ""
        said = "warning: spin optics (cw): the synchrotron-averaged formula is off: vertical" in r.stderr
        assert said == off, r.stderr
        assert (cw["averaged_formula_off"] != "") == off, cw["averaged_formula_off"]
        if off:
            k_f, k_t = cw["averaged_vertical_rate_per_delta_hat2"], cw["tracked_averaged_vertical_rate_per_delta_hat2"]
            assert k_f / k_t == pytest.approx(0.80, abs=0.02)
        else:
            k_f, k_t = cw["averaged_in_plane_rate_per_delta_hat2"], cw["tracked_averaged_in_plane_rate_per_delta_hat2"]
            assert k_f / k_t == pytest.approx(1.0, abs=5e-3)


def test_invariant_spin_field_api():
    """Ring.invariant_spin_field: shapes follow the broadcast points, the maps and the
    elements agree, the ccw beam's field is its own, and what it cannot do it says."""
    ring = sextant.Ring.from_scenario(sextant.scenario(None, set={"reference.momentum": 800}))
    y = np.linspace(-1e-3, 1e-3, 3)
    d = ring.invariant_spin_field(x=1e-3, y=y[:, None], py=np.array([0.0, 1e-5])[None, :], turns=512)
    assert d["n"].shape == (3, 2, 3) and d["n_linear"].shape == (3, 2, 3) and d["n_error"].shape == (3, 2)
    assert d["why"] == "" and d["linear_why"] == "" and d["maps"]
    assert np.allclose(np.linalg.norm(d["n"], axis=-1), 1.0, atol=1e-15)
    assert np.all(np.linalg.norm(d["n"] - d["n_linear"], axis=-1) <= d["n_linear_error"])
    assert d["linear_coefficients"].shape == (3, 4)
    e = ring.invariant_spin_field(x=1e-3, y=1e-3, turns=512, order=0)
    assert not e["maps"] and np.isnan(e["map_spin_error"])
    assert np.linalg.norm(e["n"] - d["n"][2, 0]) < 1e-14
    ccw = ring.invariant_spin_field(x=1e-3, y=1e-3, turns=512, direction="ccw")
    assert ccw["why"] == "" and np.isfinite(ccw["n"]).all()
    frozen = sextant.Ring.preset("hybrid696").invariant_spin_field(x=1e-3, y=1e-3, turns=512)
    assert "frozen spin" in frozen["why"] and np.isnan(frozen["n"]).all()
    assert "beyond the first order's domain" in frozen["linear_why"] and np.isnan(frozen["n_linear"]).all()
    # A point outside the aperture is lost: NaN in both methods, counted neither as
    # converged nor as beyond the first order's domain.
    far = ring.invariant_spin_field(x=[1e-3, 0.5], turns=512)
    assert list(far["lost"]) == [False, True] and np.isnan(far["n"][1]).all() and np.isnan(far["n_linear"][1]).all()
    assert np.isfinite(far["n"][0]).all() and far["linear_why"] == ""
    # Maps outside their domain (order 1 at 1 cm: 4e-6 in the spin after 64 turns) refuse
    # the average; order 3 is within 1e-9 to the aperture here (1.3e-10 at 5 cm).
    low = ring.invariant_spin_field(x=[1e-3, 1e-2], y=[0, 1e-2], turns=512, order=1)
    assert "outside their domain" in low["why"] and np.isnan(low["n"]).all() and low["map_spin_error"] > 1e-9
    assert np.isfinite(low["n_linear"][0]).all()  # the first order does not use the maps
    with pytest.raises(sextant.InputError, match="turns must be in"):
        ring.invariant_spin_field(turns=10)
    with pytest.raises(sextant.InputError, match="cw"):
        ring.invariant_spin_field(direction="up")


@pytest.mark.slow  # 500 turns tracked and a spin optics (13 s under the sanitizers): the main build runs it
def test_synchrotron_action_coefficient_against_the_tracked_ellipse():
    """beta_z = |eta| c / (beta0 omega_s) is the tracked synchrotron ellipse's tau_max /
    ptau_max (element tracking with RF, a small amplitude), and K_z J_z = K delta_hat^2
    for that particle: the columns' convention, ptau = beta0 delta."""
    ring = sextant.Ring.preset("hybrid696")
    so = ring.spin_optics(track_average=False)
    co = ring.closed_orbit(1e-5)  # on its closed orbit: no betatron part in tau
    p = ring.build_particles(delta=1e-5, x=co[0], px=co[1])
    ptau0 = p.ptau[0]
    turns = int(1.2 / ring.twiss().synchrotron_tune)
    res = ring.track(p, turns, monitor_every=1, with_progress=False)
    beta_z = np.max(np.abs(res.tau[0])) / ptau0
    assert abs(beta_z / so["beta_z"] - 1) < 1e-3, (beta_z, so["beta_z"])  # measured 1.8e-4
    jz = 0.5 * ptau0 ** 2 * so["beta_z"]
    k = so["averaged_in_plane_rate_per_delta_hat2"]
    assert abs(so["averaged_in_plane_rate_per_jz"] * jz / (k * 1e-5 ** 2) - 1) < 1e-4
    assert so["averaged_in_plane_rate_per_jz_error"] > 0


@pytest.mark.slow  # an optimisation of 30 evaluations: the main build runs it
def test_optimize_zeroes_chosen_coefficients_by_their_table_names():
    """objective="zero:NAME,...": the spin-optics table's columns by name, zeroed by two
    families (the optimum's own columns say so); a name not in the table, or an unknown
    objective, is refused with exit 2 and the list."""
    names = "averaged_in_plane_rate_per_delta_hat2,averaged_in_plane_rate_per_jy"
    o = sextant.optimize(knobs="sextupole.qf=-0.1:0.1,sextupole.qd=-0.1:0.1", objective="zero:" + names,
                         set=SMALL_RING, confirm_duration=0)
    assert o["converged"] and o["objective"] == "zero" and o["zeroed"] == names.split(",")
    for n in names.split(","):
        assert abs(o["optimum"][n]) < 1e-4 * abs(o["start"][n]), (n, o["optimum"][n], o["start"][n])
    r = subprocess.run([SX, "optimize", "--knobs", "sextupole.qf", "--objective", "zero:no_such_column"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "not a column of the spin optics" in r.stderr and "beta_z" in r.stderr, r.stderr
    r = subprocess.run([SX, "optimize", "--knobs", "sextupole.qf", "--objective", "polarization"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "zero:NAME" in r.stderr, r.stderr
