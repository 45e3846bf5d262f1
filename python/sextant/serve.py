"""`sextant serve`: the simulated ring as a device that control-room software drives.

Two layers:

- ``RingSession`` is the protocol-neutral face: setpoints with readbacks for every knob of
  the ring -- the loop's (the sextupole families the scenario's control.pid.knob names,
  through their actuators) and the others (quadrupole family, RF voltage and frequency
  offset, stray fields: set directly) -- readouts once per controller period (the
  polarimeter's <s_x>, what it measured, every knob as applied),
  the ring's clock, start and stop, and a log of every setpoint change with the period
  and the storage time at which it took effect. The run is ``sextant.run`` with the
  session as its controller and ``tracking.pace`` (default real_time), so a setpoint
  written between two periods acts at the next one, as in a real ring. A session's log
  replayed (``replay_controller``) gives the session's run bit for bit, paced or not.
- ``SextantRing`` is a Tango device (PyTango, Debian's python3-tango) over a session. An
  EPICS server (Channel Access or PV Access) would sit on the same ``RingSession``
  methods; none is shipped, as Debian 12 packages no Python EPICS server library.

Run without a Tango database: ``sextant serve [SCENARIO] [--set K=V ...] --port 45450``
(clients use ``tango://HOST:45450/sextant/ring/1#dbase=no``).
"""
import argparse
import json
import threading

import sextant


class Stopped(Exception):
    """Raised inside the controller hook to end a session's run early."""


class RingSession:
    """One simulated fill driven from outside (module docstring). Thread-safe: the run
    goes on in a thread of its own; every method may be called from any thread."""

    def __init__(self, scenario=None, set=None, pace="real_time", output=None, lock_step=False):
        self._path = scenario
        self._sets = dict(set or {})
        self._sets["tracking.pace"] = pace
        # The session is the loop's controller: without the loop on, the control system
        # would call it and apply nothing.
        self._sets["control.pid.enabled"] = True
        self._output = output
        self._lock = threading.Lock()
        self._asked = {}      # knob -> value written, not yet taken by the loop
        self._held = {}       # knob -> the set value the loop holds (its families)
        self._knobs = None    # the loop's knobs, in order (known from the first period)
        self._period = 0
        self.readouts = []    # one dict per controller period
        self.setpoint_log = []  # (period, time s, knob, value): every change, in order
        self._stop = threading.Event()
        # Lock-step: each period's readout waits for step() before the loop takes the
        # setpoints, so an outside controller acts on every period as one inside would.
        self._lock_step = lock_step
        self._stepped = 0
        self._ended = False
        self._turn = threading.Condition(self._lock)
        self._thread = None
        self.result = None    # the sextant.Run when the run ended
        self.error = None     # the exception that ended it, if one did
        sc = sextant.scenario(scenario, self._sets)  # bad keys fail here, not in the thread
        self._declared = [k.strip() for k in sc.get("control.pid.knob").split(",") if k.strip()]
        ring = sextant.Ring.from_scenario(sc)
        self._ring_knobs = list(ring.knobs)  # every knob of the ring, in its order

    # -- the knobs ------------------------------------------------------------------
    def knobs(self):
        """The loop's knobs (names as the scenario writes them)."""
        with self._lock:
            return list(self._knobs or self._declared)

    def ring_knobs(self):
        """Every knob of the ring (the loop's among them), in the ring's order."""
        with self._lock:
            return list(self._ring_knobs)

    def set(self, knob, value):
        """A new set value for `knob`, taken at the next controller period: a loop knob
        through its family's actuator, any other knob of the ring directly."""
        value = float(value)
        if knob not in self.knobs() and knob not in self.ring_knobs():
            raise KeyError(f"no knob {knob!r} in this session (its knobs: {', '.join(self.ring_knobs())})")
        if value != value:
            raise ValueError(f"setpoint for {knob!r} is not a number")
        with self._lock:
            self._asked[knob] = value

    def setpoint(self, knob):
        """The value last written for `knob` (taken or not), or the one the loop holds."""
        with self._lock:
            return self._asked.get(knob, self._held.get(knob, float("nan")))

    def readback(self, knob):
        """The knob's value as applied at the last controller period (NaN before the first)."""
        with self._lock:
            if not self.readouts:
                return float("nan")
            r = self.readouts[-1]
            return r["knobs"][knob] if knob in r["knobs"] else r["ring_knobs"][knob]

    # -- readouts and clock ------------------------------------------------------------
    def latest(self):
        """The last period's readout: period, time (s), mean_sx, measured (rad), period_s
        (the controller period, s), knobs (the loop's, as applied during it), ring_knobs
        (every knob of the ring at its end)."""
        with self._lock:
            return dict(self.readouts[-1]) if self.readouts else None

    def clock(self):
        """Storage time of the last period (s)."""
        r = self.latest()
        return r["time"] if r else 0.0

    def running(self):
        return self._thread is not None and self._thread.is_alive()

    # -- start, stop -------------------------------------------------------------------
    def start(self):
        if self._thread is not None:
            raise RuntimeError("this session has already run (start a new one)")
        self._thread = threading.Thread(target=self._run, name="sextant-session", daemon=True)
        self._thread.start()

    def stop(self, timeout=None):
        """Ends the run at the next controller period and waits for it."""
        self._stop.set()
        with self._turn:
            self._turn.notify_all()
        self.wait(timeout)

    def step(self):
        """Lock-step: the setpoints written for the last period are complete; go on."""
        with self._turn:
            self._stepped = self._period
            self._turn.notify_all()

    def wait_period(self, n, timeout=None):
        """Blocks until period n has been published or the run ended; the last period."""
        with self._turn:
            self._turn.wait_for(lambda: self._period >= n or self._ended, timeout)
            return self._period

    def wait(self, timeout=None):
        if self._thread is not None:
            self._thread.join(timeout)

    def _run(self):
        try:
            self._run_scenario()
        finally:
            with self._turn:
                self._ended = True
                self._turn.notify_all()

    def _run_scenario(self):
        try:
            self.result = sextant.run(self._path, set=self._sets, output=self._output, controller=self._controller,
                                      with_progress=False)
        except Exception as e:  # noqa: BLE001 (kept for the device's state)
            if not self._stop.is_set():
                self.error = e

    def _controller(self, m):
        if self._stop.is_set():
            raise Stopped("stopped from outside")
        with self._turn:
            self._period += 1
            if self._knobs is None:
                self._knobs = list(m.knobs)
                self._held = dict(m.knobs)
            self.readouts.append({"period": self._period, "time": m.time, "mean_sx": m.mean_sx,
                                  "measured": m.measured, "period_s": m.period, "knobs": dict(m.knobs),
                                  "ring_knobs": dict(m.ring_knobs)})
            self._turn.notify_all()
            if self._lock_step:
                self._turn.wait_for(lambda: self._stepped >= self._period or self._stop.is_set())
                if self._stop.is_set():
                    raise Stopped("stopped from outside")
            out = {}
            for k in self._knobs:
                if k in self._asked:
                    v = self._asked.pop(k)
                    if v != self._held[k]:
                        self.setpoint_log.append((self._period, m.time, k, v))
                    self._held[k] = v
                out[k] = self._held[k]
            # The ring's other knobs: sent only when changed (each setting re-prepares
            # its elements, and in map mode moves the maps).
            for k in list(self._asked):
                v = self._asked.pop(k)
                if v != m.ring_knobs[k]:
                    self.setpoint_log.append((self._period, m.time, k, v))
                    out[k] = v
            return out


