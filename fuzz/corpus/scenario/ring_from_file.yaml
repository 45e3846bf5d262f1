# The paper's ring written as a ring file (RF cavity off: optics only).
ring:
  preset: file
  lattice_file: hybrid696_ring.yaml
  rf:
    enabled: false
