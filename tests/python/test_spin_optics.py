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