def replay_controller(log, knobs):
    """A controller that applies a session's setpoint log at the periods it recorded and
    holds the knobs otherwise: the session's run again, bit for bit. `knobs`: the
    session's initial knob values {name: value}."""
    by_period = {}
    for period, _, knob, value in log:
        by_period.setdefault(period, []).append((knob, value))
    held = dict(knobs)
    count = [0]

    def controller(m):
        count[0] += 1
        other = {}
        for knob, value in by_period.get(count[0], []):
            if knob in held:
                held[knob] = value
            else:
                other[knob] = value  # another knob of the ring: sent once, at its period
        return {**held, **other}
    return controller


def tango_device(scenario="", set=None, pace="real_time", output="", lock_step=False):
    """The Tango device class over a session of `scenario` with overrides `set` at `pace`
    (its device properties' defaults; PyTango is imported only when a device is wanted)."""
    from tango import AttrWriteType, DevState
    from tango.server import Device, attribute, command, device_property
    defaults = {"scenario": scenario or "", "sets": json.dumps(set or {}), "pace": pace, "output": output or "",
                "lock_step": bool(lock_step)}

    class SextantRing(Device):
        """The ring of a sextant scenario, run at tracking.pace (real_time by default).
        Attributes: the first loop knob as `sextupole_strength` (write: setpoint; read:
        the value applied at the last period), time, period, mean_sx, measured_sx.
        Commands: Start, Stop, SetKnob([name, value]) (any knob of the ring), ReadKnob(name)
        (its value at the last period), Knobs (the loop's), RingKnobs (every knob and its
        value at the last period, JSON), Readouts, SetpointLog
        (JSON), WaitPeriod(n), Step (lock-step: the loop waits for it every period). State:
        ON before Start, RUNNING, OFF when the run ended (its outputs written), FAULT on
        error."""

        scenario = device_property(dtype=str, default_value=defaults["scenario"])
        sets = device_property(dtype=str, default_value=defaults["sets"])  # JSON {key: value}
        pace = device_property(dtype=str, default_value=defaults["pace"])
        output = device_property(dtype=str, default_value=defaults["output"])  # the run directory ("": none)
        lock_step = device_property(dtype=bool, default_value=defaults["lock_step"])

        def init_device(self):
            super().init_device()
            self.session = RingSession(self.scenario or None, json.loads(self.sets), pace=self.pace,
                                       output=self.output or None, lock_step=self.lock_step)
            self.set_state(DevState.ON)

        def dev_state(self):
            s = self.session
            if s.error is not None:
                return DevState.FAULT
            if s.running():
                return DevState.RUNNING
            return DevState.OFF if s.result is not None or s._thread is not None else DevState.ON

        def _first(self):
            return self.session.knobs()[0]

        @attribute(dtype=float, access=AttrWriteType.READ_WRITE, unit="T/m^2",
                   doc="the first loop knob: write a setpoint, read the value applied at the last period")
        def sextupole_strength(self):
            return self.session.readback(self._first())

        @sextupole_strength.write
        def sextupole_strength(self, value):
            self.session.set(self._first(), value)

        @attribute(dtype=float, unit="s", doc="storage time of the last controller period")
        def time(self):
            return self.session.clock()

        @attribute(dtype=int, doc="controller periods done")
        def period(self):
            r = self.session.latest()
            return r["period"] if r else 0

        @attribute(dtype=float, unit="rad", doc="beam <s_x> at the polarimeter, last period")
        def mean_sx(self):
            r = self.session.latest()
            return r["mean_sx"] if r else float("nan")

        @attribute(dtype=float, unit="rad", doc="what the polarimeter measured, last period")
        def measured_sx(self):
            r = self.session.latest()
            return r["measured"] if r else float("nan")

        @attribute(dtype=float, unit="s", doc="the controller period (NaN before the first)")
        def controller_period(self):
            r = self.session.latest()
            return r["period_s"] if r else float("nan")

        @command(dtype_in=int, dtype_out=int,
                 doc_in="a period", doc_out="the last period published (less than asked: the run ended)")
        def WaitPeriod(self, n):
            return self.session.wait_period(n, timeout=2.0)

        @command(doc_in="lock-step: this period's setpoints are written; the loop goes on")
        def Step(self):
            self.session.step()

        @command
        def Start(self):
            self.session.start()

        @command
        def Stop(self):
            self.session.stop(timeout=60)

        @command(dtype_in=[str])
        def SetKnob(self, args):
            if len(args) != 2:
                raise ValueError("SetKnob takes [name, value]")
            self.session.set(args[0], float(args[1]))

        @command(dtype_out=str)
        def Knobs(self):
            return json.dumps(self.session.knobs())

        @command(dtype_out=str, doc_out="every knob of the ring and its value at the last period (JSON)")
        def RingKnobs(self):
            return json.dumps({k: self.session.readback(k) for k in self.session.ring_knobs()})

        @command(dtype_in=str, dtype_out=float, doc_in="a knob of the ring", doc_out="its value at the last period")
        def ReadKnob(self, name):
            if name not in self.session.ring_knobs():
                raise ValueError(f"no knob {name!r} (the ring's knobs: {', '.join(self.session.ring_knobs())})")
            return self.session.readback(name)

        @command(dtype_out=str)
        def Readouts(self):
            with self.session._lock:
                return json.dumps(self.session.readouts)

        @command(dtype_out=str)
        def SetpointLog(self):
            with self.session._lock:
                return json.dumps(self.session.setpoint_log)

    return SextantRing


