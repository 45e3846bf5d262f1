"""The Xsuite-shaped parts of the Python API: Twiss row and column selection and its
plot (xtrack's Table: tw.rows[...], tw.cols[...], tw.plot()), and build_particles with
num_particles, zeta and normalised coordinates from normalised emittances (xtrack's
line.build_particles(x_norm=, px_norm=, nemitt_x=, ...)). Run by ctest (the python test)."""
import numpy as np
import pytest

import sextant


@pytest.fixture(scope="module")
def ring():
    return sextant.Ring.preset("hybrid696")


@pytest.fixture(scope="module")
def tw(ring):
    return ring.twiss()


def test_rows_by_name_pattern_index_and_slice(tw):
    q = tw.rows["QF0:.*"]
    assert list(q.name) == [n for n in tw.name if n.startswith("QF0:")] and len(q) >= 2
    assert np.array_equal(q.betx, tw.betx[[i for i, n in enumerate(tw.name) if n.startswith("QF0:")]])
    assert q.qx == tw.qx and q.circumference == tw.circumference  # the scalars stay
    assert tw.rows["DEF0"].s[0] == tw["s", "DEF0"]  # an exact name
    assert list(tw.rows[["QF0:1", "DEF0"]].name) == ["DEF0", "QF0:1"]  # in the ring's order
    assert np.array_equal(tw.rows[2:5].s, tw.s[2:5]) and len(tw.rows[3]) == 1
    with pytest.raises(KeyError, match="no row name matches 'NOPE'"):
        tw.rows["NOPE"]
    with pytest.raises(ValueError, match="selection"):
        q.to_tfs()
    assert q.to_pandas().shape[0] == len(q)


def test_cols_keep_name_and_the_columns_asked_for(tw):
    c = tw.cols["betx bety"]
    assert set(c.to_pandas().columns) == {"name", "betx", "bety"}
    assert np.array_equal(c.betx, tw.betx) and not hasattr(c, "dx")
    assert set(tw.cols[["s", "dx"]].to_pandas().columns) == {"name", "s", "dx"}
    with pytest.raises(KeyError, match="no column 'betz'"):
        tw.cols["betx,betz"]
    both = tw.rows["QD.*"].cols["betx"]
    assert len(both) == sum(n.startswith("QD") for n in tw.name) and set(both.to_pandas().columns) == {"name", "betx"}


def test_plot_draws_the_columns_against_s(tw):
    import matplotlib
    matplotlib.use("Agg")
    ax = tw.plot()
    assert [ln.get_label() for ln in ax.get_lines()] == ["betx", "bety"]
    assert [ln.get_label() for ln in ax.right.get_lines()] == ["dx"]
    assert np.array_equal(ax.get_lines()[0].get_xdata(), tw.s)
    assert tw.plot("dx", "").right is None
    with pytest.raises(KeyError, match="no column 'bogus'"):
        tw.plot("bogus")


def test_build_particles_num_particles_and_zeta(ring):
    p = ring.build_particles(num_particles=5, delta=1e-4, zeta=[0.0, 0.1, 0.2, 0.3, 0.4])
    assert len(p) == 5
    np.testing.assert_allclose(p.tau, np.array([0.0, 0.1, 0.2, 0.3, 0.4]) / ring.beta0, rtol=1e-15)
    with pytest.raises(sextant.InputError, match="3 values for num_particles = 5"):
        ring.build_particles(num_particles=5, x=[0.0, 1e-3, 2e-3])
    with pytest.raises(sextant.InputError, match="tau or zeta"):
        ring.build_particles(tau=0.1, zeta=0.1)


def test_normalised_coordinates_give_the_emittance_and_the_action(ring, tw):
    """x_norm = 1, px_norm = 0 has the linear action eps / 2 about the closed orbit at its
    delta (Courant-Snyder at s = 0, dispersion removed); Gaussian normalised coordinates of
    unit variance (20000 particles) give a beam whose rms emittance from the covariance is
    eps within its sampling error (3 sigma: 3 / sqrt(N) for the emittance, 3 sqrt(2 / N)
    for a variance)."""
    nemitt = 1e-6
    eps = nemitt / (ring.beta0 * ring.gamma0)
    one = ring.build_particles(x_norm=[1.0, 0.0], px_norm=[0.0, 1.0], y_norm=0.5, nemitt_x=nemitt, nemitt_y=nemitt,
                               delta=1e-4)
    b, a = tw.betx[0], tw.alfx[0]
    xb = np.asarray(one.x) - tw.x[0] - tw.dx[0] * 1e-4
    pb = np.asarray(one.px) - tw.px[0] - tw.dpx[0] * 1e-4
    j = 0.5 * ((1 + a * a) / b * xb ** 2 + 2 * a * xb * pb + b * pb ** 2)
    np.testing.assert_allclose(j, [eps / 2, eps / 2], rtol=1e-12)
    yb = np.asarray(one.y) - tw.y[0] - tw.dy[0] * 1e-4
    jy = 0.5 * ((1 + tw.alfy[0] ** 2) / tw.bety[0] * yb ** 2 + 2 * tw.alfy[0] * yb * one.py + tw.bety[0] * np.asarray(one.py) ** 2)
    np.testing.assert_allclose(jy, [eps / 8, eps / 8], rtol=1e-12)
    rng = np.random.default_rng(1)
    n = 20000
    g = ring.build_particles(num_particles=n, x_norm=rng.standard_normal(n), px_norm=rng.standard_normal(n),
                             nemitt_x=nemitt)
    c = np.cov(np.asarray(g.x), np.asarray(g.px))
    assert np.sqrt(np.linalg.det(c)) == pytest.approx(eps, rel=3 / np.sqrt(n))
    assert c[0, 0] == pytest.approx(eps * b, rel=3 * np.sqrt(2 / n))
    with pytest.raises(sextant.InputError, match="nemitt_x"):
        ring.build_particles(x_norm=1.0)
    with pytest.raises(sextant.InputError, match="not both"):
        ring.build_particles(x=1e-3, x_norm=1.0, nemitt_x=1e-6)
