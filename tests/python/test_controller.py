"""User controllers: a Python callable in place of the built-in PID. A Python copy of the
built-in PID (positional form, e_diff = e_n - e_{n-1} per period, the paper's eq. 4 as
sextant reproduces it; control/pid.hpp) must give the built-in run's bits, on 1 and 2
threads and under mpirun -np 2 (the callback on rank 0, its output broadcast)."""
import json
import traceback
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import sextant

# The paper's headline PID beam (the default study), shortened to 2 ms: 19 periods.
SHORT = {"tracking.duration": 2e-3, "output.hdf5": False}


class PythonPid:
    """Positional PID, K_I = 0, as control/pid.hpp computes it, operation for operation:
    output = offset + K_P e + K_I e_tot + K_D (e_n - e_{n-1}), offset = the knob's
    initial value, e = 0 - measured."""

    def __init__(self, kp=300.0, ki=0.0, kd=300.0):
        self.kp, self.ki, self.kd = kp, ki, kd
        self.offset = None
        self.e1 = 0.0
        self.e_tot = 0.0
        self.n = 0
        self.calls = 0

    def __call__(self, m):
        self.calls += 1
        if self.offset is None:
            self.offset = m.knobs["sextupole.strength"]
        e = 0.0 - m.measured
        diff = e - self.e1 if self.n > 0 else 0.0
        p = self.kp * e
        d = self.kd * diff
        self.e_tot = self.e_tot + e * m.period
        out = self.offset + p + self.ki * self.e_tot + d
        self.e1 = e
        self.n += 1
        return {"sextupole.strength": out}


def same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("threads", [1, 2])
def test_python_pid_gives_the_builtin_bits(threads):
    builtin = sextant.run(set=SHORT, threads=threads)
    pid = PythonPid()
    user = sextant.run(set=SHORT, threads=threads, controller=pid)
    assert pid.calls == len(builtin.control["time"]) == 19
    for c in sextant.PARTICLE_COLUMNS:
        assert same_bits(builtin.particles[c], user.particles[c]), c
    for c in ("mean_sx", "ks_set", "ks_applied"):
        assert same_bits(builtin.control[c], user.control[c]), c
    assert user.final_sextupole_strength == builtin.final_sextupole_strength
    assert user.final_sextupole_strength != 0.0  # the loop acted


def test_controller_sees_the_measurement_and_can_hold_a_knob():
    seen = []

    def hold(m):
        seen.append((m.time, m.measured, m.window_sx, m.noise, m.period, dict(m.knobs)))
        return 0.0015

    r = sextant.run(set=SHORT, controller=hold)
    assert len(seen) == 19
    t, measured, window, noise, period, knobs = seen[-1]
    assert period == pytest.approx(1e-4, rel=0.02)  # 26 turns of 3.88 us
    assert t == pytest.approx(19 * period)
    assert measured == window and noise == 0.0
    assert list(knobs) == ["sextupole.strength"]
    assert r.final_sextupole_strength == 0.0015


def test_a_counting_polarimeter_gives_the_controller_its_error_and_the_run_its_counts():
    # The counting model (docs/theory.md, "A polarimeter that counts"): the controller
    # gets the window's estimate and its error from the counts, which the control table
    # carries beside the intensity.
    seen = []

    def hold(m):
        seen.append((m.measured, m.measured_error, m.window_sx, m.noise))
        return 0.0

    cfg = dict(SHORT, **{"control.polarimeter.model": "counting", "control.polarimeter.window": "period",
                         "beam.intensity": 1e13})
    r = sextant.run(set=cfg, controller=hold)
    c = r.control
    assert len(seen) == 19
    for k, (measured, error, window, noise) in enumerate(seen):
        assert measured == c["measured_sx"][k] and error == c["measured_sx_error"][k]
        assert noise == measured - window
        up, down = c["counts_up"][k], c["counts_down"][k]
        # 1e13 stored, 1000 s, 1 %: 1e4 counted per 0.1 ms period, half in the down-up pair.
        assert 4000 < up + down < 6000
        eps = (down - up) / (down + up)
        assert measured == eps / 0.6
        assert error == pytest.approx(np.sqrt((1 - eps * eps) / (down + up)) / 0.6, rel=1e-12)
    assert c["intensity"][-1] == pytest.approx(1e13 * np.exp(-c["time"][-1] / 1000.0), rel=1e-12)
    assert set(sextant.COUNTING_COLUMNS) <= set(c) and "counts_up" in sextant.COUNTING_COLUMNS
    # The Gaussian model's table has none of them, and its stated error is its noise's rms.
    assert "counts_up" not in sextant.run(set=SHORT).control
    seen.clear()
    sextant.run(set=dict(SHORT, **{"control.polarimeter.noise": 1e-4}), controller=hold)
    assert all(e == 1e-4 for _, e, _, _ in seen)


