"""The README's numbers of examples/two-families from the outputs run.sh wrote (its first
table from ctest's 0.1 s, its second from the whole second), and its claims: two
families on two signals outlast one family, the spin optics' SCT at the loop's knobs is
the tracked one, the loop, which knows no optimum, comes within a few per cent of the
optimiser's, and the matrix the lock-in measures in the fill is the test runs' and gives
the same loop; on a beam without vertical emittance, that the two families are nearly one
knob, that one family then does well, and that the two-family optimum flat_beam.py
predicts is what tracking gives. python3 check.py OUT"""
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
                      "matrix": ("631.6", "628.0", ["-0.001094", "-0.0009916"]),
                    "lockin": ("549.7", "583.2", ["-0.001102", "-0.001005"]), "optimum": "634.7"},
        "pedm800": {"one": ("56.20", "55.90", ["-0.002087"]),
                    "shared": ("34.40", "34.45", ["-0.002113", "-0.001409"]),
                    "matrix": ("128.0", "123.9", ["-0.002318", "-0.003512"]),
                    "lockin": ("127.0", "123.5", ["-0.002318", "-0.003520"]), "optimum": "126.2"},
    },
    1.0: {
        "hybrid696": {"one": ("67.16", "67.02", ["-0.001087"]),
                      "shared": ("6.942", "6.926", ["-0.001186", "-9.491e-05"]),
                      "matrix": ("595.3", "568.3", ["-0.001096", "-0.0009997"]),
                      "lockin": ("593.6", "579.1", ["-0.001096", "-0.0009994"]), "optimum": "634.7"},
        "pedm800": {"one": ("53.11", "53.21", ["-0.002193"]),
                    "shared": ("34.30", "34.32", ["-0.002120", "-0.001414"]),
                    "matrix": ("126.5", "123.5", ["-0.002318", "-0.003519"]),
                    "lockin": ("126.6", "123.6", ["-0.002319", "-0.003519"]), "optimum": "126.2"},
    },
}

# README: the measured response matrices, rows beam, pilot; columns qf, qd: by the test
# runs, and by the lock-in with each response's standard error.
MATRICES = {"hybrid696": ("30.53", "3.949", "-368.3", "425.0"), "pedm800": ("-35.49", "3.167", "6.766", "-49.06")}
LOCK_IN = {"hybrid696": (("30.50", "0.02944"), ("3.262", "0.1139"), ("-360.8", "0.4945"), ("414.4", "0.3302")),
           "pedm800": (("-36.57", "0.5362"), ("2.620", "1.564"), ("3.234", "2.326"), ("-47.70", "3.937"))}


# README, "A beam without vertical emittance": flat_beam.py's table (singular values,
# their ratio, the two-family optimum and its predicted SCT, the one-family optimum and
# its predicted SCT), and the tracked flat-beam runs per duration: (tracked, predicted)
# and the knobs' window mean for the one-family loop; (tracked, predicted) at the
# two-family optimum.
FLAT = {
    ("hybrid696", "flat"): (("193.3", "0.03448"), "5606", ("0.03068", "0.03721"), "1.818e+04", "-0.001587", "574.6"),
    ("hybrid696", "emittance"): (("213.8", "14.27"), "14.98", ("-0.001104", "-0.001003"), "634.8", "-0.001400", "77.70"),
    ("pedm800", "flat"): (("42.67", "0.05972"), "714.5", ("0.04679", "0.1155"), "878.4", "-0.001469", "132.4"),
    ("pedm800", "emittance"): (("36.29", "7.479"), "4.853", ("-0.002296", "-0.003385"), "126.2", "-0.001759", "60.19"),
}
FLAT_RUNS = {
    0.1: {"hybrid696": (("574.6", "544.2", ["-0.001563"]), ("1.670e+04", "1.818e+04")),
          "pedm800": (("128.1", "126.4", ["-0.001368"]), ("878.2", "878.4"))},
    1.0: {"hybrid696": (("575.9", "571.6", ["-0.001579"]), ("1.655e+04", "1.818e+04")),
          "pedm800": (("135.4", "132.2", ["-0.001485"]), ("879.1", "878.4"))},
}


