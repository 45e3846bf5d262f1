"""The vertical spin rate of a beam with an EDM: the default slope of s_y is b <s_s>, the
coupled fit's b times each particle's mean longitudinal spin over the window (the
off-momentum spins swing in the plane with the synchrotron oscillation), and b is the
ring-average estimate of docs/theory.md ("The vertical spin rate"): -1.15019e-9 rad/s
for d = 1e-29 e cm."""
import numpy as np
import pytest

import sextant

ANALYTIC = -1.150187e-9  # rad/s, docs/theory.md: -f eta E0 c/(2 m c^2/e), f = 0.4724
SET = {"species.edm": 1e-29, "beam.particles": 12, "tracking.duration": 5e-3, "beam.direction": "cw"}


def test_slope_is_b_times_the_mean_longitudinal_spin():
    slope = sextant.run(set=SET, with_progress=False)
    coupled = sextant.run(set={**SET, "tracking.vertical_rate_fit": "coupled"}, with_progress=False)
    assert not coupled.warnings or not any("vertical_rate_fit" in w for w in coupled.warnings)
    ss = slope.record("ss")
    t = np.asarray(slope.record_turns) / slope.revolution_frequency
    mean_ss = ss[t >= slope.fit_start_time].mean(axis=0)
    w = slope.particles["vertical_spin_rate"]
    b = coupled.particles["vertical_spin_rate"]
    assert np.all(mean_ss < 1.0) and mean_ss.min() < 1 - 1e-5  # the spins do swing
    np.testing.assert_allclose(w / b, mean_ss, rtol=0, atol=5e-6)
    np.testing.assert_allclose(b, ANALYTIC, rtol=1e-6)
    # The beam's slope is below the estimate by the beam-mean 1 - <s_s>.
    assert slope.beams["cw"]["vertical_spin_rate_mean"] == pytest.approx(ANALYTIC * np.mean(mean_ss), rel=5e-6)
    # The slope's error is reported, finite and non-negative; the coupled fit's is not.
    assert np.all(np.isfinite(slope.particles["vertical_spin_rate_error"]))
    assert np.all(slope.particles["vertical_spin_rate_error"] >= 0)
    assert np.all(np.isnan(coupled.particles["vertical_spin_rate_error"]))
