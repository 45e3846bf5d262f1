"""The README's numbers of examples/two-families from the outputs run.sh wrote (its first
table from ctest's 0.1 s, its second from the whole second), and its claims: two
families on two signals outlast one family, the spin optics' SCT at the loop's knobs is
the tracked one, and the loop, which knows no optimum, comes within a few per cent of
the optimiser's. python3 check.py OUT"""
import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "examples"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from readme_check import check, done, out_dir, require, summary  # noqa: E402
from final_knobs import window_mean  # noqa: E402

# README: tracked SCT (s), the spin optics' SCT at the knobs' mean over the fit window (s),
# and that mean (T/m^2: qf and qd, or k_s for one family), per ring and case.
TABLES = {
    0.1: {
        "hybrid696": {"one": ("66.84", "66.96", ["-0.001086"]),
                      "shared": ("6.973", "6.983", ["-0.001178", "-9.426e-05"]),
                      "matrix": ("631.6", "628.0", ["-0.001094", "-0.0009916"]), "optimum": "634.7"},
        "pedm800": {"one": ("56.20", "55.90", ["-0.002087"]),
                    "shared": ("34.40", "34.45", ["-0.002113", "-0.001409"]),
                    "matrix": ("128.0", "123.9", ["-0.002318", "-0.003512"]), "optimum": "126.2"},
    },
    1.0: {
        "hybrid696": {"one": ("67.16", "67.02", ["-0.001087"]),
                      "shared": ("6.942", "6.926", ["-0.001186", "-9.491e-05"]),
                      "matrix": ("595.3", "568.3", ["-0.001096", "-0.0009997"]), "optimum": "634.7"},
        "pedm800": {"one": ("53.11", "53.21", ["-0.002193"]),
                    "shared": ("34.30", "34.32", ["-0.002120", "-0.001414"]),
                    "matrix": ("126.5", "123.5", ["-0.002318", "-0.003519"]), "optimum": "126.2"},
    },
}

# README: the measured response matrices, rows beam, pilot; columns qf, qd.
MATRICES = {"hybrid696": ("30.53", "3.949", "-368.3", "425.0"), "pedm800": ("-35.49", "3.167", "6.766", "-49.06")}


def predicted(*parts):
    return json.load(open(os.path.join(out_dir(), *parts)))["spin"]["cw"]["predicted_spin_coherence_time"]


duration = summary("hybrid696", "one")["duration"]
table = TABLES.get(round(duration, 3))  # whole turns: a little over
require("the run is one the README tabulates (0.1 s or 1 s)", table is not None, f"{duration} s")
for ring, rows in (table or {}).items():
    sct = {}
    for case in ("one", "shared", "matrix"):
        s = summary(ring, case)
        tracked, pred = s["beams"]["cw"]["spin_coherence_time"], predicted(ring, case, "predicted.json")
        sct[case] = (tracked, pred)
        check(f"{ring} {case}: tracked SCT (s)", tracked, rows[case][0])
        check(f"{ring} {case}: SCT predicted at the window's mean knobs (s)", pred, rows[case][1])
        require(f"{ring} {case}: no particle lost", s["lost"] == 0)
        for (knob, value), readme in zip(window_mean(os.path.join(out_dir(), ring, case)), rows[case][2]):
            check(f"{ring} {case}: {knob} over the window (T/m^2)", value, readme)
    got = [float(v) for row in summary(ring, "matrix")["response_matrix"].split(";") for v in row.split()]
    for name, value, readme in zip(("beam qf", "beam qd", "pilot qf", "pilot qd"), got, MATRICES[ring]):
        check(f"{ring}: response of the {name} (rad/s per T/m^2)", value, readme)
    optimum = predicted(ring, "optimum.json")
    check(f"{ring}: SCT predicted at the optimiser's optimum (s)", optimum, rows["optimum"])
    one, shared, matrix = sct["one"][0], sct["shared"][0], sct["matrix"][0]
    # The claims, each against its independent estimate.
    require(f"{ring}: the tracked SCT of the two-signal loop is its knobs' predicted one to 5 %",
            abs(sct["matrix"][1] - matrix) < 0.05 * matrix, f"{sct['matrix'][1]:.4g} s against {matrix:.4g} s")
    require(f"{ring}: the two-signal loop reaches 85 % of the optimiser's SCT without knowing it",
            sct["matrix"][1] > 0.85 * optimum, f"{sct['matrix'][1]:.4g} s against {optimum:.4g} s")
    require(f"{ring}: two families on one signal do no better than one family (1.2 times at most)",
            shared < 1.2 * one, f"{shared:.4g} s against {one:.4g} s")
    gain = {"hybrid696": 7.0, "pedm800": 2.0}[ring]
    require(f"{ring}: two families on two signals outlast one family {gain:g} times or more",
            matrix > gain * one, f"{matrix:.4g} s against {one:.4g} s")
done()
