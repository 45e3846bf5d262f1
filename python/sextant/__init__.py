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
import difflib
import numbers
import os
import types
import numpy as np

from . import _level
_sextant = _level.load(__name__)  # the core built for this CPU (the highest x86-64 level it runs)
__version__ = _sextant.__version__  # CMakeLists.txt's project VERSION, as `sextant --version` and pip's
from ._sextant import (Deflector, Drift, InputError, Marker, Monitor, Particles, Quadrupole, RFCavity, Ring,
                       Scenario, SectorDipole, read_beam, track, write_beam)

__all__ = ["__version__", "Scenario", "Ring", "Particles", "Drift", "Quadrupole", "Deflector", "SectorDipole", "RFCavity",
           "Marker", "Monitor", "InputError", "scenario", "run", "scan", "optics", "track", "Run", "Scan",
           "read_beam", "write_beam", "Twiss", "TrackResult", "optimize"]

# The result tables, from C++ (run/result_tables.hpp): {table: [(name, unit, meaning)]}.
TABLES = _sextant.tables()
PARTICLE_COLUMNS = tuple(c[0] for c in TABLES["particles"])
TURN_COLUMNS = tuple(c[0] for c in TABLES["turns"])
CONTROL_COLUMNS = tuple(c[0] for c in TABLES["control"])
# The counting polarimeter's further control columns (control.polarimeter.model = counting).
COUNTING_COLUMNS = tuple(c[0] for c in TABLES["polarimeter_counts"])
MONITOR_COLUMNS = tuple(c[0] for c in TABLES["monitors"])
SCAN_COLUMNS = tuple(c[0] for c in TABLES["scan"])
SUMMARY_SCALARS = tuple(c[0] for c in TABLES["summary"])


def scenario(path=None, set=None):
    """A resolved scenario: a scenario file with overrides, validated like the command line's ``--set``.

    Parameters
    ----------
    path : str, Scenario or None
        The scenario YAML; None: the built-in default. A Scenario is taken as it is (the
        overrides are then set on it).
    set : dict, optional
        Overrides, ``{"ring.sextupole.strength": -0.00165, ...}`` (every key of ``sextant config``).

    Returns
    -------
    Scenario
        Every key with its value.
    """
    if isinstance(path, Scenario):
        sc = path
        for k, v in (set or {}).items():
            sc.set(k, v)
        return sc
    return Scenario(path or "", dict(set or {}))


class Run:
    """The result of a run (``sextant.run``), as the run directory holds it.

    The tables' columns, with units and meanings, are ``TABLES`` (the C++ column lists
    that also write the files).

    Attributes
    ----------
    summary : dict
        Every scalar of summary.json, as summary.json has them; each is also a property
        of the same name (units and meanings in ``TABLES["summary"]``): spin_rate_mean,
        spin_rate_rms (rad/s), spin_coherence_time (s), final_sextupole_strength
        (T/m^2), turns, duration (s), wall_seconds (s), lost, polarization, sx_drift
        (rad/s), complete, ... They describe the first beam (cw when it is stored).
    rate_vs_delta : dict
        c0, c1, c2 of rate = c0 + c1 delta + c2 delta^2 (rad/s).
    beams : dict
        With two beams (beam.direction): per beam, cw and ccw, the vertical and in-plane
        spin rates, coherence time and mean_y (lab frame, y and s_y up); with
        edm_estimate ((cw - ccw)/2, rad/s) and vertical_orbit_separation (m).
    particles : dict of numpy.ndarray
        ``particles[name]`` for name in PARTICLE_COLUMNS, plus "index" and "beam": one per
        particle of every beam, the rows of particles.csv (delta, initial coordinates in
        m and P/p0, spin_rate in rad/s, final spin, losses).
    turns_data : dict of numpy.ndarray
        ``turns_data[name]`` for TURN_COLUMNS: the first beam's, one per turn, turn 0
        first (time in s, the beam means of the spin); every turn_stride-th turn in a run
        longer than 2^20 turns. ``beam_turns(NAME)`` gives another beam's.
    monitors : dict
        ``monitors[MONITOR][name]`` for MONITOR_COLUMNS (the first beam's;
        ``beam_monitors(NAME)`` for another).
    control : dict of numpy.ndarray
        ``control[name]`` for CONTROL_COLUMNS and NAME_2, ... of further families, one
        per controller period (k_s in T/m^2, <s_x> in rad, vertical_field in T); every
        k-th and the last beyond 2^18 periods.
    map : dict or None
        Map mode: the maps' builds and cost; None in element mode.
    threads_used : dict
        The thread counts the run chose as it went.

    Notes
    -----
    ``record(name)`` for sx, ss, x (m), delta is the per-particle record, shape
    (recorded turns, particles), a view into the C++ result (no copy).
    """

    def __init__(self, outcome):
        self._o = outcome
        self.particles = {c: np.asarray(outcome.particle_column(c)) for c in PARTICLE_COLUMNS + ("index", "beam")}
        self.turns_data = self.beam_turns()
        self.monitors = self.beam_monitors()
        self.control = {c: outcome.control_column(c) for c in outcome.control_column_names()}

    def beam_turns(self, beam=""):
        """The turn table of beam `beam` (its name; "" the first): {column: array}."""
        return {c: self._o.turn_column(c, beam) for c in TURN_COLUMNS}

    def beam_monitors(self, beam=""):
        """Every monitor's per-turn beam means for beam `beam` ("" the first):
        {monitor: {column: array}} (run.h5 /monitors/NAME)."""
        return {m: {c: self._o.monitor_column(m, c, beam) for c in MONITOR_COLUMNS}
                for m in self._o.monitor_names(beam)}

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
    window_sx, measured, noise, measured_error [rad], period [s], knobs {name: value} (the
    loop's families), ring_knobs {name: value} (every knob of the ring, as now), and for
    control.scheme = response_matrix signals [rad] (each signal measured: the beam's, the
    pilot bunch's), targets [rad] (each signal's target) and response (the run's response
    matrix, rad/s per knob unit)) and returns the new
    knob values: a float (one family), a sequence (one per family, in order) or a dict
    {knob: value} holding every family's knob and, optionally, other knobs of the ring
    (RF, quadrupoles, stray fields), set directly at the end of the period. The wrapper
    gives the module (family values, [(ring knob, value), ...])."""
    def number(v, knob):
        # A real number only: a string "5" used to set k_s = 5, np.float32 was "not iterable".
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise InputError(f"controller: the value for knob '{knob}' is {v!r}, not a number")
        return float(v)

    def call(d):
        m = types.SimpleNamespace(**d)
        out = controller(m)
        names = list(d["knobs"])
        if isinstance(out, dict):
            ring = list(d.get("ring_knobs", {}))
            missing = [k for k in names if k not in out]
            unknown = [k for k in out if k not in names and k not in ring]
            # A misspelt key is named as such first (it was reported as the knob it
            # failed to set: "no value for knob(s)").
            if unknown:
                hints = [f"{k!r}: did you mean {close[0]!r}?" for k in unknown
                         for close in [difflib.get_close_matches(k, names + ring, n=1)] if close]
                raise InputError(f"controller: unknown knob(s) {unknown}" + (f" ({'; '.join(hints)})" if hints else "")
                                 + f"; the loop's knobs: {names}, the ring's others: {[k for k in ring if k not in names]}")
            if missing:
                raise InputError(f"controller: no value for knob(s) {missing} (the loop's knobs: {names})")
            return [number(out[k], k) for k in names], [(k, number(v, k)) for k, v in out.items() if k not in names]
        if isinstance(out, (numbers.Real, np.ndarray)) and np.ndim(out) == 0:
            return [number(out.item() if isinstance(out, np.ndarray) else out, names[0] if names else "")], []
        if isinstance(out, (str, bytes)):
            raise InputError(f"controller: returned {out!r}, not a number, sequence or dict")
        try:
            vals = list(out)
        except TypeError:
            raise InputError(f"controller: returned {out!r}, not a number, sequence or dict") from None
        if len(vals) != len(names):
            raise InputError(f"controller: returned {len(vals)} value(s) for {len(names)} knob(s) {names}")
        return [number(v, k) for v, k in zip(vals, names)], []
    return call


def _count(value, what, minimum=1):
    """A whole number >= minimum (2.7 used to track 2 turns, -5 failed in vector::reserve)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or not np.isfinite(value) \
            or float(value) != int(value) or int(value) < minimum:
        raise InputError(f"{what} must be a whole number >= {minimum} (got {value!r})")
    return int(value)


