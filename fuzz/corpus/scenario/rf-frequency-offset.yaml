# Study 7 (paper fig. 12): RF frequency offsets (run.sh: 1 and 10 ppb), with the PID
# and without sextupoles. Headline PID beam otherwise.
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
