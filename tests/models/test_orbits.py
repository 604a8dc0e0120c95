"""Tests of wetgas.models.orbits against direct integration (wetgas.models.integrate),
closed forms of the dry and square-well limits, and finite differences."""

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.models import orbits as O
from wetgas.models.bridge import extended, minimal, square_well
from wetgas.models.critical import b_crit, v_crit
from wetgas.models.forcelaw import willett_model
from wetgas.models.integrate import integrate_collision, integrate_impact

WATER = dict(surface_tension=0.072, contact_angle=0.3, volume=1e-12, diameter=1e-3)
MODELS = {
    "minimal-1.1": minimal(1.1), "minimal-1.5": minimal(1.5),
    "extended-1.1": extended(1.1), "extended-1.5": extended(1.5),
    "square-1.1": square_well(1.1), "square-1.5": square_well(1.5),
    "willett-1.1": willett_model(**WATER)[0],
    "willett-1.15": willett_model(**WATER, refined=True)[0],
}
ODE = dict(rtol=1e-12, atol=1e-13)
# the tabulated Willett force (4096 kinks) makes DOP853 slow: one pair per test by default,
# the second r_crit only in the slow run
ODE_CASES = [pytest.param(k, marks=pytest.mark.slow) if k == "willett-1.15" else k
             for k in MODELS]


def _count(name, n):
    return 1 if name.startswith("willett") else n


def _ode(name):
    """DOP853 tolerances: near-grazing Willett orbits (force peaked at contact) need 1e-13
    (at 1e-12 phi_arc is off by 2e-8 and converges to the quadrature as rtol shrinks)."""
    return dict(rtol=1e-13, atol=1e-14) if name.startswith("willett") else ODE


def _random_pairs(model, n, seed, bound):
    rng = np.random.default_rng(seed)
    w = 1.0 + 2.0 * rng.random(n)
    if bound:
        w = 0.3 + (v_crit(model, 1.0) - 0.3) * rng.random(n)
        lo = b_crit(model, w)
        return lo + (1.0 - lo) * rng.random(n) * 0.999, w
    return b_crit(model, w) * rng.random(n) * 0.999, w


@pytest.mark.parametrize("name", ODE_CASES)
def test_scattering_angle_matches_direct_integration(name):
    model = MODELS[name]
    b, w = _random_pairs(model, _count(name, 4), 11, bound=False)
    theta = O.scattering_angle(model, b, w)
    for bi, wi, th in zip(b, w, theta, strict=True):
        res = integrate_impact(model, bi, wi, 1.0, **_ode(name))
        assert res.outcome == "scattered"
        assert th == pytest.approx(res.theta, abs=1e-8)


@pytest.mark.parametrize("name", ODE_CASES)
def test_bound_orbit_matches_direct_integration(name):
    model = MODELS[name]
    b, w = _random_pairs(model, _count(name, 3), 12, bound=True)
    rmax, phi, tarc = O.bound_orbit(model, b, w)
    assert np.all(O.is_bound(model, b, w))
    for i in range(b.size):
        res = integrate_impact(model, b[i], w[i], 1.0, **_ode(name))
        assert res.outcome == "bound"
        assert rmax[i] == pytest.approx(res.r_max, abs=1e-8)
        assert phi[i] == pytest.approx(res.phi_arc, abs=1e-8)
        assert tarc[i] == pytest.approx(res.t_arc, abs=1e-8)


def test_near_critical_extended_matches_direct_integration():
    """Close to the critical line (log-divergent side) on both sides, to 1e-8.

    The orbit lingers at the unstable circular orbit and amplifies integration errors:
    the ODE needs rtol 1e-13 here (at 1e-11 / 1e-12 it is off by 2e-7 / 2e-8 and
    converges to the quadrature as rtol shrinks)."""
    ode = dict(rtol=1e-13, atol=1e-14)
    model = extended(1.5)
    b = 0.6
    wc = float(v_crit(model, b))
    res = integrate_impact(model, b, wc + 1e-6, 1.0, **ode)
    assert res.outcome == "scattered"
    assert O.scattering_angle(model, b, wc + 1e-6) == pytest.approx(res.theta, abs=1e-8)
    res = integrate_impact(model, b, wc - 1e-6, 1.0, **ode)
    rmax, phi, tarc = O.bound_orbit(model, b, wc - 1e-6)
    assert (rmax, phi, tarc) == pytest.approx((res.r_max, res.phi_arc, res.t_arc), abs=1e-8)


