# A FODO ring written by hand in PALS (no bends: a periodic channel closed on itself),
# for the thin-lens tune test in tests/python/test_interchange.py.
#
# Cell: QF, drift, QD, drift; quadrupoles 0.1 m long with normalized strength
# |Kn1| = 1 /m^2 (focal length f = 1/(Kn1 l) = 10 m), lens centres L = 5 m apart
# (drifts 4.9 m). Thin-lens theory: cos(mu) = 1 - L^2/(2 f^2) = 0.875 per cell,
# mu = 0.50536 rad, so 8 cells give Q_x = Q_y = 8 mu/(2 pi) = 0.64345.
# Exercises: inline definitions, `inherit`, nested BeamLines with `repeat`,
# a Controller driving both quadrupoles.
PALS:
  version: null
  facility:
    - begin:
        kind: BeginningEle
        ReferenceP:
          species_ref: proton
    - qf:
        kind: Quadrupole
        length: 0.1
        MagneticMultipoleP:
          Kn1: 1.0
    - d:
        kind: Drift
        length: 4.9
    - cell:
        kind: BeamLine
        line:
          - qf
          - d
          - qd:
              inherit: qf
              MagneticMultipoleP:
                Kn1: -1.0
          - d
    - half:
        kind: BeamLine
        line:
          - cell:
              repeat: 2
    - ring:
        kind: BeamLine
        line:
          - begin
          - mon:
              kind: Instrument
          - half:
              repeat: 4
    - focusing:
        kind: Controller
        variables:
          k: 1.0
        controls:
          - parameter: qf>MagneticMultipoleP.Kn1
            expression: k
          - parameter: qd>MagneticMultipoleP.Kn1
            expression: -1 * k
    - fodo:
        kind: Lattice
        branches:
          - ring
    - use: fodo
