# The EDM signal with both beams stored: the headline PID beam (74 particles, 20 ms,
# K_P = K_D = 300) clockwise and counter-clockwise at once, the polarimeter reading both
# beams' particles together (control.polarimeter.beam: mean), d = 1e-29 e cm (run.sh
# also runs it without the EDM and with the quadrupole polarity reversed).
ring:
  quadrupole:
    gradient: 0.05
species:
  edm: 1.0e-29
beam:
  particles: 74
  direction: both
tracking:
  duration: 0.02
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
  polarimeter:
    beam: mean
