"""Study 3 from Python: rate changes at delta = 0, 1e-4, 2e-4 for one field change at a time."""
import sextant

KS = -0.00164862
cases = {"optimum": {}, "k_s x 1.01": {"ring.sextupole.strength": 1.01 * KS},
         "k_q x 0.999": {"ring.quadrupole.gradient": 0.04995}, "RF +1 ppb": {"ring.rf.frequency_offset": 1e-9}}
fits = {}
for name, change in cases.items():
    fits[name] = sextant.run("examples/fixed-sextupole-sensitivity/scenario.yaml",
                             set={"ring.sextupole.strength": KS, **change}, record=False).rate_vs_delta
at = lambda c, d: c[0] + c[1] * d + c[2] * d * d  # noqa: E731
for name, c in fits.items():
    print(name, [round(1e3 * (at(c, d) - at(fits["optimum"], d)), 3) for d in (0, 1e-4, 2e-4)], "mrad/s")
