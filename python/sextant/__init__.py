"""sextant from Python: the C++ core (pybind11 module ``_sextant``) behind a small API.

After the README's set-up (``bash scripts/test.sh`` or ``bash scripts/build.sh``)::

    PYTHONPATH=build/python /usr/bin/python3
    >>> import sextant
    >>> run = sextant.run()                      # the default study, as `sextant run`
    >>> run.final_sextupole_strength, run.spin_rate_mean
    >>> run.particles["spin_rate"]               # numpy array, rad/s, one per particle
    >>> sextant.run("examples/fixed-sextupole-scan/scenario.yaml",
    ...             set={"ring.sextupole.strength": -0.00165}, output="runs/py")

Units are SI (m, s, T, V) with spin rates in rad/s and k_s in T/m^2; s_x points
radially outward, and the paper's values compare with ours as printed (its inward s_x
and its printed T-BMT sign cancel: docs/theory.md). Errors in the input raise
``sextant.InputError`` (a ValueError) with the same message as the command line.
"""
import os
import types

from . import _sextant
from ._sextant import (Deflector, Drift, InputError, Marker, Monitor, Particles, Quadrupole, RFCavity, Ring,
                       Scenario, SectorDipole, read_beam, track, write_beam)

__all__ = ["Scenario", "Ring", "Particles", "Drift", "Quadrupole", "Deflector", "SectorDipole", "RFCavity",
           "Marker", "Monitor", "InputError", "scenario", "run", "scan", "optics", "track", "Run", "Scan",
           "read_beam", "write_beam"]

PARTICLE_COLUMNS = ("delta", "x0", "px0", "y0", "py0", "spin_rate", "spin_rate_error", "sx", "sy", "ss", "lost")
TURN_COLUMNS = ("time", "mean_sx", "mean_sy", "mean_ss")
CONTROL_COLUMNS = ("time", "mean_sx", "window_sx", "measured_sx", "noise", "error", "p_term", "i_term", "d_term",
                   "ks_set", "ks_applied", "vertical_field")


def scenario(path=None, set=None):
    """A resolved scenario: the file at `path` (YAML; None = the built-in default) with
    the overrides in `set` ({"ring.sextupole.strength": -0.00165, ...}), validated like
    the command line's --set."""
    if isinstance(path, Scenario):
        sc = path
        for k, v in (set or {}).items():
            sc.set(k, v)
        return sc
    return Scenario(path or "", dict(set or {}))


class Run:
    """The result of a run. Scalars (units): spin_rate_mean, spin_rate_rms (rad/s),
    spin_coherence_time (s), final_sextupole_strength (T/m^2), turns, duration (s),
    wall_seconds (s), lost, polarization, sx_drift (rad/s), rate_vs_delta (c0, c1, c2 of
    rate = c0 + c1 delta + c2 delta^2, rad/s).
    Arrays (numpy): particles[name] for name in PARTICLE_COLUMNS (one per particle:
    delta, initial coordinates in m and P/p0, spin_rate in rad/s, final spin);
    turns[name] for TURN_COLUMNS (one per turn, turn 0 first: time in s, beam means of
    the spin); control[name] for CONTROL_COLUMNS (one per controller period: k_s in
    T/m^2, <s_x> in rad, vertical_field in T); record(name) for sx, ss, x (m), delta:
    shape (recorded turns, particles), a view into the C++ result (no copy)."""

    def __init__(self, outcome):
        self._o = outcome
        self.particles = {c: outcome.particle_column(c) for c in PARTICLE_COLUMNS}
        self.turns_data = {c: outcome.turn_column(c) for c in TURN_COLUMNS}
        self.control = {c: outcome.control_column(c) for c in CONTROL_COLUMNS}

    def __getattr__(self, name):
        return getattr(self._o, name)

    @property
    def turns(self):
        return self._o.turns

    def record(self, name="sx"):
        return self._o.record(name)

    @property
    def record_turns(self):
        return self._o.record_turns

    def write(self, directory):
        """Write the run directory (summary.json, particles.csv, timeseries.csv, run.h5, ...)."""
        self._o.write(str(directory))

    def __repr__(self):
        return (f"<sextant.Run {len(self.particles['delta'])} particles, {self.turns} turns: spin_rate_mean "
                f"{self.spin_rate_mean:.4g} rad/s, rms {self.spin_rate_rms:.4g} rad/s, final k_s "
                f"{self.final_sextupole_strength:.5g} T/m^2>")