def test_dry_limit_closed_forms():
    b = np.linspace(0.0, 0.999, 12)
    for model in (minimal(1.5), extended(1.3), MODELS["willett-1.1"]):
        assert np.allclose(O.scattering_angle(model, b, np.inf), np.pi - 2 * np.arcsin(b),
                           rtol=0, atol=1e-12)
        assert np.allclose(O.dtheta_db(model, b, np.inf), -2 / np.sqrt(1 - b * b),
                           rtol=1e-11)
        assert np.all(O.dtheta_dw(model, b, np.inf) == 0.0)
        # the square well's free-flight bridge angle = any model's dry bridge angle
        assert np.allclose(O.bridge_angle(model, b, np.inf),
                           O.bridge_angle(square_well(model.r_crit), b, 10.0), atol=1e-12)
    assert O.scattering_angle(minimal(1.5), 1.0, np.inf) == pytest.approx(0.0, abs=1e-12)


def test_zero_range():
    model = minimal(1.0)
    assert O.bridge_angle(model, 0.3, 2.0) == 0.0
    eps = np.sqrt(1 - 1 / 4.0)
    res = integrate_impact(model, 0.3, 2.0, 1.0)
    assert O.scattering_angle(model, 0.3, 2.0) == pytest.approx(res.theta, abs=1e-12)
    assert O.scattering_angle(model, 0.3, 2.0) == pytest.approx(
        np.pi - np.arcsin(0.3) - np.arcsin(0.3 / eps), abs=1e-14)


@pytest.mark.parametrize("name", ["minimal-1.5", "extended-1.5", "extended-1.1",
                                  "square-1.5", "willett-1.1"])
def test_derivatives_match_finite_differences(name):
    model = MODELS[name]
    b, w = _random_pairs(model, 5, 13, bound=False)
    b = np.clip(b, 0.05, None)
    h = 1e-4
    f = lambda bb, ww: O.scattering_angle(model, bb, ww)
    fd_b = (-f(b + 2 * h, w) + 8 * f(b + h, w) - 8 * f(b - h, w) + f(b - 2 * h, w)) / (12 * h)
    fd_w = (-f(b, w + 2 * h) + 8 * f(b, w + h) - 8 * f(b, w - h) + f(b, w - 2 * h)) / (12 * h)
    # rounding of theta (~1e-13) / h limits the finite differences to ~1e-9
    assert np.allclose(O.dtheta_db(model, b, w), fd_b, rtol=1e-7, atol=1e-8)
    assert np.allclose(O.dtheta_dw(model, b, w), fd_w, rtol=1e-7, atol=1e-8)


def test_bound_scattered_nan_and_broadcasting():
    model = extended(1.5)
    b = np.array([[0.1], [0.99]])
    w = np.array([1.05, 1.5, np.inf])
    theta = O.scattering_angle(model, b, w)
    assert theta.shape == (2, 3)
    bound = O.is_bound(model, b, w)
    assert np.array_equal(np.isnan(theta), bound)
    assert np.array_equal(np.isnan(O.bound_orbit(model, b, w)[0]), ~bound)
    assert bound[1, 0] and not bound[0, 0] and not bound[1, 2]


def test_extended_log_divergence_and_minimal_finite():
    """Extended: t_arc, phi_arc = kappa ln(1/Delta) + O(1) with kappa = 1/lambda of the
    unstable circular orbit; Minimal: both converge as Delta -> 0."""
    model = extended(1.5)
    b = 0.6
    r_star, wc, kt, kphi = O.critical_divergence(model, b)
    assert 1.0 < r_star[0] < model.r_crit and kt[0] > 0
    deltas = np.array([1e-5, 1e-7, 1e-9])
    _, phi, tarc = O.bound_orbit(model, b, wc[0] - deltas)
    slope_t = np.diff(tarc) / np.diff(-np.log(deltas))
    slope_p = np.diff(phi) / np.diff(-np.log(deltas))
    assert np.allclose(slope_t, kt[0], rtol=1e-3)
    assert np.allclose(slope_p, kphi[0], rtol=1e-3)
    model = minimal(1.5)
    _, _, kt, _ = O.critical_divergence(model, b)
    assert kt[0] == 0.0
    wc = float(v_crit(model, b))
    _, phi, tarc = O.bound_orbit(model, b, wc - deltas)
    assert np.ptp(tarc) < 1e-3 and np.ptp(phi) < 1e-3


