"""Study 2 from Python: rates vs delta at k_s = 0 and at the optimum."""
import sextant

for ks in (0.0, -0.00164862):
    r = sextant.run("examples/rate-vs-delta/scenario.yaml", set={"ring.sextupole.strength": ks})
    c0, c1, c2 = r.rate_vs_delta
    print(f"k_s = {ks}: rms {r.spin_rate_rms:.4g} rad/s, rate = {c0:.3g} + {c1:.3g} delta + {c2:.4g} delta^2")
