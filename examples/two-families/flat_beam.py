"""What a second family can do for the beam of this study with and without vertical
emittance, from the spin optics alone (no tracking): each particle's predicted averaged
in-plane rate is linear in the two families' strengths (to the prediction's accuracy),
so three settings give the beam's rates r(qf, qd) = r0 + a_f (qf - c) + a_d (qd - c).
The spread about the beam mean, which sets the SCT, is then a least-squares problem in
the two knobs: its matrix (the centred a_f, a_d over the particles) has two singular
values, the spread's response to the families' common and their differential direction.
Their ratio says whether two families are two knobs or one. Written: flat_beam.json
(per ring and beam: the singular values (rad/s per T/m^2, rms over the particles), the
linear model's two-family optimum and the spin optics' SCT there, the one-family
optimum along qf = qd and its SCT). python3 flat_beam.py OUT"""
import json
import os
import sys

import numpy as np

import sextant
from sextant import _sextant

HERE = os.path.dirname(os.path.abspath(__file__))
C, STEP = -0.001, 2e-4  # T/m^2: the settings the rates are taken at, (C, C), (C - STEP, C), (C, C - STEP)


def analyse(ring_name, flat):
    sets = {"ring.preset": ring_name, "beam.pilot.particles": 0}
    if flat:
        sets["beam.transverse.emittance_y"] = 0
    sc = sextant.scenario(os.path.join(HERE, "scenario.yaml"), sets)
    ring = _sextant.Ring.from_scenario(sc)
    beam = _sextant.Particles.from_scenario(sc, ring)

    def optics(qf, qd):
        ring.set_knob("sextupole.qf", qf)
        ring.set_knob("sextupole.qd", qd)
        d = ring.spin_optics(beam=beam, track_average=False)
        return np.asarray(d["predicted_rates"]), d["predicted_spin_coherence_time"]

    r0, _ = optics(C, C)
    a_f = (optics(C - STEP, C)[0] - r0) / -STEP
    a_d = (optics(C, C - STEP)[0] - r0) / -STEP
    centred = lambda v: v - v.mean()  # noqa: E731
    A = np.column_stack([centred(a_f), centred(a_d)])
    sv = np.linalg.svd(A, compute_uv=False) / np.sqrt(len(r0))  # rms over the particles
    dk = np.linalg.lstsq(A, -centred(r0), rcond=None)[0]
    two = (C + dk[0], C + dk[1])
    linear_rms = float(np.std(r0 + a_f * dk[0] + a_d * dk[1]))
    # One family: qf = qd = k (the ring's sextupole.strength).
    a1 = centred(a_f + a_d)
    k = C - float(np.dot(a1, centred(r0)) / np.dot(a1, a1))
    return {"singular_values": sv.tolist(), "ratio": float(sv[0] / sv[1]),
            "two_family_knobs": list(two), "two_family_linear_rms": linear_rms,
            "two_family_sct": optics(*two)[1], "one_family_k": k, "one_family_sct": optics(k, k)[1]}


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "runs/two-families"
    result = {ring: {beam: analyse(ring, beam == "flat") for beam in ("flat", "emittance")}
              for ring in ("hybrid696", "pedm800")}
    with open(os.path.join(out, "flat_beam.json.tmp"), "w") as f:
        json.dump(result, f, indent=1)
    os.replace(os.path.join(out, "flat_beam.json.tmp"), os.path.join(out, "flat_beam.json"))
    for ring, beams in result.items():
        for beam, r in beams.items():
            print(ring, beam, "singular values", r["singular_values"], "ratio %.4g" % r["ratio"],
                  "two-family knobs", r["two_family_knobs"], "SCT %.4g" % r["two_family_sct"],
                  "one family k %.6g SCT %.4g" % (r["one_family_k"], r["one_family_sct"]))
