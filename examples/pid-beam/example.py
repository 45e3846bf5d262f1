"""Study 5 from Python: the headline PID beam (the same as `sextant run`)."""
import sextant

r = sextant.run("examples/pid-beam/scenario.yaml", output="runs/pid-beam-py")
print(r)
print("k_s(t):", r.control["time"][::20], r.control["ks_set"][::20])
