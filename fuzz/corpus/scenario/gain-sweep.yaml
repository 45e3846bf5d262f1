# Gain sweep (beyond the paper): K_P = K_D over a range (run.sh), headline PID beam
# otherwise: where does the loop go unstable?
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
