# One second of storage (beyond the paper, which stopped at milliseconds): the
# 74-particle beam with the slow loop the paper proposes for noisy polarimeters, updates
# every 50 ms (20 in the run) with 100 urad of noise on each <s_x>, K_P = 0.6
# (loop factor tau S K_P = 0.05 * 16.8 * 0.6 = 0.5 per update), K_D = 0, per-period window.
beam:
  particles: 74
tracking:
  duration: 1.0
control:
  pid:
    enabled: true
    kp: 0.6
    ki: 0
    kd: 0
    period: 0.05
  polarimeter:
    noise: 1.0e-4
    window: period
output:
  record_stride: 100   # per-particle spins every 100 turns in run.h5 (2578 records)
  checkpoint_interval: 60
