# PALS lattice written by sextant from the built-in default scenario
# Standard: pals-project/pals commit e6e4437 (2026-08-03).
# Conventions (docs/interchange.md): x outward, y up, s along the beam; a positive bend angle
# bends towards -x. A deflector is a Bend with Kn0_from_g_ref: false and En0 = -E0 (E0 > 0
# towards the centre). sextant_P (a registered extension) holds sextant's own element model;
# sextant reads it back exactly and checks that the PALS groups agree with it.
# Circumference 696 m, 11 elements.
PALS:
  version: null  # the standard has no numbered release yet
  extension_labels:
    prefixes:
      sextant_: "sextant's exact element model (type and parameter table)"
  facility:
    - sextant_begin:
        kind: BeginningEle
        ReferenceP:
          species_ref: proton
          pc_ref: 700740372.2602351  # eV
    - polarimeter:
        kind: Marker
        sextant_P:
          type: marker
    - DEF0:
        kind: Bend
        length: 173.6  # angle 3.141592653589793 rad
        BendP:
          radius_ref: 55.25859624150606
          Kn0_from_g_ref: false  # electric: no magnetic bend field
        ElectricMultipoleP:
          En0: -7588111.2844914645  # E_x on the reference orbit (V/m)
          En1: 137320.01535702878  # dE_x/dx = n E0/R (V/m^2); the field is E_r = -E0 (R/r)^n exactly (sextant_P)
        sextant_P:
          type: deflector
          length: 173.6
          radius: 55.25859624150606
          field_index: 1
          edge: hard
          fringe_length: 0.05
    - O0a:
        kind: Drift
        length: 87
        sextant_P:
          type: drift
          length: 87
    - QF0:
        kind: Quadrupole
        length: 0.2
        MagneticMultipoleP:
          Bn1: 0.05  # T/m
          Bn2: -0.02  # T/m^2: B_y = Bn2 (x^2 - y^2)/2
        sextant_P:
          type: quadrupole
          length: 0.2
          gradient: 0.05
          sextupole: 0.01
          family: F
    - RF:
        kind: RFCavity
        length: 0
        RFP:
          voltage: 1890
          harmon: 80
          zero_phase: BELOW_TRANSITION
          phase: 0.5  # rad/2pi
        sextant_P:
          type: rf_cavity
          voltage: 1890
          harmonic: 80
          frequency_offset: 0
          phase: 3.141592653589793
          enabled: true
    - O0b:
        kind: Drift
        length: 87
        sextant_P:
          type: drift
          length: 87
    - DEF1:
        kind: Bend
        length: 173.6  # angle 3.141592653589793 rad
        BendP:
          radius_ref: 55.25859624150606
          Kn0_from_g_ref: false  # electric: no magnetic bend field
        ElectricMultipoleP:
          En0: -7588111.2844914645  # E_x on the reference orbit (V/m)
          En1: 137320.01535702878  # dE_x/dx = n E0/R (V/m^2); the field is E_r = -E0 (R/r)^n exactly (sextant_P)
        sextant_P:
          type: deflector
          length: 173.6
          radius: 55.25859624150606
          field_index: 1
          edge: hard
          fringe_length: 0.05
    - O1a:
        kind: Drift
        length: 87
        sextant_P:
          type: drift
          length: 87
    - QD1:
        kind: Quadrupole
        length: 0.4
        MagneticMultipoleP:
          Bn1: -0.05  # T/m
          Bn2: 0.02  # T/m^2: B_y = Bn2 (x^2 - y^2)/2
        sextant_P:
          type: quadrupole
          length: 0.4
          gradient: -0.05
          sextupole: -0.01
          family: D
    - O1b:
        kind: Drift
        length: 87
        sextant_P:
          type: drift
          length: 87
    - sextant_ring:
        kind: BeamLine
        line:
          - sextant_begin
          - polarimeter
          - DEF0
          - O0a
          - QF0
          - RF
          - QF0
          - O0b
          - DEF1
          - O1a
          - QD1
          - O1b
    - quadrupole.gradient:
        kind: Controller
        variables:
          value: 0.05  # T/m
        controls:
          - parameter: "QD1>MagneticMultipoleP.Bn1"
            expression: "-1 * value"
          - parameter: "QF0>MagneticMultipoleP.Bn1"
            expression: "1 * value"
    - sextupole.strength:
        kind: Controller
        variables:
          value: 0.01  # T/m^2
        controls:
          - parameter: "QF0>MagneticMultipoleP.Bn2"
            expression: "-2 * value"
          - parameter: "QD1>MagneticMultipoleP.Bn2"
            expression: "2 * value"
    - sextant_lattice:
        kind: Lattice
        branches:
          - sextant_ring
    - use: sextant_lattice
