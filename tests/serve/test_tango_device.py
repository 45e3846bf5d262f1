"""The Tango face of `sextant serve` (sextant.serve.tango_device over a RingSession), with
PyTango's own DeviceTestContext (no Tango database): an outside client starts the ring,
writes the sextupole setpoint while the paced run goes on, reads it back after the next
controller period, and the device's readouts and setpoint log show the change there.
A ctest of its own (serve_tango): PyTango's omniORB threads are left out of the
sanitizer build's Python run."""
import json
import time

import pytest

import tango  # noqa: E402  (python3-tango: scripts/install-deps.sh)
from tango import DevState  # noqa: E402
from tango.test_context import DeviceTestContext  # noqa: E402

from sextant.serve import tango_device  # noqa: E402

SETS = {"tracking.duration": 0.002, "output.hdf5": False, "output.figures": False}


def wait_for(cond, timeout=60.0):
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout, "timed out"
        time.sleep(0.005)


def test_a_client_sets_the_sextupoles_and_reads_them_back():
    device = tango_device(None, SETS, pace="0.001")
    with DeviceTestContext(device, process=True, timeout=30) as ring:
        assert ring.state() == DevState.ON
        assert json.loads(ring.Knobs()) == ["sextupole.strength"]
        ring.Start()
        wait_for(lambda: ring.period >= 3)
        assert ring.state() == DevState.RUNNING
        written_after = ring.period
        ring.sextupole_strength = -0.002
        wait_for(lambda: ring.state() != DevState.RUNNING or ring.period >= written_after + 2)
        assert ring.sextupole_strength == -0.002
        assert ring.time > 0 and ring.mean_sx == ring.mean_sx  # a number, not NaN
        # Any other knob of the ring: the RF voltage, set directly, read back.
        assert ring.ReadKnob("rf.voltage") == 1890.0
        rf_after = ring.period
        ring.SetKnob(["rf.voltage", "2500"])
        wait_for(lambda: ring.state() != DevState.RUNNING or ring.period >= rf_after + 2)
        assert ring.ReadKnob("rf.voltage") == 2500.0 and json.loads(ring.RingKnobs())["rf.voltage"] == 2500.0
        wait_for(lambda: ring.state() != DevState.RUNNING)
        assert ring.state() == DevState.OFF
        (period, t, knob, value), (_, _, rf_knob, rf_value) = json.loads(ring.SetpointLog())
        assert (rf_knob, rf_value) == ("rf.voltage", 2500.0)
        assert (knob, value) == ("sextupole.strength", -0.002) and written_after < period <= written_after + 2
        readouts = json.loads(ring.Readouts())
        assert len(readouts) == ring.period == 19  # 516 turns of 2 ms, 26 turns a period
        # The period that took the setpoint still shows the old value (it is applied for the
        # period after it), every later one the new.
        assert readouts[period - 1]["knobs"][knob] == 0.0
        assert all(r["knobs"][knob] == -0.002 for r in readouts[period:])
        with pytest.raises(tango.DevFailed, match="no knob 'quadrupole.gradent'"):
            ring.SetKnob(["quadrupole.gradent", "0.05"])
        with pytest.raises(tango.DevFailed, match="no knob 'rf.volts'"):
            ring.ReadKnob("rf.volts")


def test_sextant_serve_runs_a_device_server_a_client_reaches():
    import os
    import socket
    import subprocess
    with socket.socket() as s:
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    sx = os.environ.get("SEXTANT_BIN", "build/sextant")
    server = subprocess.Popen([sx, "serve", "--port", str(port), "--pace", "0.001", "--set", "tracking.duration=0.001",
                               "--set", "output.hdf5=false"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert "sextant/ring/1" in server.stdout.readline()
        proxies = []
        wait_for(lambda: _reachable(f"tango://localhost:{port}/sextant/ring/1#dbase=no", proxies))
        ring = proxies[0]
        ring.Start()
        wait_for(lambda: ring.period >= 2)
        ring.sextupole_strength = -0.001
        wait_for(lambda: ring.state() != DevState.RUNNING)
        assert ring.sextupole_strength == -0.001 and ring.state() == DevState.OFF
    finally:
        server.kill()
        server.wait()
    bad = subprocess.run([sx, "serve", "--set", "tracking.pace=soon"], capture_output=True, text=True)
    assert bad.returncode == 2 and "tracking.pace" in bad.stderr


def _reachable(name, out):
    try:
        proxy = tango.DeviceProxy(name)
        proxy.ping()
    except tango.DevFailed:
        return False
    out.append(proxy)
    return True
