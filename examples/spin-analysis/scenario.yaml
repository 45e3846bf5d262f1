# Spin analysis from the maps: the paper's ring (hybrid696) with a beam that has both
# transverse emittances, its spin coherence time predicted from the spin optics (no
# tracking) and checked by tracking, and the sextupoles chosen for it by the optimiser
# with one family (sextupole.strength: +k_s at QF, -k_s at QD) and with two
# (sextupole.qf, sextupole.qd set apart).
ring:
  sextupole:
    strength: 0.0
beam:
  particles: 74
  momentum:
    sigma: 1e-4       # Gaussian, cut at 2 sigma, quantiles (the paper's beam)
  transverse:
    emittance_x: 1e-7 # m rad, rms geometric, matched to the Twiss functions at s = 0
    emittance_y: 1e-7
tracking:
  duration: 0.02      # 11.5 synchrotron periods (T_s = 1.73 ms): the tracked checks
control:
  pid:
    enabled: false    # the sextupoles stay where each run sets them
