"""The paper's PID as a control room would run it: a separate process, a PyTango client of
`sextant serve`, reading the polarimeter each controller period and writing the
sextupole setpoint. The law is the built-in one (control/pid.hpp: positional form,
output = k_s0 + K_P e + K_I sum(e) tau + K_D (e_n - e_n-1), e = 0 - measured <s_x>), in
the same order of operations, so in lock-step the run is the built-in loop's to the bit.
Usage: python3 client.py DEVICE [KP KI KD]   (DEVICE: tango://HOST:PORT/sextant/ring/1#dbase=no)"""
import sys
import time

import tango


def connect(name, timeout=60.0):
    t0 = time.monotonic()
    while True:
        try:
            proxy = tango.DeviceProxy(name)
            proxy.ping()
            return proxy
        except tango.DevFailed:
            if time.monotonic() - t0 > timeout:
                raise
            time.sleep(0.05)


def main():
    ring = connect(sys.argv[1])
    kp, ki, kd = (float(v) for v in sys.argv[2:5]) if len(sys.argv) >= 5 else (300.0, 0.0, 300.0)
    ring.Start()
    offset, e1, e_tot, n = None, 0.0, 0.0, 0
    while True:
        if ring.WaitPeriod(n + 1) < n + 1:
            if ring.state() != tango.DevState.RUNNING:
                break
            continue  # not yet (WaitPeriod returns after 2 s to keep within Tango's timeout)
        measured, period = ring.measured_sx, ring.controller_period
        if offset is None:
            offset = ring.sextupole_strength  # the knob as applied during the first period
        e = 0.0 - measured
        diff = e - e1 if n > 0 else 0.0
        p = kp * e
        d = kd * diff
        e_tot = e_tot + e * period
        ring.sextupole_strength = offset + p + ki * e_tot + d
        ring.Step()
        e1 = e
        n += 1
    while ring.state() == tango.DevState.RUNNING:
        time.sleep(0.01)
    if ring.state() != tango.DevState.OFF:
        sys.exit(f"client: the served run ended in state {ring.state()}")
    print(f"client: {n} periods driven; last k_s {ring.sextupole_strength:.9g} T/m^2; ring time {ring.time:.6g} s")


if __name__ == "__main__":
    main()
