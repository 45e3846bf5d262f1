# The paper's loop from outside: the headline PID beam (study 5: 74 particles, PID
# K_P = 300, K_I = 0, K_D = 300, tau = 0.1 ms), 5 ms of storage (49 controller periods),
# paced to the beam's clock. `sextant serve --lock-step` serves it; client.py, a separate
# process, runs the PID over Tango. `sextant run` of this file is the built-in loop.
beam:
  particles: 74
tracking:
  duration: 0.005
  pace: real_time
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
output:
  figures: false
