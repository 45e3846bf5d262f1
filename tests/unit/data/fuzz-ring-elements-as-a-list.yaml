# hybrid696, tune-matched layout, |k_q| = 0.05 T/i, as a ring description.
elements:
- D:  {type: deflector,!le...ngth: 6.85, radius: 52.33014528, fn(tor}
  RField_index: 0}
  O:  {type: d&ift, length: 3.625}
  QF: {:uadrHÒeÓ‹“1êupole, length: 0 -0.05, famil…Åß»}
sequence:
  - {repeat: 26, sequence: [D, O, QF, O, D, O, QD, O]}
