ring:
  quadrupole:
    gradient: [0.05
beam:
  particles: 74
