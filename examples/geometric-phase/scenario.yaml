# A geometric-phase case: the electrodes of two deflectors offset radially (DEF0 by
# +0.1 mm, DEF1 by -0.1 mm) and a longitudinal field in a drift after each of them
# (O0b +1 uT between DEF0 and DEF1, O1b -1 uT between DEF1 and DEF2, so that the field's
# own spin rotation cancels round the ring), set as per-element errors
# (ring.errors.elements). The four rotations alternate round the ring: about y in DEF0,
# about s in O0b, about -y in DEF1, about -s in O1b. One particle at the reference
# momentum on its closed orbit, RF off, no sextupoles, no loop, both beams, 5 ms. run.sh
# takes each error alone, flips each, doubles the field, reverses the quadrupoles, and
# puts both fields between the same two deflectors.
ring:
  quadrupole:
    gradient: 0.05
  rf:
    enabled: false
  errors:
    elements: "DEF0.dx=1e-4, DEF1.dx=-1e-4, O0b.longitudinal_field=1e-6, O1b.longitudinal_field=-1e-6"
beam:
  particles: 1
  momentum:
    delta: 0
  direction: both
  launch: closed_orbit
tracking:
  duration: 0.005
control:
  pid:
    enabled: false
output:
  figures: false