def test_a_controller_error_ends_the_run_with_its_own_exception(tmp_path):
    # It came back as InputError("controller raised RuntimeError: ...") with the
    # traceback pasted into the message.
    calls = []

    def broken(m):
        calls.append(m.time)
        if len(calls) == 3:
            raise RuntimeError("polarimeter offline")
        return m.knobs

    with pytest.raises(RuntimeError, match="^polarimeter offline$") as err:
        sextant.run(set=SHORT, controller=broken, output=tmp_path / "run")
    assert any(f.name == "broken" for f in traceback.extract_tb(err.value.__traceback__))
    # The run stopped there (as Ctrl-C stops it), its partial outputs written, not complete.
    assert len(calls) == 3
    summary = json.load(open(tmp_path / "run" / "summary.json"))
    assert summary["complete"] is False and summary["turns"] < 2 * 26 * 4
    # What the controller returns that the loop cannot take is the loop's InputError.
    with pytest.raises(sextant.InputError, match="not a number"):
        sextant.run(set=SHORT, controller=lambda m: "fast")
    # A misspelt knob is named as unknown, with the knob it was meant to be.
    with pytest.raises(sextant.InputError, match=r"unknown knob\(s\) \['sextupole.strenght'\] "
                                                 r"\('sextupole.strenght': did you mean 'sextupole.strength'\?\)"):
        sextant.run(set=SHORT, controller=lambda m: {"sextupole.strenght": 0.0})
    with pytest.raises(sextant.InputError, match="not a number, sequence or dict"):
        sextant.run(set=SHORT, controller=lambda m: None)


MPI_SCRIPT = r"""
import json, sys
sys.path.insert(0, {test_dir!r})
import sextant
from test_controller import PythonPid, SHORT
r = sextant.run(set=SHORT, threads=1, controller=PythonPid())
assert sextant._sextant.mpi_init()[1] == 2  # the run was split over two ranks
if {rank_var!r} and __import__("os").environ.get({rank_var!r}, "0") == "0":
    json.dump({{"spin_rate": r.particles["spin_rate"].tobytes().hex(),
               "ks": r.control["ks_set"].tobytes().hex(),
               "final": r.final_sextupole_strength.hex()}}, open({out!r}, "w"))
"""


