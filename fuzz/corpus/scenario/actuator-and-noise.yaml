# Study 9 (paper fig. 14 and text): hysteresis, power-supply ripple (5e-4 T/m^2 at
# 5 kHz) and polarimeter noise (100 urad with K_P = 5, K_D = 0). Headline PID beam.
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
