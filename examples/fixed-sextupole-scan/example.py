"""Study 1 from Python: PYTHONPATH=build/python /usr/bin/python3 examples/fixed-sextupole-scan/example.py"""
import sextant

scan = sextant.scan("examples/fixed-sextupole-scan/scenario.yaml", "ring.sextupole.strength", "-0.004:0.002:7",
                    output="runs/fixed-sextupole-scan-py")
print("k_s:", scan.values)
print("beam rate (rad/s):", scan.spin_rate_mean)
print(f"zero crossing {scan.zero_crossing:.6g} T/m^2 (paper -0.00134), R^2 = {scan.r2:.6f}")
