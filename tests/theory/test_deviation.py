"""M' against the Jacobian of the actual collision-cycle map (finite differences).

The closed-form M' (wetgas.theory.deviation) takes theta, theta_b, theta_w from the
quadratures of wetgas.models.orbits (or the exact dry geometry); the reference Jacobian
comes from central differences of the direct ODE integrator (wetgas.models.integrate) and,
for the block structure of the full M, from a separate lab-frame two-particle integration
written here.  Three independent computations must agree.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.stats import special_ortho_group

from wetgas.errors import ParameterError
from wetgas.models import bridge, orbits
from wetgas.models.integrate import impact_state, integrate_collision
from wetgas.theory.deviation import (
    det_deviation,
    det_deviation_bound,
    deviation_matrix,
    deviation_matrix_bound,
    deviation_matrix_numeric,
    paper_frame,
)

WET = [bridge.minimal(1.5), bridge.extended(1.5), bridge.minimal(1.2), bridge.extended(2.0)]
STATES = [(0.3, 2.0, 5.0), (0.7, 1.6, 20.0), (0.1, 3.0, 0.0), (0.85, 4.0, 2.0),
          (0.5, 1.25, 8.0)]


def _angles(model, b, w):
    if model is None:
        return math.pi - 2 * math.asin(b), -2 / math.sqrt(1 - b * b), 0.0
    return (float(orbits.scattering_angle(model, b, w)), float(orbits.dtheta_db(model, b, w)),
            float(orbits.dtheta_dw(model, b, w)))


def _scatters(model, b, w):
    return model is None or not bool(orbits.is_bound(model, b, w))


# -- the scattering cycle ----------------------------------------------------------------

@pytest.mark.parametrize("D", [2, 3, 4])
def test_dry_matrix_against_finite_differences(D):
    for b, w, x_i in STATES:
        th, thb, thw = _angles(None, b, w)
        M = deviation_matrix(th, thb, thw, b, np.inf, x_i, D)
        J = deviation_matrix_numeric(None, b, w, x_i, D, h=1e-6)
        np.testing.assert_allclose(J, M, rtol=0, atol=1e-8 * np.abs(M).max())
        # dry: the paper's Eq. (DetM_) is exact
        det = np.linalg.det(J)
        assert abs(det - det_deviation(th, thb, b, np.inf, x_i, D)) < 1e-8 * abs(det)
        assert abs(det - det_deviation(th, thb, b, np.inf, x_i, D, form="paper")) \
            < 1e-8 * abs(det)


@pytest.mark.parametrize("model", WET, ids=lambda m: f"{m.kind}-{m.r_crit}")
@pytest.mark.parametrize("D", [2, 3])
def test_wet_matrix_against_finite_differences(model, D):
    n = 0
    for b, w, x_i in STATES:
        if not _scatters(model, b, w * 0.99):
            continue
        th, thb, thw = _angles(model, b, w)
        M = deviation_matrix(th, thb, thw, b, w, x_i, D)
        J = deviation_matrix_numeric(model, b, w, x_i, D, h=1e-6)
        scale = np.abs(M).max()
        np.testing.assert_allclose(J, M, rtol=0, atol=1e-7 * scale)
        det_num = np.linalg.det(J)
        det_ex = float(det_deviation(th, thb, b, w, x_i, D))
        assert abs(det_num - det_ex) < 1e-7 * scale ** D
        # the matrix's own determinant and the closed form agree to round-off
        assert abs(np.linalg.det(M) - det_ex) < 1e-12 * scale ** D
        n += 1
    assert n >= 4


def test_h_squared_convergence():
    """The finite-difference error falls as h^2: the agreement is not a tolerance artefact."""
    model, (b, w, x_i) = bridge.extended(1.5), STATES[1]
    M = deviation_matrix(*_angles(model, b, w), b, w, x_i, 3)
    err = [np.abs(deviation_matrix_numeric(model, b, w, x_i, 3, h=h) - M).max()
           for h in (1e-4, 1e-5)]
    assert 70 < err[0] / err[1] < 130


@pytest.mark.parametrize("model", [bridge.minimal(1.5), bridge.extended(1.5)],
                         ids=lambda m: m.kind)
def test_paper_determinant_error(model):
    """Eq. (DetM_) replaces x_col theta_b by -2 and (x_col/b) sin - 1 + cos by 0.

    Its error is  det_paper - det_exact = -(2 + x_col theta_b)  in D = 2, independent of x_i,
    so the relative error falls like 1/x_i; it vanishes in the dry limit w -> inf.
    """
    b = 0.6
    x_col = math.sqrt(1 - b * b)
    gaps = []
    for w in [1.5, 3.0, 10.0, 100.0]:
        th, thb, _ = _angles(model, b, w)
        dets = [(float(det_deviation(th, thb, b, w, x_i, 2)),
                 float(det_deviation(th, thb, b, w, x_i, 2, form="paper")))
                for x_i in (10.0, 100.0)]
        for ex, pa in dets:
            assert abs((pa - ex) + (2 + x_col * thb)) < 1e-12 * abs(ex)
        rel = [abs(pa / ex - 1) for ex, pa in dets]
        assert rel[1] < 0.15 * rel[0]  # ~ 1/x_i
        gaps.append(abs(2 + x_col * thb))
        # the numerical Jacobian sides with the exact form, not with the paper's
        J = deviation_matrix_numeric(model, b, w, 10.0, 2, h=1e-6)
        assert abs(np.linalg.det(J) - dets[0][0]) < 1e-6 * abs(dets[0][0])
    assert gaps[0] > 0.05 and gaps[-1] < 0.02 * gaps[0]  # -> 0 in the dry limit


def test_spatial_deviation_is_the_theta_b_column():
    """d v_f / d b at fixed v (r_i moved along e_y) = u theta_b (-sin theta, cos theta)."""
    model, b, w, x_i, h = bridge.minimal(1.5), 0.45, 2.2, 3.0, 1e-6
    th, thb, _ = _angles(model, b, w)
    r0, v0 = impact_state(b, w, x_i, 3)
    ey = np.array([0.0, 1.0, 0.0])
    plus = integrate_collision(model, r0 + h * ey, v0, rtol=1e-13, atol=1e-14).v_final
    minus = integrate_collision(model, r0 - h * ey, v0, rtol=1e-13, atol=1e-14).v_final
    u = math.sqrt(w * w - 1)
    expect = u * thb * np.array([-math.sin(th), math.cos(th), 0.0])
    np.testing.assert_allclose((plus - minus) / (2 * h), expect, atol=1e-7)
    # and the velocity column d v_f / d v_y is (eps / u)(1/thb + X) times it
    M = deviation_matrix(th, thb, 0.0, b, w, x_i, 3)
    X = x_i + math.sqrt(1 - b * b)
    np.testing.assert_allclose(M[:, 1], expect * (1 + X * thb) / (w * thb), atol=1e-12)


# -- the full M in the lab frame (two particles, separate integrator) ----------------------

def _lab_cycle(model, x1, x2, u1, u2):
    """Lab-frame collision cycle of two unit masses; returns the final (u1, u2)."""
    D = x1.size
    r, v = x1 - x2, u1 - u2
    rv, vv = r @ v, v @ v
    t = (-rv - math.sqrt(rv * rv - vv * (r @ r - 1))) / vv
    x1, x2 = x1 + u1 * t, x2 + u2 * t
    n = (x1 - x2) / np.linalg.norm(x1 - x2)
    dvn = (u1 - u2) @ n
    u1, u2 = u1 - dvn * n, u2 + dvn * n  # equal masses exchange the normal components
    if model is None:
        return u1, u2
    rc = model.r_crit

    def rhs(t, y):
        d = y[:D] - y[D:2 * D]
        rr = np.linalg.norm(d)
        a = 0.25 * float(model.force_reduced(min(rr, rc))) * d / rr  # m x1'' = -E f r_hat
        return np.concatenate([y[2 * D:3 * D], y[3 * D:], -a, a])

    def rupture(t, y):
        d = y[:D] - y[D:2 * D]
        return d @ d - rc * rc

    rupture.terminal, rupture.direction = True, 1
    sol = solve_ivp(rhs, (0, 1e4), np.concatenate([x1, x2, u1, u2]), method="DOP853",
                    rtol=1e-13, atol=1e-14, events=rupture)
    assert sol.status == 1  # scattering states only
    y = sol.y_events[0][0]
    return y[2 * D:3 * D], y[3 * D:]


@pytest.mark.parametrize("model", [None, bridge.minimal(1.5), bridge.extended(1.5)],
                         ids=lambda m: "dry" if m is None else m.kind)
@pytest.mark.parametrize("D", [2, 3])
def test_full_matrix_block_structure(model, D):
    rng = np.random.default_rng(5 + D)
    b, w, x_i = 0.55, 1.8, 4.0
    Q = special_ortho_group.rvs(D, random_state=rng)
    r0, v0 = impact_state(b, w, x_i, D)
    r0, v0 = Q @ r0, Q @ v0
    R, V = rng.normal(size=D), rng.normal(size=D)
    x1, x2, u1, u2 = R + r0 / 2, R - r0 / 2, V + v0 / 2, V - v0 / 2
    base = np.concatenate([u1, u2])

    def jac(h):
        J = np.empty((2 * D, 2 * D))
        for k in range(2 * D):
            d = np.zeros(2 * D)
            d[k] = h
            p = np.concatenate(_lab_cycle(model, x1, x2, *np.split(base + d, 2)))
            m = np.concatenate(_lab_cycle(model, x1, x2, *np.split(base - d, 2)))
            J[:, k] = (p - m) / (2 * h)
        return J

    # Richardson-extrapolated central differences: O(h^4) truncation with a step large
    # enough that the adaptive lab-frame integration noise (~1e-13 |x| / h) stays small
    J = (4 * jac(1e-4) - jac(2e-4)) / 3
    I = np.eye(D)
    T = np.block([[I / 2, I / 2], [I, -I]])  # (u1, u2) -> (V, v)
    M = T @ J @ np.linalg.inv(T)
    tol = 2e-7 * np.abs(M).max()
    np.testing.assert_allclose(M[:D, :D], I, atol=tol)  # momentum conservation
    np.testing.assert_allclose(M[:D, D:], 0, atol=tol)
    np.testing.assert_allclose(M[D:, :D], 0, atol=tol)  # relative motion ignores V
    th, thb, thw = _angles(model, b, w)
    Mp = deviation_matrix(th, thb, thw, b, np.inf if model is None else w, x_i, D)
    F, bF, XF = paper_frame(r0, v0)
    assert abs(bF - b) < 1e-12 and abs(XF - x_i - math.sqrt(1 - b * b)) < 1e-12
    np.testing.assert_allclose(F.T @ M[D:, D:] @ F, Mp, atol=tol)
    det = float(det_deviation(th, thb, b, np.inf if model is None else w, x_i, D))
    assert abs(np.linalg.det(J) - det) < 1e-6 * abs(det)


# -- bound pairs ---------------------------------------------------------------------------

def _bound_angles(model, b, w, n, h=1e-5):
    """theta after contact n = pi - 2 arcsin b - (n - 1) phi_arc(b, w) and its derivatives
    (phi_arc by the quadrature of wetgas.models.orbits, derivatives by central differences
    of that smooth quadrature)."""
    th = lambda bb, ww: math.pi - 2 * math.asin(bb) - (n - 1) * float(
        orbits.bound_orbit(model, bb, ww)[1])
    return (th(b, w), (th(b + h, w) - th(b - h, w)) / (2 * h),
            (th(b, w + h) - th(b, w - h)) / (2 * h))


@pytest.mark.parametrize("model", [bridge.minimal(1.5), bridge.extended(1.5),
                                   bridge.square_well(1.5)], ids=lambda m: m.kind)
@pytest.mark.parametrize("D", [2, 3])
def test_bound_matrix_against_finite_differences(model, D):
    for b, w, x_i, n in [(0.6, 1.0, 3.0, 2), (0.3, 0.7, 10.0, 3)]:
        assert bool(orbits.is_bound(model, b, w))
        th, thb, thw = _bound_angles(model, b, w, n)
        res = integrate_collision(model, *impact_state(b, w, x_i, D), max_contacts=n)
        assert abs(res.contact_theta[n - 1] - th) < 1e-9
        M = deviation_matrix_bound(th, thb, thw, b, w, x_i, D)
        J = deviation_matrix_numeric(model, b, w, x_i, D, h=1e-6, contact=n)
        scale = np.abs(M).max()
        np.testing.assert_allclose(J, M, rtol=0, atol=3e-7 * scale)
        assert abs(np.linalg.det(J) - float(det_deviation_bound(th, thb, b, x_i, D))) \
            < 1e-6 * scale ** D


# -- forms and validation --------------------------------------------------------------------

def test_forms_and_broadcasting():
    b = np.array([0.2, 0.5, 0.8])
    th, thb = np.pi - 2 * np.arcsin(b), -2 / np.sqrt(1 - b * b)
    x_i = 50.0
    ex = det_deviation(th, thb, b, np.inf, x_i, 3)
    np.testing.assert_allclose(det_deviation(th, thb, b, np.inf, x_i, 3, form="paper"), ex,
                               rtol=1e-12)
    lead = det_deviation(th, thb, b, np.inf, x_i, 3, form="leading")
    assert np.all(np.abs(lead / ex - 1) < 0.1)  # Eq. (DetM) drops O(sigma / x_i)
    M = deviation_matrix(th, thb, 0.0, b, np.inf, x_i, 3)
    assert M.shape == (3, 3, 3)
    np.testing.assert_allclose(np.linalg.det(M), ex, rtol=1e-12)
    Mb = deviation_matrix_bound(th[:, None], thb[:, None], 0.1, b[:, None], 0.8, [1.0, 2.0], 2)
    assert Mb.shape == (3, 2, 2, 2)


def test_validation():
    with pytest.raises(ParameterError, match="w"):
        deviation_matrix(1.0, -2.0, 0.0, 0.5, 0.9, 1.0, 2)  # w <= 1 cannot scatter
    with pytest.raises(ParameterError, match="b"):
        deviation_matrix(1.0, -2.0, 0.0, 0.0, 2.0, 1.0, 3)
    with pytest.raises(ParameterError, match="b"):
        det_deviation(1.0, -2.0, 1.5, 2.0, 1.0, 2)
    with pytest.raises(ParameterError, match="x_i"):
        det_deviation(1.0, -2.0, 0.5, 2.0, -1.0, 2)
    with pytest.raises(ParameterError, match="dim"):
        det_deviation(1.0, -2.0, 0.5, 2.0, 1.0, 1)
    with pytest.raises(ParameterError, match="form"):
        det_deviation(1.0, -2.0, 0.5, 2.0, 1.0, 2, form="approx")
    with pytest.raises(ParameterError, match="theta_b"):
        det_deviation(1.0, np.nan, 0.5, 2.0, 1.0, 2)
    with pytest.raises(ParameterError, match="contact"):
        deviation_matrix_numeric(bridge.minimal(1.5), 0.5, 0.8, 1.0, contact=0)
    with pytest.raises(ParameterError, match="scattering"):
        deviation_matrix_numeric(bridge.minimal(1.5), 0.5, 0.8, 1.0)
    with pytest.raises(ParameterError, match="v_i"):
        paper_frame([1.0, 2.0], [0.0, 0.0])
