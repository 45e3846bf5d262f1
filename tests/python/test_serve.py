"""sextant serve's protocol-neutral layer (sextant.serve.RingSession): an outside client
writes a setpoint while the paced run goes on; the loop takes it at the next controller
period, the run's control table shows it from there, the session's log records it, and
the log replayed gives the session's run bit for bit. The Tango device over it:
tests/serve/test_tango_device.py."""
import time

import numpy as np
import pytest

import sextant
from sextant.serve import RingSession, replay_controller

# 2 ms of storage (20 controller periods of 0.1 ms) paced at 1/1000 of the beam's speed:
# about 2 s of wall time, long enough for a client to act between periods.
SETS = {"tracking.duration": 0.002, "output.hdf5": False, "output.figures": False}


def wait_for(cond, timeout=60.0):
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.002)


@pytest.mark.slow
def test_a_setpoint_from_outside_acts_at_the_next_period_and_replays_bit_for_bit():
    s = RingSession(None, SETS, pace="0.001")
    assert s.knobs() == ["sextupole.strength"]
    assert {"quadrupole.gradient", "rf.voltage", "imperfections.vertical_field"} <= set(s.ring_knobs())
    with pytest.raises(KeyError, match="no knob 'quadrupole.gradent'"):
        s.set("quadrupole.gradent", 0.05)
    s.start()
    wait_for(lambda: (s.latest() or {}).get("period", 0) >= 3)
    asked_after = s.latest()["period"]
    s.set("sextupole.strength", -0.002)
    wait_for(lambda: not s.running() or s.latest()["period"] >= asked_after + 2)
    assert s.readback("sextupole.strength") == -0.002
    # Another knob of the ring (a stray vertical field), set directly.
    field_after = s.latest()["period"]
    s.set("imperfections.vertical_field", 2e-9)
    wait_for(lambda: not s.running() or s.latest()["period"] >= field_after + 2)
    assert s.readback("imperfections.vertical_field") == 2e-9
    s.wait()
    assert s.error is None and s.result is not None
    assert len(s.setpoint_log) == 2
    fp, _, fknob, fvalue = s.setpoint_log[1]
    assert (fknob, fvalue) == ("imperfections.vertical_field", 2e-9)
    # Taken at the end of period fp: the field of every period after it.
    vf = s.result.control["vertical_field"]
    assert np.all(vf[:fp] == 0.0) and np.all(vf[fp:] == 2e-9)
    period, t, knob, value = s.setpoint_log[0]
    assert (knob, value) == ("sextupole.strength", -0.002)
    # The next period after the write (a write between periods p and p+1 is taken at p+1).
    assert asked_after < period <= asked_after + 2
    ks = s.result.control["ks_set"]
    assert ks[period - 1] == -0.002 and ks[period - 2] == 0.0 and np.all(ks[period - 1:] == -0.002)
    assert s.result.control["time"][period - 1] == pytest.approx(t, rel=1e-12)
    assert s.result.summary["pace_factor"] == 0.001
    # The log replayed, unpaced: the same run to the bit.
    again = sextant.run(None, set=SETS, controller=replay_controller(s.setpoint_log, {"sextupole.strength": 0.0}))
    np.testing.assert_array_equal(again.particles["spin_rate"], s.result.particles["spin_rate"])
    np.testing.assert_array_equal(again.control["mean_sx"], s.result.control["mean_sx"])


def test_a_session_stops_at_the_next_period():
    s = RingSession(None, dict(SETS, **{"tracking.duration": 1.0}), pace="0.001")
    s.start()
    wait_for(lambda: (s.latest() or {}).get("period", 0) >= 2)
    s.stop(timeout=60)
    assert not s.running() and s.error is None and s.result is None
    assert 2 <= s.latest()["period"] < 100


def test_bad_input_is_refused_before_the_run():
    with pytest.raises(sextant.InputError, match="tracking.pace"):
        RingSession(None, SETS, pace="soon")


@pytest.mark.slow
def test_lock_step_an_outside_pid_is_the_builtin_loop_to_the_bit():
    # A client thread running the built-in law (control/pid.hpp, as client.py of
    # examples/outside-loop does over Tango) through the session's methods alone.
    s = RingSession(None, SETS, pace="as_fast_as_possible", lock_step=True)
    s.start()
    offset, e1, n = None, 0.0, 0
    while s.wait_period(n + 1, timeout=30) >= n + 1:
        r = s.latest()
        if offset is None:
            offset = r["knobs"]["sextupole.strength"]
        e = 0.0 - r["measured"]
        diff = e - e1 if n > 0 else 0.0
        s.set("sextupole.strength", offset + 300.0 * e + 0.0 * (e * r["period_s"]) + 300.0 * diff)
        s.step()
        e1, n = e, n + 1
    s.wait()
    assert s.error is None and n == 19
    builtin = sextant.run(None, set=SETS)
    for c in ("ks_set", "ks_applied", "mean_sx"):
        np.testing.assert_array_equal(s.result.control[c], builtin.control[c])
    np.testing.assert_array_equal(s.result.particles["spin_rate"], builtin.particles["spin_rate"])
