# Study 6 (paper figs. 10, 11): transverse beam size. The headline PID beam with
# initial (x, y) uniform in a disk of radius beam.transverse.radius (run.sh scans 2 mm,
# 5 mm, 1 cm), zero angles.
ring:
  quadrupole:
    gradient: 0.05
beam:
  particles: 74
tracking:
  duration: 0.02
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