def _under_mpi_launcher():
    return any(v in os.environ for v in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"))


def _controller_adapter(controller):
    """Wraps a user controller: it gets a Measurement (attributes time [s], mean_sx,
    window_sx, measured, noise [rad], period [s], knobs {name: value}) and returns the new
    knob values: a float (one family), a sequence (one per family, in order) or a dict
    {knob: value}."""
    def call(d):
        m = types.SimpleNamespace(**d)
        out = controller(m)
        names = list(d["knobs"])
        if isinstance(out, dict):
            missing = [k for k in names if k not in out]
            if missing:
                raise ValueError(f"controller: no value for knob(s) {missing}")
            return [float(out[k]) for k in names]
        if isinstance(out, (int, float)):
            return [float(out)]
        return [float(v) for v in out]
    return call


def run(path=None, set=None, output=None, threads=None, record=True, controller=None):
    """Run a scenario (file, Scenario or None for the default) with overrides `set`;
    writes the run directory when `output` is given. Returns a Run.

    controller: a callable in place of the built-in PID, called once per controller
    period (control.pid.period) with what the polarimeter measured (a Measurement: time
    in s, mean_sx, window_sx, measured and noise in rad, period in s, knobs {name: value
    in the knob's unit}) and returning the new set values of the loop's knobs (a float,
    a sequence or a dict). The actuator model (delay, slew, hysteresis, ripple) still
    applies. Under mpirun the particles are split over the ranks as with the CLI; the
    controller runs on rank 0 and its answer is broadcast."""
    sc = scenario(path, set)
    mpi = _under_mpi_launcher() and _sextant.built_with_mpi
    if mpi:
        _sextant.mpi_init()
    ctl = None if controller is None else _controller_adapter(controller)
    return Run(_sextant.run(sc, -1 if threads is None else int(threads), bool(record), str(output or ""), ctl, mpi))


class Scan:
    """The result of a scan: key, values, and per point spin_rate_mean, spin_rate_rms,
    slope and curvature (of rate vs delta), spin_coherence_time (numpy arrays); fit
    (intercept, slope of spin_rate_mean vs value), r2, zero_crossing."""

    def __init__(self, res):
        import numpy as np
        self._r = res
        self.key = res.key
        for f in ("value", "spin_rate_mean", "spin_rate_rms", "slope", "curvature", "spin_coherence_time",
                  "final_sextupole_strength"):
            setattr(self, f + ("s" if f == "value" else ""), np.array([getattr(r, f) for r in res.rows]))
        self.fit, self.r2, self.zero_crossing = tuple(res.fit), res.r2, res.zero_crossing


def scan(path, param, values, set=None, output=None, threads=0):
    """Run one point per value of `param` (values: a list, or "start:stop:count")."""
    sc = scenario(path, set)
    if isinstance(values, str):
        values = _sextant.parse_scan_values(values)
    values = [v if isinstance(v, str) else repr(float(v)) for v in values]
    return Scan(_sextant.scan(sc, param, values, str(output or ""), int(threads)))


def optics(path=None, set=None):
    """Linear optics of a scenario's ring (dict: qx, qy, chromaticity_x/y, slip_factor,
    circumference in m, revolution_frequency in Hz, synchrotron_tune)."""
    return Ring.from_scenario(scenario(path, set)).optics()
