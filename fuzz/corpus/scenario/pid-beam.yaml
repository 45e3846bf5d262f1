# Study 5 (paper figs. 8, 9): the headline study, the same as `sextant run` without a
# file: 74 particles, |k_q| = 0.05 T/m, PID K_P = 300, K_I = 0, K_D = 300, tau = 0.1 ms,
# cumulative window, no initial guess of k_s, 20 ms of storage; rates fitted over the
# second half.
ring:
  quadrupole:
    gradient: 0.05
beam:
  particles: 74
tracking:
  duration: 0.02
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