def _progress(with_progress, desc):
    """(callback, close) for a C++ progress report (fraction 0..1): a tqdm bar when asked
    for (None: when stderr is a terminal or inside Jupyter) and tqdm is importable, else
    nothing."""
    import sys
    if with_progress is None:
        with_progress = sys.stderr.isatty() or "ipykernel" in sys.modules
    if not with_progress:
        return None, lambda: None
    try:
        from tqdm import tqdm  # the text bar: it also shows in Jupyter (on stderr)
        if "ipykernel" in sys.modules:
            try:
                import ipywidgets  # noqa: F401  (the notebook widget needs it)
                from tqdm.notebook import tqdm
            except ImportError:
                pass
    except ImportError:
        return None, lambda: None
    bar = tqdm(total=1000, desc=desc, unit="‰", leave=True,
               bar_format="{l_bar}{bar}| {percentage:3.0f}% [{elapsed}<{remaining}]")

    def update(f):
        n = int(round(1000 * min(max(f, 0.0), 1.0)))
        if n > bar.n:
            bar.update(n - bar.n)

    def close():
        bar.update(1000 - bar.n)
        bar.close()
    return update, close


def run(path=None, set=None, output=None, threads=None, record=True, controller=None, with_progress=None):
    """Run a scenario, as ``sextant run`` does.

    Parameters
    ----------
    path : str, Scenario or None
        The scenario (a file, a Scenario, or None for the built-in default).
    set : dict, optional
        Overrides of scenario keys, as for :func:`scenario`.
    output : str, optional
        The run directory to write (summary.json, particles.csv, timeseries.csv, run.h5,
        ...); None: nothing is written.
    threads : int, optional
        OpenMP threads; None: the run chooses (``tracking.threads``).
    record : bool
        Keep the per-turn records in memory (``Run.record``).
    controller : callable, optional
        In place of the built-in PID, called once per controller period
        (``control.pid.period``) with what the polarimeter measured, a Measurement: time
        (s), mean_sx, window_sx, measured, noise and measured_error (rad: the measurement's
        stated error, the Gaussian noise's rms or the counting polarimeter's error from its
        counts), period (s), knobs ({name: value in the knob's unit}); with
        ``control.scheme = response_matrix`` also signals (the beam's and the pilot bunch's
        measured <s_x>, rad), targets (each signal's target, rad: ``control.pid.target``,
        with ``control.response.measure = lock_in`` shifted by the signal's value when the
        loops closed) and response (the run's response matrix R[signal][family], rad/s per
        knob unit; with lock_in the controller is first called once the dither has measured
        it). It returns the new set values of the loop's knobs: a float, a sequence or a
        dict. The actuator model (delay, slew, hysteresis, ripple) still applies. Under
        mpirun the particles are split over the ranks as with the command line; the
        controller runs on rank 0 and its answer is broadcast.
    with_progress : bool, optional
        A tqdm bar with the time left; None: when stderr is a terminal or in Jupyter.

    Returns
    -------
    Run
        The run's results.
    """
    sc = scenario(path, set)
    mpi = _under_mpi_launcher() and _sextant.built_with_mpi
    if mpi:
        _sextant.mpi_init()
    ctl = None if controller is None else _controller_adapter(controller)
    cb, close = _progress(with_progress, "run")
    try:
        out = _sextant.run(sc, -1 if threads is None else int(threads), bool(record), str(output or ""), ctl, mpi, cb)
    finally:
        close()
    return Run(out)


