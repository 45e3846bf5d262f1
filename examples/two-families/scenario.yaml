# Several sextupole families in the loop without an oracle: the beam of
# examples/spin-analysis (both transverse emittances, 1e-7 m rad rms geometric, sigma_delta
# 1e-4) and a pilot bunch of four times its vertical emittance, read apart by the
# polarimeter. run.sh sets the ring, the families and the scheme of each case.
ring:
  sextupole:
    strength: 0.0
beam:
  particles: 24
  momentum:
    sigma: 1e-4       # Gaussian, cut at 2 sigma, quantiles
  transverse:
    emittance_x: 1e-7 # m rad, rms geometric, matched at s = 0
    emittance_y: 1e-7
  pilot:
    particles: 24
    emittance_y_factor: 4   # the pilot bunch: 4e-7 m rad vertically
tracking:
  duration: 1         # s of storage, 577 synchrotron periods (run.sh's arguments shorten it)
  mode: element       # (map mode stops here: a particle leaves the maps' checked box)
output:
  hdf5: false