def predicted(*parts):
    return json.load(open(os.path.join(out_dir(), *parts)))["spin"]["cw"]["predicted_spin_coherence_time"]


duration = summary("hybrid696", "one")["duration"]
table = TABLES.get(round(duration, 3))  # whole turns: a little over
require("the run is one the README tabulates (0.1 s or 1 s)", table is not None, f"{duration} s")
for ring, rows in (table or {}).items():
    sct = {}
    for case in ("one", "shared", "matrix", "lockin"):
        s = summary(ring, case)
        tracked, pred = s["beams"]["cw"]["spin_coherence_time"], predicted(ring, case, "predicted.json")
        sct[case] = (tracked, pred)
        check(f"{ring} {case}: tracked SCT (s)", tracked, rows[case][0])
        check(f"{ring} {case}: SCT predicted at the window's mean knobs (s)", pred, rows[case][1])
        require(f"{ring} {case}: no particle lost", s["lost"] == 0)
        for (knob, value), readme in zip(window_mean(os.path.join(out_dir(), ring, case)), rows[case][2]):
            check(f"{ring} {case}: {knob} over the window (T/m^2)", value, readme)
    def matrix(case, key="response_matrix"):
        return [float(v) for row in summary(ring, case)[key].split(";") for v in row.split()]

    names = ("beam qf", "beam qd", "pilot qf", "pilot qd")
    got, lock, lock_error = matrix("matrix"), matrix("lockin"), matrix("lockin", "response_matrix_error")
    for name, value, readme in zip(names, got, MATRICES[ring]):
        check(f"{ring}: response of the {name} (rad/s per T/m^2)", value, readme)
    for name, value, error, readme in zip(names, lock, lock_error, LOCK_IN[ring]):
        check(f"{ring}: lock-in response of the {name} (rad/s per T/m^2)", value, readme[0])
        check(f"{ring}: its standard error (rad/s per T/m^2)", error, readme[1])
    worst_share = 0.0
    for row in (0, 2):
        largest = max(abs(got[row]), abs(got[row + 1]))
        worst = max(abs(lock[row] - got[row]), abs(lock[row + 1] - got[row + 1]))
        worst_share = max(worst_share, worst / largest)
        require(f"{ring}: the lock-in's {names[row][:5]} responses are the test runs' to 10 % of the largest",
                worst < 0.1 * largest, f"{worst:.3g} against {largest:.3g}")
        require(f"{ring}: the lock-in's stated errors of that row are under 10 % of it (no warning)",
                max(lock_error[row], lock_error[row + 1]) < 0.1 * largest)
    check(f"{ring}: the lock-in's largest difference from the test runs, per row's largest (%)", 100 * worst_share,
          {"hybrid696": "2.5", "pedm800": "7.2"}[ring])
    if duration > 0.5:  # after 0.1 s the lock-in loop, closed at 28 ms, still settles
        k_lock = [v for _, v in window_mean(os.path.join(out_dir(), ring, "lockin"))]
        k_test = [v for _, v in window_mean(os.path.join(out_dir(), ring, "matrix"))]
        check(f"{ring}: the lock-in and test-run loops' window-mean knobs, largest difference (T/m^2)",
              max(abs(a - b) for a, b in zip(k_lock, k_test)), {"hybrid696": "4e-7", "pedm800": "8e-7"}[ring])
        require(f"{ring}: the lock-in loop's SCT is the test-run loop's to 5 % (the loops' fixed point is where "
                "both signals are zero, whatever R)", abs(sct["lockin"][0] - sct["matrix"][0]) < 0.05 * sct["matrix"][0],
                f"{sct['lockin'][0]:.4g} s against {sct['matrix'][0]:.4g} s")
        require(f"{ring} lockin: the tracked SCT is its knobs' predicted one to 5 %",
                abs(sct["lockin"][1] - sct["lockin"][0]) < 0.05 * sct["lockin"][0])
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
# A flat beam: flat_beam.py's analysis, and the tracked runs that test it.
flat = json.load(open(os.path.join(out_dir(), "flat_beam.json")))
for (ring, beam), (sv, ratio, two, two_sct, k1, one_sct) in FLAT.items():
    r = flat[ring][beam]
    for i, v in enumerate(sv):
        check(f"{ring} {beam} beam: singular value {i + 1} of the spread's response (rad/s per T/m^2)",
              r["singular_values"][i], v)
    check(f"{ring} {beam} beam: their ratio", r["ratio"], ratio)
    for name, value, readme in zip(("qf", "qd"), r["two_family_knobs"], two):
        check(f"{ring} {beam} beam: the linear two-family optimum's {name} (T/m^2)", value, readme)
    check(f"{ring} {beam} beam: SCT predicted there (s)", r["two_family_sct"], two_sct)
    check(f"{ring} {beam} beam: the one-family optimum (T/m^2)", r["one_family_k"], k1)
    check(f"{ring} {beam} beam: SCT predicted there (s)", r["one_family_sct"], one_sct)
