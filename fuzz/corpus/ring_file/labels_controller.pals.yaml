PALS:
  version: null
  extension_labels:
    prefixes:
      bmad_: "another code's keys"
    names:
      OtherCodeP: "another code's group"
  facility:
    - begin:
        kind: BeginningEle
        ReferenceP: {species_ref: proton}
    - qf:
        kind: Quadrupole
        length: 0.1
        MagneticMultipoleP: {Kn1: 1.0, Kn2: 0.5}
        OtherCodeP: {anything: 1}
        bmad_tracking: {method: symp}
    - qd:
        inherit: qf
        MagneticMultipoleP: {Kn1: -1.0}
    - d:
        kind: Drift
        length: 4.9
    - rf:
        kind: RFCavity
        RFP: {voltage: 1000.0, harmon: 1}
    - cell:
        kind: BeamLine
        line: [qf, d, qd, d]
    - ring:
        kind: BeamLine
        line:
          - begin
          - cell: {repeat: 4}
          - rf
    - focusing:
        kind: Controller
        variables: {k: 1.0}
        controls:
          - {parameter: 'q.*f|nothing>MagneticMultipoleP.Kn1', expression: "1 * k"}
    - lat:
        kind: Lattice
        branches: [ring]
    - use: lat
