ring:
  sextupole:
    strenght: -0.00134
