# Study 4 (paper figs. 6, 7), the paper's settings: one delta = 1e-4 particle, RF on,
# PID K_P = 300, K_I = 0, K_D = 300 (e_diff = e_n - e_n-1), tau = 0.1 ms (26 turns),
# cumulative polarimeter window, no initial guess of k_s. Output limited to
# +-0.1 T/m^2 (the paper's fig. 7 range): without the limit the particle's own
# first-order synchrotron oscillation of s_x (+-10 mrad) drives k_s to +-2 T/m^2 and
# the particle is lost after 8 ms.
beam:
  particles: 1
  momentum:
    delta: 1.0e-4
tracking:
  duration: 0.1
  threads: 1
control:
  pid:
    enabled: true
    kp: 300
    ki: 0
    kd: 300
    period: 1.0e-4
    output_min: -0.1
    output_max: 0.1
