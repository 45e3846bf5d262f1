# Study 4 with a controller period of one synchrotron period (1.734 ms = 447 turns): the
# particle's first-order oscillation of s_x averages out of every measurement, and the
# loop sees only the second-order drift the sextupoles act on. Gains for a loop factor
# tau S K ~ 0.5 per update (S = 21.8 rad/s per T/m^2 for this particle).
beam:
  particles: 1
  momentum:
    delta: 1.0e-4
tracking:
  duration: 0.1
  threads: 1
control:
  pid:
    enabled: true
    kp: 13
    ki: 0
    kd: 13
    period: 1.7342e-3
  polarimeter:
    window: period