@pytest.mark.parametrize("name", ["minimal-1.5", "extended-1.5", "square-1.5"])
def test_theta_bound_matches_direct_integration(name):
    model = MODELS[name]
    b, w = 0.8, 0.5 * (1.0 + float(v_crit(model, 0.8)))
    _, _, tarc = O.bound_orbit(model, b, w)
    for frac in (0.0, 0.3, 0.7, 1.6):
        t3 = frac * tarc
        th_t = O.theta_bound(model, b, w, t3)
        th_v = O.theta_bound(model, b, w, t3, direction="velocity")
        r0 = np.array([-np.sqrt(1 - b * b), b])
        v0 = np.array([w, 0.0])
        res = integrate_collision(model, r0, v0, t_max=max(t3, 1e-9), max_contacts=10, **ODE)
        pos_angle = np.arctan2(res.r_final[1], res.r_final[0])
        vel_angle = np.arctan2(res.v_final[1], res.v_final[0])
        wrap = lambda x: (x + np.pi) % (2 * np.pi) - np.pi
        assert wrap(th_t - (pos_angle - np.pi / 2)) == pytest.approx(0.0, abs=1e-8)
        assert wrap(th_v - vel_angle) == pytest.approx(0.0, abs=1e-8)
    assert O.theta_bound(model, b, w, 0.0) == pytest.approx(np.pi / 2 - np.arcsin(b))
    # the paper's estimate (ThBoundApprox): mean rotation rate phi_arc / t_arc <= b w
    _, phi, tarc = O.bound_orbit(model, b, w)
    assert phi / tarc <= b * w


@pytest.mark.parametrize("call", [
    lambda: O.scattering_angle(minimal(1.5), 1.2, 2.0),
    lambda: O.scattering_angle(minimal(1.5), 0.2, -1.0),
    lambda: O.scattering_angle("minimal", 0.2, 2.0),
    lambda: O.dtheta_db(minimal(1.5), np.nan, 2.0),
    lambda: O.bound_orbit(minimal(1.5), 0.2, 0.0),
    lambda: O.theta_bound(minimal(1.5), 0.2, 0.5, -1.0),
    lambda: O.theta_bound(minimal(1.5), 0.2, 0.5, 1.0, direction="radial"),
    lambda: O.critical_divergence(square_well(1.5), 0.5),
])
def test_invalid_input(call):
    with pytest.raises(ParameterError):
        call()


@pytest.mark.parametrize("name", ["minimal-1.5", "extended-1.5", "extended-1.1",
                                  "square-1.5", "willett-1.1"])
def test_scattering_quantities_one_pass_and_fewer_nodes(name):
    """One pass gives what the single functions give; 16 nodes (kse FAST) still match the
    direct integration to 1e-8 away from the critical line (b < 0.999 b_crit)."""
    model = MODELS[name]
    b, w = _random_pairs(model, 40, 14, bound=False)
    sq = O.scattering_quantities(model, b, w)
    assert np.array_equal(sq.theta, O.scattering_angle(model, b, w))
    assert np.array_equal(sq.dtheta_db, O.dtheta_db(model, b, w))
    assert np.array_equal(sq.dtheta_dw, O.dtheta_dw(model, b, w))
    assert np.array_equal(sq.phi, O.bridge_angle(model, b, w))
    few = O.scattering_quantities(model, b, w, nodes=16)
    for a, c in zip(sq[:3], few[:3], strict=True):
        assert np.allclose(c, a, rtol=1e-8, atol=1e-8)
    res = integrate_impact(model, b[0], w[0], 1.0, **_ode(name))
    assert few.theta[0] == pytest.approx(res.theta, abs=1e-8)
    bb = np.array([0.3, 0.99])
    assert np.all(np.isnan(O.scattering_quantities(model, bb, 0.5).theta))  # bound: w < 1


@pytest.mark.parametrize("name", ["extended-1.1", "extended-1.5", "willett-1.1"])
def test_w_crit_kernel_equals_numeric_v_crit(name):
    # the kernel runs the maximisation of critical.v_crit point by point (numpy there).
    # Within 1e-3 of b = 1 the maximum of h_b = (1 - g)/(1 - b^2/r^2) sits next to the
    # contact, where both differences are tiny and h carries ~1e-12 relative rounding
    # noise: the two golden-section paths then stop on different noise maxima.
    model = MODELS[name]
    b = np.linspace(0.0, 0.999, 201)
    assert np.allclose(O._w_crit(model, b), v_crit(model, b, method="numeric"), rtol=1e-14,
                       atol=0)
    b = 1.0 - np.logspace(-14, -3, 12)
    assert np.allclose(O._w_crit(model, b), v_crit(model, b, method="numeric"), rtol=1e-11,
                       atol=0)
    assert np.array_equal(O._w_crit(minimal(1.5), b), v_crit(minimal(1.5), b))


@pytest.mark.parametrize("nodes", [3, 300, 16.0, True])
def test_scattering_quantities_invalid_nodes(nodes):
    with pytest.raises(ParameterError, match="nodes"):
        O.scattering_quantities(minimal(1.5), 0.2, 2.0, nodes=nodes)