def test_python_pid_under_mpirun_np2_gives_the_single_process_bits(tmp_path):
    mpirun = os.environ.get("MPIEXEC") or shutil.which("mpirun")
    if not mpirun or not sextant._sextant.built_with_mpi:
        pytest.skip("no MPI in this build")
    out = tmp_path / "rank0.json"
    script = tmp_path / "mpi_controller.py"
    script.write_text(MPI_SCRIPT.format(test_dir=os.path.dirname(__file__), rank_var="OMPI_COMM_WORLD_RANK",
                                        out=str(out)))
    cmd = [mpirun, "--oversubscribe", "-np", "2"]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    p = subprocess.run(cmd + [sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    got = json.load(open(out))
    ref = sextant.run(set=SHORT, threads=1)
    assert got["spin_rate"] == ref.particles["spin_rate"].tobytes().hex()
    assert got["ks"] == ref.control["ks_set"].tobytes().hex()
    assert got["final"] == ref.final_sextupole_strength.hex()


# Two families on two signals (control.scheme = response_matrix, docs/theory.md, "Several
# families"): the beam and a pilot bunch of four times its vertical emittance; the matrix
# given (so no test runs), 4 ms of storage.
TWO = {"beam.particles": 12, "beam.momentum.sigma": 1e-4, "beam.transverse.emittance_x": 1e-7,
       "beam.transverse.emittance_y": 1e-7, "beam.pilot.particles": 12, "beam.pilot.emittance_y_factor": 4,
       "control.pid.knob": "sextupole.qf", "control.pid2.enabled": True, "control.pid2.kp": 30,
       "control.pid2.kd": 30, "control.scheme": "response_matrix",
       "control.response.matrix": "30.5 3.95; -368 425", "tracking.duration": 4e-3, "output.hdf5": False}


def decoupled_loop(targets=(0.0, 0.0), gains=((300.0, 300.0), (30.0, 30.0))):
    # The built-in law in Python: e_b = target_b - signal b (targets None: the run's), the decoupled errors W e with
    # W = diag(R) R^-1 (numpy's inverse: the knobs agree to round-off, not bit for bit),
    # each family's positional PD (the built-in gains) on its own.
    state = {"offset": None, "e1": None, "calls": []}

    def decoupled(m):
        state["calls"].append((m.time, m.response))
        R = np.array(m.response)
        W = np.diag(np.diag(R)) @ np.linalg.inv(R)
        e = W @ (np.array(m.targets if targets is None else targets) - np.array(m.signals))
        if state["offset"] is None:
            state["offset"] = list(m.knobs.values())
        diff = e - state["e1"] if state["e1"] is not None else np.zeros(2)
        state["e1"] = e
        return [state["offset"][f] + gains[f][0] * e[f] + gains[f][1] * diff[f] for f in range(2)]

    return decoupled, state


def test_a_python_decoupled_loop_gives_the_builtin_knobs():
    decoupled, _ = decoupled_loop()
    builtin = sextant.run(set=TWO)
    user = sextant.run(set=TWO, controller=decoupled)
    assert list(builtin.beams) == ["cw", "pilot"]
    assert builtin.summary["response_matrix"] == "30.5 3.9500000000000002; -368 425"
    for c in ("ks_applied", "ks_applied_2"):
        np.testing.assert_allclose(user.control[c], builtin.control[c], rtol=1e-9, atol=1e-15)
    # Each family's signal in the control table: the beam's <s_x> is the measured one.
    assert np.array_equal(builtin.control["signal"], builtin.control["measured_sx"])
    assert not np.array_equal(builtin.control["signal_2"], builtin.control["measured_sx"])
    assert abs(builtin.control["ks_applied_2"][-1]) > 1e-5  # the second loop acted


def test_a_python_loop_closes_on_the_matrix_the_builtin_lock_in_measured():
    # control.response.measure = lock_in: the built-in dither (half period two synchrotron
    # periods, 35 controller periods; one cycle: 140 periods) measures the matrix with the
    # loops open; the controller is first called when they close, with that matrix and
    # the targets shifted by each signal's value at the close (as the built-in loop's),
    # and gives the built-in loop's knobs.
    keys = {k: v for k, v in TWO.items() if k != "control.response.matrix"}
    keys.update({"control.response.measure": "lock_in", "control.response.cycles": 1, "tracking.duration": 0.02,
                 "control.pid.kp": 100, "control.pid.kd": 100, "control.pid2.kp": 8, "control.pid2.kd": 8})
    builtin = sextant.run(set=keys)
    t = builtin.control["time"]
    stretch = 140
    decoupled, state = decoupled_loop(None, ((100.0, 100.0), (8.0, 8.0)))
    user = sextant.run(set=keys, controller=decoupled)
    R = [[float(x) for x in row.split()] for row in builtin.summary["response_matrix"].split(";")]
    assert state["calls"][0][0] > t[stretch - 1]  # not called while the dither ran
    assert len(state["calls"]) == len(t) - stretch
    assert all(c[1] == R for c in state["calls"])
    for c in ("ks_applied", "ks_applied_2"):
        np.testing.assert_array_equal(user.control[c][:stretch], builtin.control[c][:stretch])
        # Round-off of numpy's inverse against Gauss-Jordan, on the knobs' scale (they
        # cross zero).
        scale = np.max(np.abs(builtin.control[c]))
        np.testing.assert_allclose(user.control[c], builtin.control[c], rtol=1e-9, atol=1e-9 * scale)
    assert abs(builtin.control["ks_applied_2"][-1]) > 1e-4  # the second loop acted


def test_a_controller_sets_other_knobs_of_the_ring_and_reads_them_back():
    # The loop's knobs go through the families' actuators; any other knob of the ring
    # (here the stray vertical field and the RF voltage) is set directly at the end of the
    # period, and the Measurement's ring_knobs reads every knob back.
    seen = []

    def ctl(m):
        seen.append(dict(m.ring_knobs))
        out = dict(m.knobs)
        if len(seen) == 3:
            out.update({"imperfections.vertical_field": 1e-9, "rf.voltage": 2000.0})
        return out

    r = sextant.run(set=SHORT, controller=ctl)
    assert set(seen[0]) >= {"rf.voltage", "quadrupole.gradient", "imperfections.vertical_field",
                            "sextupole.strength"}
    assert seen[2]["rf.voltage"] == 1890.0 and all(k["rf.voltage"] == 2000.0 for k in seen[3:])
    # The control table's field is the one during each period: from the fourth period on.
    vf = r.control["vertical_field"]
    assert np.all(vf[:3] == 0.0) and np.all(vf[3:] == 1e-9)
    with pytest.raises(sextant.InputError, match=r"'rf.voltag': did you mean 'rf.voltage'\?"):
        sextant.run(set=SHORT, controller=lambda m: {**m.knobs, "rf.voltag": 1.0})
