# Random quadrupole misalignments with both beams: every quadrupole offset horizontally
# and vertically by Gaussian draws of one rms (ring.errors.quadrupole.dx_rms, dy_rms, set
# by run.sh to 1, 10 and 100 um), 20 seeds each (ring.errors.seed). 16 particles of the
# paper's momentum spread, each launched on its own closed orbit; the sextupoles off and
# no loop (the misalignments alone), RF on, 5 ms.
ring:
  quadrupole:
    gradient: 0.05
beam:
  particles: 16
  direction: both
  launch: closed_orbit
tracking:
  duration: 0.005
control:
  pid:
    enabled: false
output:
  figures: false
  hdf5: false
