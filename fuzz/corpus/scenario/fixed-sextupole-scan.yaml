# Study 1 (paper fig. 3): beam spin rate vs a fixed sextupole strength k_s.
# 74 particles, Gaussian delta (sigma 1e-4, cut 2 sigma, quantiles), on the design orbit,
# RF on (h = 80, 1.89 kV), |k_q| = 0.05 T/m, no feedback. Scan ring.sextupole.strength.
ring:
  quadrupole:
    gradient: 0.05
  sextupole:
    strength: 0.0
beam:
  particles: 74
tracking:
  duration: 0.02      # 11.5 synchrotron periods (T_s = 1.73 ms)
control:
  pid:
    enabled: false
