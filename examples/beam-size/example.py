"""Study 6 from Python: beam radii 2 mm, 5 mm, 1 cm with the PID."""
import sextant

s = sextant.scan("examples/beam-size/scenario.yaml", "beam.transverse.radius", [0.002, 0.005, 0.01])
for radius, rms in zip(s.values, s.spin_rate_rms):
    print(f"radius {radius * 1e3:.0f} mm: rms spin rate {rms * 1e3:.3f} mrad/s")
