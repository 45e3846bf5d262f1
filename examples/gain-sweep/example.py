"""Gain sweep from Python: K_P = K_D."""
import sextant

s = sextant.scan("examples/gain-sweep/scenario.yaml", "control.pid.kp,control.pid.kd", [10, 30, 100, 300, 1000, 3000])
for g, rms, k in zip(s.values, s.spin_rate_rms, s.final_sextupole_strength):
    print(f"K_P = K_D = {g:g}: rms {rms:.3g} rad/s, final k_s {k:.4g}")
