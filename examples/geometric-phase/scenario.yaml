# A geometric-phase case: the electrodes of two deflectors of one cell offset radially
# (DEF0 by +0.1 mm, DEF1 by -0.1 mm) and a longitudinal field in the two drifts of cell 0
# (O0a +1 uT, O0b -1 uT, so that its own spin rotation cancels round the ring), set as
# per-element errors (ring.errors.elements). One particle at the reference momentum on its
# closed orbit, RF off, no sextupoles, no loop, both beams, 5 ms. run.sh takes each error
# alone, doubles the field and flips the offsets, and runs the PID beam with both.
ring:
  quadrupole:
    gradient: 0.05
  rf:
    enabled: false
  errors:
    elements: "DEF0.dx=1e-4, DEF1.dx=-1e-4, O0a.longitudinal_field=1e-6, O0b.longitudinal_field=-1e-6"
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
