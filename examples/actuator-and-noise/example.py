"""Study 9 from Python: hysteresis, ripple and polarimeter noise."""
import sextant

cases = {"hysteresis": {"control.actuator.hysteresis_width": 2e-4, "control.actuator.saturation": 5e-3},
         "ripple": {"control.actuator.ripple_amplitude": 5e-4, "control.actuator.ripple_frequency": 5000},
         "noise": {"control.polarimeter.noise": 1e-4, "control.pid.kp": 5, "control.pid.kd": 0,
                   "tracking.duration": 0.05}}
for name, s in cases.items():
    r = sextant.run("examples/actuator-and-noise/scenario.yaml", set=s, record=False)
    print(f"{name}: final k_s {r.final_sextupole_strength:.5g} T/m^2, rms {r.spin_rate_rms:.3g} rad/s")