class Scan:
    """The result of a scan (``sextant.scan``): one point per value of a key.

    Attributes
    ----------
    key : str
        The scenario key scanned.
    values, spin_rate_mean, spin_rate_rms, ... : numpy.ndarray
        Per point, every column of scan.csv (SCAN_COLUMNS; ``value`` as ``values``): the
        spin rate's mean and rms (rad/s), the slope and curvature of rate against delta,
        spin_coherence_time (s; -1 when infinite), the final k_s (T/m^2), polarization,
        sx_drift (rad/s), lost, wall_seconds.
    fit : tuple of float
        Intercept and slope of spin_rate_mean against the value.
    r2 : float
        The fit's coefficient of determination.
    zero_crossing : float
        The value where the fitted spin_rate_mean crosses zero.
    """

    def __init__(self, res):
        self._r = res
        self.key = res.key
        for f in SCAN_COLUMNS:
            setattr(self, f + ("s" if f == "value" else ""), np.array([getattr(r, f) for r in res.rows]))
        self.fit, self.r2, self.zero_crossing = tuple(res.fit), res.r2, res.zero_crossing


def scan(path, param, values, set=None, output=None, threads=0, with_progress=None):
    """Run one point per value of a scenario key, as ``sextant scan`` does.

    Parameters
    ----------
    path : str, Scenario or None
        The scenario, as for :func:`run`.
    param : str
        The scanned key, e.g. ``"ring.sextupole.strength"``.
    values : list or str
        The values, or ``"start:stop:count"``.
    set : dict, optional
        Overrides of other keys.
    output : str, optional
        The scan directory (scan.csv, scan.json, points/); None: nothing is written.
    threads : int
        OpenMP threads; 0: the run chooses.
    with_progress : bool, optional
        A tqdm bar over the points; None: when stderr is a terminal or in Jupyter.

    Returns
    -------
    Scan
        Every point's results and the straight-line fit over them.
    """
    sc = scenario(path, set)
    if isinstance(values, str):
        values = _sextant.parse_scan_values(values)
    values = [v if isinstance(v, str) else repr(float(v)) for v in values]
    cb, close = _progress(with_progress, "scan")
    try:
        out = _sextant.scan(sc, param, values, str(output or ""), int(threads), cb)
    finally:
        close()
    return Scan(out)


def optimize(path=None, knobs="sextupole.strength", objective="sct", set=None, max_evaluations=200,
             confirm_duration=None):
    """Knobs of a scenario's ring chosen from the spin optics, as ``sextant optimize`` does.

    NLopt's BOBYQA minimises from the ring's values; a tracked run of the scenario at the
    optimum (loops off) checks it, and a disagreement between the tracked and the
    predicted spin coherence time is also issued as a RuntimeWarning.

    Parameters
    ----------
    path : str, Scenario or None
        The scenario, as for :func:`run`.
    knobs : str or list
        ``"KNOB[=LOWER:UPPER],..."``, or a list of names or of (name, lower, upper); a
        T/m^2 knob without bounds gets its start value +- 0.01.
    objective : str
        "sct": maximise the predicted spin coherence time; "mean_rate": zero the predicted
        beam-mean rate; "zero:NAME,...": zero those columns of ``TABLES["spin_optics"]``
        (the sum of each one's square over its square at the start is minimised), e.g.
        "zero:averaged_in_plane_rate_per_delta_hat2,averaged_in_plane_rate_per_jy".
    set : dict, optional
        Overrides of scenario keys.
    max_evaluations : int
        The minimiser's budget of spin-optics evaluations.
    confirm_duration : float, optional
        The tracked check's storage time (s); None: the scenario's ``tracking.duration``;
        0: no check.

    Returns
    -------
    dict
        As ``sextant optimize --json``: knobs (start, optimum, bounds), beam (cw, ccw or
        both: with ``beam.direction: both`` the objective sums over the two beams), start and
        optimum (``TABLES["spin_optics"]``, the first beam's: cw when both), beams (each
        beam's start, optimum and sct_ratio by name), history (every evaluation), confirm
        (the tracked run's summary), sct_ratio, confirmed (every beam's), verdict,
        prediction_in_domain (the predicted SCT's error, omitted orders included, within
        10 % of it at the optimum for every beam), at_bound (the knobs whose optimum lies
        at a bound of their range: the best setting may lie beyond; warned), ring_knobs
        (the ``ring.knobs`` setting of the optimum).
    """
    import json
    import warnings
    if not isinstance(knobs, str):
        knobs = ",".join(k if isinstance(k, str) else f"{k[0]}={float(k[1])!r}:{float(k[2])!r}" for k in knobs)
    sc = scenario(path, set)
    out = json.loads(_sextant.optimize(sc, knobs, objective, int(max_evaluations),
                                       -1.0 if confirm_duration is None else float(confirm_duration)))
    for w in out.get("warnings", []):
        warnings.warn(w, RuntimeWarning, stacklevel=2)
    return out


