ring:
  quadrupole:
    length: -0.4
