"""Faults from Python: Ctrl-C and raising callbacks in scan, run, track and a controller;
output folders locked before any tracking; particles and controller answers checked.
Each case failed before its fix (an abort, a wrong answer or a lost result)."""
import json
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import sextant

SHORT = {"tracking.duration": 2e-3, "output.hdf5": False, "output.figures": False}
SEXTANT = os.environ.get("SEXTANT_BIN", "build/sextant")


def interrupt_after(seconds):
    t = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    return t


def test_ctrl_c_during_a_scan_with_progress_raises_keyboard_interrupt():
    # The progress update raised inside run_scan's OpenMP loop: SIGABRT, Python gone.
    timer = interrupt_after(1.0)
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            sextant.scan(None, "ring.sextupole.strength", [0.0, -0.001, -0.002, -0.003],
                         set={"tracking.duration": 0.5, "output.figures": False}, threads=2, with_progress=True)
    finally:
        timer.cancel()
    assert time.monotonic() - t0 < 20  # each point alone takes longer than that


def test_ctrl_c_during_a_scan_without_progress_stops_it_promptly():
    timer = interrupt_after(1.0)
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            sextant.scan(None, "ring.sextupole.strength", [0.0, -0.001],
                         set={"tracking.duration": 0.5, "output.figures": False}, threads=1, with_progress=False)
    finally:
        timer.cancel()
    assert time.monotonic() - t0 < 20


def test_a_raising_progress_callback_ends_a_scan_with_its_exception(monkeypatch):
    def boom(with_progress, desc):
        def update(f):
            raise RuntimeError("progress display gone")
        return update, lambda: None
    monkeypatch.setattr(sextant, "_progress", boom)
    with pytest.raises(RuntimeError, match="progress display gone"):
        sextant.scan(None, "ring.sextupole.strength", [0.0, -0.001, -0.002], set=SHORT, threads=2)
    with pytest.raises(RuntimeError, match="progress display gone"):
        sextant.run(set=SHORT)


def test_ctrl_c_inside_a_controller_raises_keyboard_interrupt_and_keeps_the_partial_run(tmp_path):
    # It raised InputError("controller raised KeyboardInterrupt") and wrote nothing.
    calls = []

    def controller(m):
        calls.append(m.time)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return m.knobs["sextupole.strength"]

    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        sextant.run(set=dict(SHORT, **{"tracking.duration": 0.05}), controller=controller, output=str(out))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["interrupted"] is True
    assert 0 < summary["turns"] < 0.05 * summary["revolution_frequency"]


def test_ctrl_c_during_ring_track_raises_keyboard_interrupt():
    ring = sextant.Ring.preset("hybrid696")
    p = ring.build_particles(delta=np.linspace(-1e-4, 1e-4, 4))
    timer = interrupt_after(1.0)
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            ring.track(p, 10_000_000, monitor_every=1_000_000, with_progress=False)
    finally:
        timer.cancel()
    assert time.monotonic() - t0 < 20


def test_run_output_is_checked_before_tracking(tmp_path):
    # An unwritable output raised only after the whole run (5 s of storage: minutes).
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    t0 = time.monotonic()
    with pytest.raises(Exception, match="file"):
        sextant.run(set={"tracking.duration": 5, "output.figures": False}, output=str(blocker / "run"))
    assert time.monotonic() - t0 < 10


def test_run_over_a_finished_run_warns(tmp_path):
    out = tmp_path / "run"
    sextant.run(set=SHORT, output=str(out))
    with pytest.warns(UserWarning, match="replacing the finished run"):
        sextant.run(set=SHORT, output=str(out))
    assert json.loads((out / "summary.json").read_text())["complete"] is True


def test_scan_into_a_folder_a_cli_run_holds_is_refused(tmp_path):
    # scan(output=DIR) took no lock: it wrote into a running CLI run's folder.
    out = tmp_path / "busy"
    cli = subprocess.Popen([SEXTANT, "run", "-o", str(out), "--set", "tracking.duration=30",
                            "--set", "output.figures=false"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while not (out / "scenario.yaml").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert (out / "scenario.yaml").exists()
        before = (out / "scenario.yaml").read_bytes()
        with pytest.raises(sextant.InputError, match="in use|another"):
            sextant.scan(None, "ring.sextupole.strength", [0.0, -0.001], set=SHORT, output=str(out))
        with pytest.raises(sextant.InputError, match="in use|another"):
            sextant.run(set=SHORT, output=str(out))
        assert (out / "scenario.yaml").read_bytes() == before
        assert not (out / "scan.csv").exists()
    finally:
        cli.send_signal(signal.SIGTERM)
        cli.wait(timeout=60)


def test_controller_answers_are_numbers_for_the_loops_knobs():
    with pytest.raises(sextant.InputError, match="not a number"):
        sextant.run(set=SHORT, controller=lambda m: "5")  # used to set k_s = 5
    with pytest.raises(sextant.InputError, match="not a number"):
        sextant.run(set=SHORT, controller=lambda m: ["5"])
    with pytest.raises(sextant.InputError, match="unknown knob"):
        sextant.run(set=SHORT, controller=lambda m: {"sextupole.strength": 0.0, "sextupole.strenght": 1.0})
    with pytest.raises(sextant.InputError, match="2 value"):
        sextant.run(set=SHORT, controller=lambda m: [0.0, 1.0])
    # numpy scalars are numbers ("not iterable" before).
    r = sextant.run(set=SHORT, controller=lambda m: np.float32(0.0015))
    assert r.final_sextupole_strength == pytest.approx(0.0015)
    r = sextant.run(set=SHORT, controller=lambda m: np.array(0.0015))
    assert r.final_sextupole_strength == pytest.approx(0.0015)


def test_particles_the_ring_cannot_start_are_refused():
    ring = sextant.Ring.preset("hybrid696")
    for bad in (-1.5, -1.0, 1.0):
        with pytest.raises(sextant.InputError, match="delta"):
            ring.build_particles(delta=bad)
    p = ring.build_particles(spin=(1e200, 0.0, 0.0))  # overflowed to (0, 0, 0)
    assert (p.sx[0], p.sy[0], p.ss[0]) == (1.0, 0.0, 0.0)
    zero = sextant.Particles(3)
    zero.ss[:] = 0.0
    with pytest.raises(sextant.InputError, match="particle 0: its spin"):
        ring.track(zero, 2)  # zero spins tracked and got rates
    with pytest.raises(sextant.InputError, match="particle 0: its spin"):
        sextant.track(ring, zero, 2)
    p = ring.build_particles(delta=[0.0, 1e-4])
    p.x[1] = np.nan
    with pytest.raises(sextant.InputError, match="particle 1: a coordinate is not finite"):
        ring.track(p, 2)


def test_turn_counts_are_whole_numbers():
    ring = sextant.Ring.preset("hybrid696")
    p = ring.build_particles(delta=0.0)
    with pytest.raises(sextant.InputError, match="whole number"):
        ring.track(p, 2.7)  # tracked 2 turns
    with pytest.raises(sextant.InputError, match="whole number"):
        ring.track(p, 0)
    with pytest.raises(sextant.InputError, match="num_turns must be >= 1"):
        sextant.track(ring, p, -5)  # ValueError: vector::reserve
    assert len(ring.track(p, 3.0).turn) == 4
