elements:
  D:  {type: deflector, length: 6.85, radius: 52.33014528, field_index: 1, steps: 2}
  O:  {type: drift, length: 3.625}
  QF: {type: quadrupole, length: 0.4, gradient: 0.05, sextupole: 0.001, family: F}
  QD: {type: quadrupole, length: 0.4, gradient: -0.05, family: D}
  M:  {type: monitor}
  RF: {type: rf_cavity, voltage: 1890, harmonic: 80}
sequence:
  - M
  - {repeat: 2, sequence: [D, O, QF, O, {repeat: 1, sequence: [D, O, QD, O]}]}
  - RF
