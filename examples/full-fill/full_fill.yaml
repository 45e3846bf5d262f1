# A full fill: 1000 s of storage (257.7 million turns) of the 74-particle beam
# (quantiles of a Gaussian delta, sigma 1e-4, cut at 2 sigma), RF on, k_s = 0 at
# injection, under the slow noisy loop the paper proposes for real polarimeters (the same
# loop as examples/long-storage/slow_loop.yaml, there for 1 s): updates every 50 ms
# (20000 in the fill), 100 urad of Gaussian noise on each measured <s_x>, K_P = 0.6,
# K_I = K_D = 0, per-period window. Tracked with the validated spin-orbit maps
# (tracking.mode: map, order 3; docs/performance.md, "Map mode").
beam:
  particles: 74
tracking:
  duration: 1000.0
  mode: map
  # The Taylor form, 1.7 times faster: this beam's particles start on their closed
  # orbits (no betatron amplitude), and over 1e8 turns their synchrotron amplitude
  # <ptau^2> moved the same in both forms to two digits (docs/performance.md,
  # "Symplectic form"). A beam with betatron amplitude needs the default, symplectic.
  map:
    form: taylor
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
  record_stride: 257744   # per-particle spins in run.h5 about every second (1000 records)
  checkpoint_interval: 60 # a checkpoint every minute of wall time