for ring in ("hybrid696", "pedm800"):
    f, e = flat[ring]["flat"], flat[ring]["emittance"]
    require(f"{ring}: without vertical emittance the families are nearly one knob (singular values 100 times "
            "apart or more), with it two (20 times at most)", f["ratio"] > 100 and e["ratio"] < 20,
            f"{f['ratio']:.4g} and {e['ratio']:.4g}")
    # The optimiser's optimum (sextant optimize, a local search) is the quadratic's one minimum.
    require(f"{ring}: the linear model's two-family optimum of the beam with emittance gives the optimiser's SCT "
            "to 0.1 %", abs(e["two_family_sct"] - predicted(ring, "optimum.json")) < 1e-3 * e["two_family_sct"],
            f"{e['two_family_sct']:.5g} s against {predicted(ring, 'optimum.json'):.5g} s")
runs = FLAT_RUNS.get(round(duration, 3), {})
for ring, ((one_t, one_p, one_k), (two_t, two_p)) in runs.items():
    s1, s2 = summary(ring, "one_flat"), summary(ring, "two_flat")
    one = s1["beams"]["cw"]["spin_coherence_time"]
    two = s2["beams"]["cw"]["spin_coherence_time"]
    check(f"{ring} flat beam, one family: tracked SCT (s)", one, one_t)
    check(f"{ring} flat beam, one family: SCT predicted at the window's mean knob (s)",
          predicted(ring, "one_flat", "predicted.json"), one_p)
    for (knob, value), readme in zip(window_mean(os.path.join(out_dir(), ring, "one_flat")), one_k):
        check(f"{ring} flat beam, one family: {knob} over the window (T/m^2)", value, readme)
    check(f"{ring} flat beam, two families at the linear optimum: tracked SCT (s)", two, two_t)
    check(f"{ring} flat beam, two families at the linear optimum: predicted SCT (s)",
          flat[ring]["flat"]["two_family_sct"], two_p)
    require(f"{ring} flat beam: no particle lost", s1["lost"] == 0 and s2["lost"] == 0)
    require(f"{ring} flat beam: the one-family loop's tracked SCT is its knob's predicted one to 10 %",
            abs(predicted(ring, "one_flat", "predicted.json") - one) < 0.1 * one)
    require(f"{ring} flat beam: at the two-family optimum tracking gives the spin optics' SCT to 10 %",
            abs(flat[ring]["flat"]["two_family_sct"] - two) < 0.1 * two)
    require(f"{ring} flat beam: the one-family loop outlasts its beam-with-emittance run 2 times or more",
            one > 2 * summary(ring, "one")["beams"]["cw"]["spin_coherence_time"])
    require(f"{ring} flat beam: two families at their optimum outlast the one-family loop 5 times or more",
            two > 5 * one, f"{two:.4g} s against {one:.4g} s")
done()
