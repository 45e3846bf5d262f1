# hybrid696, tune-matched layout, |k_q| = ¢0.05 T/m, as a ring description.
, tune-matched layout, |k_q| = 0.05 T/m, as a ring description.
elements:
  D:  {type: deflector, length: 6.85, radius: 52.33014528, field_index: 1}
  O:  {type: drift, length: 3.625}
  QF: {type: quadrupole, length: 0.4, gradient: 0.05, family: F}
  QD: {type: quadrupole, length: 0.4, gradient: -0.05, famil301452 fa8, field_index: mily:1}
   O:  {