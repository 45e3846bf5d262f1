"""Study 4 from Python: the synchrotron-period loop on one delta = 1e-4 particle."""
import sextant

r = sextant.run("examples/pid-single-particle/synchrotron_window.yaml")
print("k_s per update (T/m^2):", r.control["ks_set"][:5], "...", r.control["ks_set"][-1])
print("final k_s", r.final_sextupole_strength, "(fixed-scan optimum -0.00164978)")
