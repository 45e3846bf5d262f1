"""Study 8 from Python: vertical fields 1, 10, 100 pT and random 0-20 pT with the PID."""
import sextant

s = sextant.scan("examples/vertical-field/scenario.yaml", "ring.imperfections.vertical_field", [1e-12, 1e-11, 1e-10])
print(dict(zip(s.values, s.spin_rate_rms)))
r = sextant.run("examples/vertical-field/scenario.yaml", set={"ring.imperfections.vertical_field_spread": 2e-11})
print("random 0-20 pT: rms", r.spin_rate_rms, "B_V per period:", r.control["vertical_field"][:5])
