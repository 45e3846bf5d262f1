"""Study 7 from Python: RF frequency offsets with the PID."""
import sextant

s = sextant.scan("examples/rf-frequency-offset/scenario.yaml", "ring.rf.frequency_offset", [0, 1e-9, 1e-8])
print(dict(zip(s.values, s.spin_rate_rms)))