def optics(path=None, set=None):
    """Linear optics of a scenario's ring.

    Parameters
    ----------
    path : str, Scenario or None
        The scenario, as for :func:`run`.
    set : dict, optional
        Overrides of scenario keys.

    Returns
    -------
    dict
        qx, qy, chromaticity_x, chromaticity_y, slip_factor, circumference (m),
        revolution_frequency (Hz), synchrotron_tune.
    """
    return Ring.from_scenario(scenario(path, set)).optics()


# ---------------------------------------------------------------------------------
# The ring-level API (in the shape of Xsuite's Line: twiss(), track()).

TWISS_COLUMNS = ("s", "betx", "alfx", "mux", "bety", "alfy", "muy", "dx", "dpx", "dy", "dpy", "x", "px", "y", "py")


class Twiss:
    """The Twiss table of a ring at s = 0 and every element exit, from the tracker's own
    one-turn map (``Ring.twiss``).

    Attributes
    ----------
    name : numpy.ndarray of str
        Unique row names: a repeated name carries its occurrence, "QF0:1", "QF0:2", as in
        the TFS file.
    s, betx, bety, alfx, alfy, mux, muy : numpy.ndarray
        Position (m), beta functions (m), alphas, phase advances (units of 2 pi).
    dx, dy, dpx, dpy : numpy.ndarray
        Dispersion (m) and its slope with respect to delta = dp/p0, as Xsuite's.
    x, px, y, py : numpy.ndarray
        The closed orbit (m, P/p0, the beam's own frame).
    qx, qy, dqx, dqy : float
        Full tunes and chromaticities dQ/d delta.
    slip_factor, gamma_transition, circumference, synchrotron_tune : float
        dT/T per delta, gamma at transition, the ring's length (m), Q_s.
    spin_x, spin_y, spin_z, spin_tune, spin_optics
        With ``Ring.twiss(spin=True)``: n0 on the closed orbit at each row, the spin tune
        and the spin-optics table.

    Notes
    -----
    ``tw["betx"]`` is a column; ``tw["betx", "DEF0"]`` the value at an element's exit, by
    its unique name. As Xsuite's tables: ``tw.rows[...]`` selects rows (a name, a regular
    expression matched against the whole name, a list of them, an index, a slice or an
    index array) and ``tw.cols[...]`` columns (names, a list or one string of names
    separated by spaces or commas), each a new Twiss with the same scalars; ``tw.plot()``
    draws columns against s.
    """

    def __init__(self, d):
        import numpy as np
        self.name = np.array(d["name"])
        self._columns = TWISS_COLUMNS
        for c in TWISS_COLUMNS:
            setattr(self, c, np.asarray(d[c]))
        for k in ("qx", "qy", "dqx", "dqy", "slip_factor", "gamma_transition", "circumference", "synchrotron_tune"):
            setattr(self, k, d[k])
        if "spin_x" in d:  # twiss(spin=True)
            self._columns = TWISS_COLUMNS + ("spin_x", "spin_y", "spin_z")
            for c in ("spin_x", "spin_y", "spin_z"):
                setattr(self, c, np.asarray(d[c]))
            self.spin_tune, self.spin_axis_undefined, self.spin_optics = (
                d["spin_tune"], d["spin_axis_undefined"], d["spin_optics"])
        self._tfs = d["tfs"]

    def __len__(self):
        return len(self.name)

    def __getitem__(self, key):
        if not isinstance(key, tuple):
            return getattr(self, key)
        column, name = key
        rows = [i for i, n in enumerate(self.name) if n == name]
        if not rows:
            near = [n for n in self.name if n.split(":")[0] == name]
            hint = f" (it repeats: {', '.join(near)})" if near else ""
            raise KeyError(f"no row named {name!r} in the Twiss table{hint}")
        return getattr(self, column)[rows[0]]

    def _subset(self, rows=None, columns=None):
        import copy
        t = copy.copy(self)
        if rows is not None:
            t.name = self.name[rows]
            for c in self._columns:
                setattr(t, c, getattr(self, c)[rows])
            t._tfs = None  # the file is the whole ring's
        if columns is not None:
            for c in self._columns:
                if c not in columns:
                    delattr(t, c)
            t._columns = tuple(c for c in self._columns if c in columns)
            t._tfs = None
        return t

    def _row_index(self, sel):
        import re

        import numpy as np
        if isinstance(sel, str):
            sel = [sel]
        if isinstance(sel, (list, tuple)) and all(isinstance(x, str) for x in sel):
            keep = np.zeros(len(self.name), dtype=bool)
            for pattern in sel:
                try:
                    rx = re.compile(pattern)
                except re.error as e:
                    raise KeyError(f"Twiss.rows: {pattern!r} is not a regular expression ({e})") from None
                hit = np.array([n == pattern or rx.fullmatch(n) is not None for n in self.name], dtype=bool)
                if not hit.any():
                    raise KeyError(f"Twiss.rows: no row name matches {pattern!r}")
                keep |= hit
            return np.flatnonzero(keep)
        if isinstance(sel, (int, np.integer)):
            return np.array([sel])
        return np.arange(len(self.name))[sel]

    @property
    def rows(self):
        """Row selection, as Xsuite's ``tw.rows[...]``: a new Twiss."""
        tw = self

        class _Rows:
            def __getitem__(self, sel):
                return tw._subset(rows=tw._row_index(sel))
        return _Rows()

    @property
    def cols(self):
        """Column selection, as Xsuite's ``tw.cols[...]``: a new Twiss with name and those
        columns."""
        tw = self

        class _Cols:
            def __getitem__(self, sel):
                names = sel.replace(",", " ").split() if isinstance(sel, str) else list(sel)
                unknown = [n for n in names if n not in tw._columns]
                if unknown:
                    raise KeyError(f"Twiss.cols: no column {', '.join(map(repr, unknown))} "
                                   f"(columns: {', '.join(tw._columns)})")
                return tw._subset(columns=names)
        return _Cols()

    def plot(self, yl="betx bety", yr="dx", ax=None):
        """Draw columns against s: `yl` on the left axis, `yr` (may be "") on a right
        axis, each names separated by spaces. Returns the matplotlib Axes (left, and the
        right one as its ``.right`` attribute, or None)."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(8, 3.5))
        left, right = yl.split(), yr.split()
        for c in left + right:
            if c not in self._columns:
                raise KeyError(f"Twiss.plot: no column {c!r} (columns: {', '.join(self._columns)})")
        for c in left:
            ax.plot(self.s, getattr(self, c), label=c)
        ax.set_xlabel("s (m)")
        ax.set_ylabel(", ".join(left))
        ax.right = None
        if right:
            ax.right = ax.twinx()
            for c in right:
                ax.right.plot(self.s, getattr(self, c), "--", label=c)
            ax.right.set_ylabel(", ".join(right))
        lines = ax.get_lines() + (ax.right.get_lines() if ax.right else [])
        ax.legend(lines, [ln.get_label() for ln in lines], loc="upper right")
        return ax

    def to_pandas(self):
        """The columns as a pandas DataFrame (name first); the scalars in df.attrs."""
        import pandas as pd
        df = pd.DataFrame({"name": self.name, **{c: getattr(self, c) for c in self._columns}})
        df.attrs.update({k: getattr(self, k) for k in ("qx", "qy", "dqx", "dqy", "slip_factor", "circumference")})
        return df

    def to_tfs(self, path=None):
        """The table in MAD-X's TFS layout (the writer of `sextant optics --tfs`); written
        to `path` when given. Returns the text. Only for the whole table (a selection of
        rows or columns raises ValueError)."""
        if self._tfs is None:
            raise ValueError("Twiss.to_tfs: this is a selection of rows or columns; the TFS file is the whole "
                             "ring's (ring.twiss().to_tfs())")
        if path is not None:
            with open(path, "w") as f:
                f.write(self._tfs)
        return self._tfs

    def __repr__(self):
        return (f"<sextant.Twiss {len(self)} rows: qx {self.qx:.6f}, qy {self.qy:.6f}, "
                f"slip factor {self.slip_factor:.6g}>")


class TrackResult:
    """Turn-by-turn data of Ring.track, at s = 0: the beam at turn 0, every
    monitor_every turns and after the last turn.

    Attributes
    ----------
    turn : numpy.ndarray of int, shape (records,)
        The turn of each record.
    time : numpy.ndarray, shape (records,)
        Its storage time (s).
    x, px, y, py, tau, ptau, sx, sy, ss, lost : numpy.ndarray, shape (particles, records)
        The coordinates, spin and lost flag of each particle at each record: particle
        first, as Xsuite's monitors (``res.x[i, j]`` is particle i at record j).
    spin_rate : numpy.ndarray, shape (particles,)
        Each particle's in-plane spin rate (rad/s, a linear fit over the records).
    """

    def __init__(self, d):
        for k, v in d.items():
            # The module gives (records, particles); the particle index comes first here.
            if isinstance(v, np.ndarray) and v.ndim == 2:
                v = np.ascontiguousarray(v.T)
            setattr(self, k, v)

    def __repr__(self):
        return f"<sextant.TrackResult {self.x.shape[0]} particles x {len(self.turn)} records>"


def _ring_from_file(path, set=None):
    """The ring of a ring file.

    Parameters
    ----------
    path : str or path-like
        sextant's ring YAML or a PALS lattice (absolute, or relative to the current directory).
    set : dict, optional
        Scenario overrides (``ring.*`` keys).

    Returns
    -------
    Ring
    """
    overrides = dict(set or {})
    overrides.update({"ring.preset": "file", "ring.lattice_file": os.path.abspath(str(path))})
    return Ring.from_scenario(scenario(None, overrides))


def _ring_preset(name="hybrid696", set=None, **keys):
    """A built-in ring with scenario overrides.

    Parameters
    ----------
    name : {"hybrid696", "pedm800"}
        hybrid696: the paper's ring; pedm800: the proton-EDM collaboration's 800 m ring.
    set : dict, optional
        Overrides, ``{"ring.quadrupole.gradient": 0.05}``.
    **keys
        Overrides as keywords with ``__`` for ``.`` (``ring__quadrupole__gradient=0.05``).

    Returns
    -------
    Ring
    """
    overrides = dict(set or {})
    overrides.update({k.replace("__", "."): v for k, v in keys.items()})
    overrides["ring.preset"] = name
    return Ring.from_scenario(scenario(None, overrides))


def _ring_to_file(self, path, format="pals"):
    """Write the ring to a file, as ``sextant lattice export`` does; the file is replaced atomically.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : {"pals", "bmad", "madx"}
        pals: a PALS lattice that :meth:`Ring.from_file` reads back to the same elements,
        bit for bit (with the scenario's default integrator settings); bmad, madx: for those
        codes, their headers saying what they approximate.
    """
    _sextant.write_ring(self, os.fspath(path), format)


def _ring_repr(self):
    names = self.element_names
    return (f"<sextant.Ring {len(names)} elements, {self.circumference:.6g} m, "
            f"{self.revolution_frequency:.6g} Hz; knobs {', '.join(self.knobs)}>")


def _particles_repr(self):
    lost = sum(self.lost)
    return f"<sextant.Particles {len(self)} particles, {lost} lost>"


def _ring_twiss(self, spin=False):
    """The Twiss table, from the tracker's own one-turn map.

    Parameters
    ----------
    spin : bool
        Add the closed spin solution n0 along the ring as columns spin_x, spin_y, spin_z
        (Xsuite's names: the beam's frame, x radial, y vertical, z along s), the scalar
        spin_tune (nu0) and spin_optics (:meth:`Ring.spin_optics`'s dict). Where the
        one-turn spin rotation is the identity to round-off (a frozen spin with no EDM or
        field error: every direction is closed) the columns are NaN and
        spin_axis_undefined says so.

    Returns
    -------
    Twiss
        numpy columns, scalars, ``to_pandas()``, ``to_tfs()``.
    """
    return Twiss(_sextant.twiss_table(self, bool(spin)))


def _ring_spin_tune_vs(self, delta=0.0, jx=None, jy=None, jz=None, direction="cw"):
    """The spin motion against the momentum offset or the betatron actions.

    Parameters
    ----------
    delta : float or array_like
        Momentum offsets dp/p0: the closed orbit at each (RF off, element tracking) gives
        spin_tune (nu0 in [0, 1/2]), in_plane_rate and vertical_rate (rad/s, lab frame: the
        Omega of the one-turn rotation), exact to the tracker.
    jx, jy : float or array_like, optional
        Betatron actions (m): with RF, the in-plane rate averaged over the betatron
        oscillation of those actions about the closed orbit at delta = 0, to first order,
        Omega(0) + K_x J_x + K_y J_y (:meth:`Ring.spin_optics`' coefficients), whose spread
        over a beam sets its coherence time.
    jz : float or array_like, optional
        Synchrotron action (m, in (tau, ptau): ``spin_optics()["beta_z"]``): adds K_z J_z,
        the synchrotron-averaged term K delta_hat^2 per action.
    direction : {"cw", "ccw"}
        The beam: ccw sees the ring counter-clockwise.

    Returns
    -------
    dict
        numpy arrays over the points (broadcast together): delta, spin_tune,
        in_plane_rate, vertical_rate, ...; with jx, jy or jz: jx, jy, jz,
        averaged_in_plane_rate.
    """
    d = np.atleast_1d(np.asarray(delta, dtype=float))
    if jx is None and jy is None and jz is None:
        rows = [_sextant.closed_orbit_spin(self, float(v), direction) for v in d]
        return {"delta": d, **{k: np.array([r[k] for r in rows]) for k in rows[0]}}
    so = _sextant.spin_optics(self, 3, 1e-4, direction, None)
    jx = np.asarray(0.0 if jx is None else jx, dtype=float)
    jy = np.asarray(0.0 if jy is None else jy, dtype=float)
    jz = np.asarray(0.0 if jz is None else jz, dtype=float)
    jx, jy, jz = np.broadcast_arrays(jx, jy, jz)
    rate = (so["in_plane_rate"] + so["averaged_in_plane_rate_per_jx"] * jx + so["averaged_in_plane_rate_per_jy"] * jy
            + so["averaged_in_plane_rate_per_jz"] * jz)
    return {"jx": jx, "jy": jy, "jz": jz, "averaged_in_plane_rate": rate}


def _ring_invariant_spin_field(self, x=0.0, px=0.0, y=0.0, py=0.0, delta=0.0, turns=4096, order=3,
                               direction="cw"):
    """The invariant spin field n(z) at s = 0, RF off (docs/theory.md, "The invariant spin field").

    The unit field with R(z) n(z) = n(M z) over one turn, by two methods: stroboscopic
    averaging (Heinemann and Hoffstaetter, Phys. Rev. E 54, 4240 (1996)) of the spins tracked
    from each point on the ring's segment maps, and the first-order solution about the
    closed orbit from element tracking (Chao's SLIM). Where both apply they differ by the
    square of the amplitude.

    Parameters
    ----------
    x, px, y, py : float or array_like
        The points (absolute coordinates at s = 0, m and P/p0), broadcast together.
    delta : float
        The momentum offset dp/p0 of every point (its closed orbit is the centre).
    turns : int
        Turns of the stroboscopic average (64 to 2**24).
    order : int
        The maps' order; 0 tracks the elements instead (slower, the reference).
    direction : {"cw", "ccw"}
        The beam; vectors are in its own frame (x radial, y vertical, z along s).

    Returns
    -------
    dict
        n (points x 3, stroboscopic; NaN where ``why`` says it has not converged or a point is
        lost), n_error (its change from half the turns), n_linear (points x 3, the first-order
        solution; NaN where its error estimate passes 0.1, linear_why says how many),
        n_linear_error (its one-turn invariance residual over the smallest second-order
        denominator), linear_coefficients (3 x 4: dn/d(x, px, y, py)), n0, spin_tune, tune_x,
        tune_y, resonance_distance (nu0 +- Q from the nearest integer), closed_orbit (x, px,
        y, py), map_spin_error and map_orbit_error (the maps against the elements after 64
        turns at the farthest point: above 1e-9, or 1e-6 of its excursion, the average is
        refused), turns, maps, why, linear_why, lost (the points whose
        particles were lost: NaN in both methods), undefined (n0 has no direction: no field).
    """
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, px, y, py)))
    shape = arrays[0].shape
    points = np.stack([a.ravel() for a in arrays], axis=1)
    d = _sextant.invariant_spin_field(self, float(delta), points, int(turns), int(order), direction)
    for k in ("n", "n_linear"):
        d[k] = d[k].reshape(shape + (3,))
    for k in ("n_error", "n_linear_error", "lost"):
        d[k] = d[k].reshape(shape)
    return d


def _ring_spin_optics(self, order=3, step=1e-4, direction="cw", beam=None, track_average=True):
    """Spin on the closed orbit at s = 0 (docs/theory.md, "Spin on the closed orbit").

    Parameters
    ----------
    order : int
        The order of the maps the averaged coefficients come from (checked against element
        tracking).
    step : float
        The delta step of the closed orbits at 0, +-step, +-2 step (RF off) that give the
        rates' delta derivatives, with their truncation estimates.
    direction : {"cw", "ccw"}
        ccw: the ring as the counter-clockwise beam sees it (vertical quantities in the lab
        frame, y up).
    beam : Particles, optional
        Particles at s = 0 in that beam's frame: adds each particle's predicted averaged
        in-plane rate (predicted_rates, rad/s), their mean and rms and the spin coherence
        time they give (predicted_spin_*).
    track_average : bool
        Also measure the synchrotron-averaged coefficients by tracking one particle with RF
        (tracked_averaged_*, 12 synchrotron periods of four particles, +-step and +-step/2) and say where the
        formula's differ (averaged_formula_off), as ``sextant optics --spin`` does; with a beam, also
        measure the orders its prediction omits (predicted_omitted_rate_rms, predicted_check_residual_*:
        16 particles at the beam's largest amplitudes tracked 24 synchrotron periods), which
        predicted_spin_coherence_time_error then includes.

    Returns
    -------
    dict
        The columns of ``TABLES["spin_optics"]`` (names, units and meanings there): spin
        tune nu0, axis n0, precession rates (rad/s), their delta derivatives, the
        synchrotron- and betatron-averaged rate coefficients, the maps' check.
    """
    return _sextant.spin_optics(self, order, step, direction, beam, track_average)


def _ring_predicted_sct(self, beam, order=3, direction="cw"):
    """The spin coherence time predicted for a beam from the spin optics, without tracking.

    1 rad over the rms of its particles' predicted averaged in-plane rates (the tracked
    SCT's definition); :meth:`Ring.spin_optics` with ``beam=`` gives the rates.

    Parameters
    ----------
    beam : Particles
        Particles at s = 0.
    order : int
        The maps' order, as for :meth:`Ring.spin_optics`.
    direction : {"cw", "ccw"}
        The beam's direction.

    Returns
    -------
    float
        The spin coherence time (s).

    Raises
    ------
    InputError
        Where the rates cannot be predicted (no RF, no linear optics), with the reason.
    """
    d = _sextant.spin_optics(self, order, 1e-4, direction, beam, False)
    if d["spin_rates_not_predicted"]:
        raise InputError("predicted_sct: " + d["spin_rates_not_predicted"])
    return d["predicted_spin_coherence_time"]


_SPINS = {"longitudinal": (0.0, 0.0, 1.0), "radial": (1.0, 0.0, 0.0), "vertical": (0.0, 1.0, 0.0)}


def _ring_build_particles(self, delta=0.0, x=0.0, px=0.0, y=0.0, py=0.0, tau=0.0, spin="longitudinal", *,
                          num_particles=None, zeta=None, x_norm=None, px_norm=None, y_norm=None, py_norm=None,
                          nemitt_x=None, nemitt_y=None):
    """Particles at s = 0 from arrays or scalars, broadcast together.

    Parameters
    ----------
    delta : float or array_like
        dp/p0, in (-1, 1).
    x, y : float or array_like
        Positions (m).
    px, py : float or array_like
        Transverse momenta P/p0.
    tau : float or array_like
        The longitudinal coordinate s/beta0 - c t (m).
    spin : {"longitudinal", "radial", "vertical"} or tuple
        Or (sx, sy, ss), each a scalar or an array; normalised to unit length.
    num_particles : int, optional
        The number of particles every scalar is broadcast to (an array must have it).
    zeta : float or array_like, optional
        Xsuite's longitudinal coordinate s - beta0 c t (m): tau = zeta / beta0. Not with tau.
    x_norm, px_norm, y_norm, py_norm : float or array_like, optional
        Normalised betatron coordinates, as Xsuite's: in a plane with them, the position
        and momentum are the closed orbit plus the dispersion times delta plus
        x = sqrt(eps beta) x_norm, px = sqrt(eps / beta) (px_norm - alpha x_norm), with
        the Twiss functions at s = 0 and eps = nemitt / (beta0 gamma0). Not with x, px
        (y, py) in the same plane. Gaussian x_norm, px_norm of unit variance make a beam
        matched at s = 0 with rms geometric emittance eps.
    nemitt_x, nemitt_y : float, optional
        Normalised rms emittances (m rad), needed with the normalised coordinates.

    Returns
    -------
    Particles
    """
    import numpy as np
    if isinstance(spin, str):
        if spin not in _SPINS:
            raise InputError(f"build_particles: spin '{spin}' (longitudinal, radial, vertical or (sx, sy, ss))")
        spin = _SPINS[spin]
    if zeta is not None:
        if np.any(np.asarray(tau, dtype=float) != 0.0):
            raise InputError("build_particles: give tau or zeta, not both (tau = zeta / beta0)")
        tau = np.asarray(zeta, dtype=float) / self.beta0
    normalised = {"x": (x_norm, px_norm, nemitt_x, x, px), "y": (y_norm, py_norm, nemitt_y, y, py)}
    if any(v[0] is not None or v[1] is not None for v in normalised.values()):
        tw = self.twiss()
        d = np.asarray(delta, dtype=float)
        out = {}
        for plane, (un, pn, nemitt, u, pu) in normalised.items():
            if un is None and pn is None:
                out[plane] = (u, pu)
                continue
            if np.any(np.asarray(u, dtype=float) != 0.0) or np.any(np.asarray(pu, dtype=float) != 0.0):
                raise InputError(f"build_particles: give {plane}, p{plane} or {plane}_norm, p{plane}_norm, not both")
            if nemitt is None or not np.isfinite(nemitt) or nemitt < 0:
                raise InputError(f"build_particles: {plane}_norm, p{plane}_norm need nemitt_{plane} >= 0 (m rad)")
            eps = nemitt / (self.beta0 * self.gamma0)
            un = np.asarray(0.0 if un is None else un, dtype=float)
            pn = np.asarray(0.0 if pn is None else pn, dtype=float)
            beta, alpha = tw["bet" + plane][0], tw["alf" + plane][0]
            co, pco = tw[plane][0], tw["p" + plane][0]
            disp, dispp = tw["d" + plane][0], tw["dp" + plane][0]
            out[plane] = (co + disp * d + np.sqrt(eps * beta) * un,
                          pco + dispp * d + np.sqrt(eps / beta) * (pn - alpha * un))
        (x, px), (y, py) = out["x"], out["y"]
    sxs, sys_, sss = (np.asarray(c, dtype=float) for c in spin)
    values = [np.asarray(v, dtype=float) for v in (delta, x, px, y, py, tau, sxs, sys_, sss)]
    if num_particles is not None:
        n = _count(num_particles, "build_particles: num_particles")
        for v in values:
            if v.size not in (1, n):
                raise InputError(f"build_particles: an array of {v.size} values for num_particles = {n}")
        values = [np.broadcast_to(v.ravel(), (n,)) if v.size == n else np.full(n, float(v.ravel()[0]))
                  for v in values]
    cols = np.broadcast_arrays(*values)
    cols = [np.atleast_1d(c) for c in cols]
    n = cols[0].size
    if not all(np.all(np.isfinite(c)) for c in cols):
        raise InputError("build_particles: every value must be finite")
    if not np.all((cols[0] > -1.0) & (cols[0] < 1.0)):
        raise InputError("build_particles: delta = dp/p0 must be in (-1, 1)")
    # Normalised after scaling by the largest component: (1e200, 0, 0) overflowed to (0, 0, 0).
    scale = np.maximum(np.maximum(np.abs(cols[6]), np.abs(cols[7])), np.abs(cols[8]))
    if np.any(scale == 0):
        raise InputError("build_particles: the spin must be non-zero")
    cols[6:9] = [c / scale for c in cols[6:9]]
    norm = np.sqrt(cols[6] ** 2 + cols[7] ** 2 + cols[8] ** 2)
    p = Particles(n)
    p.x[:], p.px[:], p.y[:], p.py[:], p.tau[:] = (c.ravel() for c in cols[1:6])
    p.ptau[:] = [_sextant.ptau_from_delta(self, float(d)) for d in cols[0].ravel()]
    p.sx[:], p.sy[:], p.ss[:] = (c.ravel() / norm.ravel() for c in cols[6:9])
    return p


def _ring_track(self, particles, num_turns, monitor_every=1, with_progress=None, threads=0, mode="element",
                map_order=3, map_form="symplectic", map_tolerance=1e-7):
    """Track particles in place, turn by turn.

    Parameters
    ----------
    particles : Particles
        The beam at s = 0; tracked in place.
    num_turns : int
        Turns to track.
    monitor_every : int
        Record the beam every this many turns (and at turn 0 and after the last turn).
    with_progress : bool, optional
        A tqdm bar with the time left; None: when stderr is a terminal or in Jupyter.
    threads : int
        OpenMP threads; 0: the run chooses.
    mode : str
        "element" (element by element) or "map" (map mode, as tracking.mode = map, with
        its shadow check: a beam outside what the maps reproduce raises ValueError).
    map_order : int
        The maps' truncation order (tracking.map.order), in map mode.
    map_form : str
        "symplectic" or "taylor" (tracking.map.form), in map mode.
    map_tolerance : float
        The shadow check's spin-rate tolerance in rad/s (tracking.map.tolerance), in map mode.

    Returns
    -------
    TrackResult
        numpy arrays of shape (particles, records), as Xsuite's monitors.
    """
    cb, close = _progress(with_progress, "track")
    try:
        d = _sextant.track_record(self, particles, _count(num_turns, "track: num_turns"),
                                  _count(monitor_every, "track: monitor_every"),
                                  _count(threads, "track: threads", 0), cb, mode,
                                  _count(map_order, "track: map_order"), map_form, float(map_tolerance))
    finally:
        close()
    return TrackResult(d)


Ring.from_file = staticmethod(_ring_from_file)
Ring.preset = staticmethod(_ring_preset)
Ring.twiss = _ring_twiss
Ring.to_file = _ring_to_file
Ring.__repr__ = _ring_repr
Particles.__repr__ = _particles_repr
Ring.spin_optics = _ring_spin_optics
Ring.predicted_sct = _ring_predicted_sct
Ring.spin_tune_vs = _ring_spin_tune_vs
Ring.invariant_spin_field = _ring_invariant_spin_field
Ring.build_particles = _ring_build_particles
Ring.track = _ring_track