def main(argv=None):
    p = argparse.ArgumentParser(prog="sextant serve", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", nargs="?", default="", help="scenario YAML (none: the default study)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a key (repeatable)")
    p.add_argument("--pace", default=None,
                   help="tracking.pace of the served run (default: the --set one, else real_time)")
    p.add_argument("--port", type=int, default=45450, help="the device server's port (no Tango database)")
    p.add_argument("--device", default="sextant/ring/1", help="the device name")
    p.add_argument("-o", "--output", default="", help="the run directory the served run writes (default: none)")
    p.add_argument("--lock-step", action="store_true",
                   help="each controller period waits for the client's Step: an outside loop, bit for bit")
    a = p.parse_args(argv)
    sets = {}
    for kv in a.set:
        if "=" not in kv:
            p.error(f"--set {kv!r}: expected KEY=VALUE")
        k, v = kv.split("=", 1)
        sets[k] = v
    pace = a.pace or sets.pop("tracking.pace", None) or "real_time"
    RingSession(a.scenario or None, sets, pace=pace)  # bad input: exit 2 before serving
    from tango.server import run
    device = tango_device(a.scenario, sets, pace, a.output, a.lock_step)
    print(f"sextant serve: {a.device} at tango://localhost:{a.port}/{a.device}#dbase=no", flush=True)
    run((device,), args=["sextant-serve", "ring", "-nodb", "-port", str(a.port), "-dlist", a.device])


if __name__ == "__main__":
    import sys
    try:
        main()
    except (sextant.InputError, KeyError, ValueError) as e:
        sys.stderr.write(f"sextant: error: {e}\n")
        sys.exit(2)
