# One second of storage with the paper's fast loop (K_P = 300, K_D = 300, tau = 0.1 ms,
# cumulative window, no noise), 74 particles.
beam:
  particles: 74
tracking:
  duration: 1.0
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
output:
  record_stride: 100
  checkpoint_interval: 60
