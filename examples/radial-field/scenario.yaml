# A uniform radial magnetic field B_r over the whole ring (ring.imperfections.radial_field,
# set by run.sh from 1 pT to 1 nT) with both beams stored: the headline PID beam (74
# particles, 20 ms, K_P = K_D = 300; the polarimeter reads both beams), each particle
# launched on its own closed orbit (which B_r lifts off the mid-plane: launched on the
# design orbit, the beam would oscillate vertically about it and the short fit of
# ds_y/dt would see that oscillation).
ring:
  quadrupole:
    gradient: 0.05
beam:
  particles: 74
  direction: both
  launch: closed_orbit
tracking:
  duration: 0.02
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
  polarimeter:
    beam: mean
