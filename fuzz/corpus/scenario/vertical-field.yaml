# Study 8 (paper fig. 13): uniform vertical magnetic field 1, 10, 100 pT and a field
# redrawn uniformly in 0-20 pT every controller period (run.sh). Headline PID beam.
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
