"""Tests of the direct two-body integrator by independent physics (no closed forms reused).

Invariants (energy, angular momentum, planarity), exact hard-sphere geometry, the energy
balance of the rupture, the bound/scattered boundary of wetgas.models.critical (a separate
derivation: maximum of the effective potential), and quadratures of the orbit equation.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.stats import special_ortho_group

from wetgas.errors import ParameterError
from wetgas.models import bridge
from wetgas.models.critical import v_crit
from wetgas.models.integrate import impact_state, integrate_collision, integrate_impact

CONTINUOUS = [bridge.minimal(1.5), bridge.extended(1.5), bridge.minimal(1.1),
              bridge.extended(2.0)]
ALL_WET = CONTINUOUS + [bridge.square_well(1.5), bridge.square_well(1.1)]


def _rotated(b, w, x_i, D, seed):
    """The paper-frame initial state, rotated by a random orthogonal matrix."""
    r0, v0 = impact_state(b, w, x_i, D)
    Q = special_ortho_group.rvs(D, random_state=seed)
    return Q @ r0, Q @ v0, Q


# -- invariants --------------------------------------------------------------------------

@pytest.mark.parametrize("model", CONTINUOUS, ids=lambda m: f"{m.kind}-{m.r_crit}")
@pytest.mark.parametrize("b,w", [(0.3, 2.0), (0.9, 1.2), (0.5, 0.8), (0.0, 0.7)])
def test_energy_conserved_along_bridge(model, b, w):
    res = integrate_impact(model, b, w, 1.5, record=True)
    tr = res.trajectory
    r = np.linalg.norm(tr.r, axis=1)
    kinetic = np.einsum("ij,ij->i", tr.v, tr.v)
    potential = np.where(tr.bridged, -model.depth(r), np.where(tr.t <= res.t_contact, -1.0, 0.0))
    energy = kinetic + potential
    assert tr.bridged.sum() >= 4
    np.testing.assert_allclose(energy, w * w - 1.0, rtol=0, atol=2e-10)
    # the bridge keeps 1 <= r <= r_crit (hard core, rupture)
    assert np.all(r[tr.bridged] >= 1.0 - 1e-12)
    assert np.all(r[tr.bridged] <= model.r_crit + 1e-12)


@pytest.mark.parametrize("D", [2, 3, 4])
@pytest.mark.parametrize("model", [CONTINUOUS[0], CONTINUOUS[1], ALL_WET[4]],
                         ids=lambda m: m.kind)
@pytest.mark.parametrize("b,w", [(0.4, 1.7), (0.85, 1.1)])
def test_angular_momentum_and_plane(D, model, b, w):
    r0, v0, Q = _rotated(b, w, 2.0, D, seed=7 + D)
    res = integrate_collision(model, r0, v0, record=True)
    tr = res.trajectory
    L0 = np.outer(r0, v0) - np.outer(v0, r0)  # the angular-momentum bivector r ^ v
    L = np.einsum("ni,nj->nij", tr.r, tr.v) - np.einsum("ni,nj->nij", tr.v, tr.r)
    np.testing.assert_allclose(L, np.broadcast_to(L0, L.shape), rtol=0, atol=1e-10)
    assert abs(np.sqrt(0.5 * np.sum(L0 * L0)) - b * w) < 1e-12
    # the motion stays in the plane spanned by r0 and v0
    basis = np.linalg.qr(np.column_stack([v0, r0]))[0]
    out_r = tr.r - (tr.r @ basis) @ basis.T
    out_v = tr.v - (tr.v @ basis) @ basis.T
    assert np.abs(out_r).max() < 1e-11 and np.abs(out_v).max() < 1e-11
    # and the rotated run agrees with the paper-frame run
    ref = integrate_impact(model, b, w, 2.0, D=D)
    assert ref.outcome == res.outcome
    np.testing.assert_allclose(Q.T @ res.v_final, ref.v_final, atol=1e-9)
    assert abs(res.theta - ref.theta) < 1e-9


# -- dry hard spheres --------------------------------------------------------------------

@pytest.mark.parametrize("D", [2, 3, 5])
def test_dry_deflection_exact(D):
    rng = np.random.default_rng(11)
    for b in [0.0, 1e-6, 0.2, 0.5, 0.8, 0.999]:
        w = rng.uniform(0.1, 5.0)
        r0, v0, Q = _rotated(b, w, rng.uniform(0.0, 10.0), D, seed=int(rng.integers(1000)))
        res = integrate_collision(None, r0, v0)
        assert res.outcome == "scattered" and res.n_contacts == 1
        theta = math.pi - 2.0 * math.asin(b)
        assert abs(res.theta - theta) < 1e-12
        vf = Q.T @ res.v_final
        expect = np.zeros(D)
        expect[:2] = w * math.cos(theta), w * math.sin(theta)
        np.testing.assert_allclose(vf, expect, rtol=0, atol=1e-12 * w)


def test_dry_contact_time_and_miss():
    res = integrate_impact(None, 0.6, 2.0, 3.0)
    assert abs(res.t_contact - 1.5) < 1e-14 and res.t_rupture == res.t_contact
    r0, v0 = np.array([-5.0, 1.2]), np.array([1.0, 0.0])  # b > 1
    miss = integrate_collision(bridge.minimal(1.5), r0, v0)
    assert miss.outcome == "missed" and miss.n_contacts == 0 and miss.t_contact == math.inf
    np.testing.assert_array_equal(miss.v_final, v0)
    away = integrate_collision(None, np.array([-2.0, 0.1]), np.array([-1.0, 0.0]))
    assert away.outcome == "missed"


# -- wet pairs ---------------------------------------------------------------------------

@pytest.mark.parametrize("model", ALL_WET, ids=lambda m: f"{m.kind}-{m.r_crit}")
def test_final_speed_of_scattered_pairs(model):
    rng = np.random.default_rng(3)
    n = 0
    for _ in range(12):
        b = rng.uniform(0.0, 0.95)
        w = float(v_crit(model, b)) * rng.uniform(1.02, 3.0)
        res = integrate_impact(model, b, w, rng.uniform(0.0, 5.0), D=int(rng.integers(2, 4)))
        assert res.outcome == "scattered"
        assert res.n_contacts == 1
        assert abs(np.linalg.norm(res.v_final) - math.sqrt(w * w - 1.0)) < 1e-10 * w
        assert abs(np.linalg.norm(res.r_final) - model.r_crit) < 1e-12
        n += 1
    assert n == 12


@pytest.mark.parametrize("kind", ["minimal", "extended", "squarewell"])
@pytest.mark.parametrize("r_crit", [1.2, 2.0])
def test_outcome_matches_v_crit(kind, r_crit):
    model = bridge.model_from_name(kind, r_crit)
    rng = np.random.default_rng(2024)
    wmax = 1.3 * float(v_crit(model, 0.99))
    counts = {"scattered": 0, "bound": 0}
    for _ in range(60):
        b = rng.uniform(0.0, 0.99)
        w = rng.uniform(0.3, wmax)
        wc = float(v_crit(model, b))
        if abs(w - wc) < 1e-6:
            continue
        res = integrate_impact(model, b, w, 1.0, max_contacts=2)
        expect = "scattered" if w > wc else "bound"
        assert res.outcome == expect, (b, w, wc)
        counts[expect] += 1
    assert min(counts.values()) >= 10


@pytest.mark.parametrize("model", [bridge.minimal(1.5), bridge.extended(1.5)],
                         ids=lambda m: m.kind)
def test_close_to_the_boundary(model):
    """Just above/below w_crit(b): the integrator resolves the separatrix."""
    for b in [0.3, 0.8]:
        wc = float(v_crit(model, b))
        for eps in [1e-3, 1e-5, 1e-7]:
            assert integrate_impact(model, b, wc * (1 + eps), 1.0).outcome == "scattered"
            assert integrate_impact(model, b, wc * (1 - eps), 1.0).outcome == "bound"


def _quadrature_arc(model, b, w):
    """Turning point and (phi_arc, t_arc) of a bound orbit by quadrature of the orbit eq."""
    L2 = (b * w) ** 2
    E = w * w - 1.0
    rdot2 = lambda r: E + float(model.depth(r)) - L2 / (r * r)
    r_max = brentq(rdot2, 1.0 + 1e-15, model.r_crit, xtol=1e-15, rtol=1e-15)
    # substitute r = r_max - s^2 to remove the 1/sqrt singularity at the turning point
    smax = math.sqrt(r_max - 1.0)
    kw = dict(epsabs=1e-12, epsrel=1e-12, limit=200)
    dphi = quad(lambda s: 2 * s * b * w / ((r_max - s * s) ** 2
                                           * math.sqrt(rdot2(r_max - s * s))), 0, smax, **kw)[0]
    dt = quad(lambda s: 2 * s / math.sqrt(rdot2(r_max - s * s)), 0, smax, **kw)[0]
    return r_max, 2 * dphi, 2 * dt


@pytest.mark.parametrize("model", [bridge.minimal(1.5), bridge.extended(1.5),
                                   bridge.extended(2.0)], ids=lambda m: f"{m.kind}-{m.r_crit}")
@pytest.mark.parametrize("b,frac", [(0.9, 0.97), (0.5, 0.6), (0.2, 0.995), (0.0, 0.9)])
def test_bound_arcs_against_quadrature(model, b, frac):
    w = frac * float(v_crit(model, b))
    res = integrate_impact(model, b, w, 0.5, max_contacts=4)
    assert res.outcome == "bound" and res.n_contacts == 4
    r_max, phi_arc, t_arc = _quadrature_arc(model, b, w)
    assert abs(res.r_max - r_max) < 1e-9
    assert abs(res.phi_arc - phi_arc) < 1e-9
    assert abs(res.t_arc - t_arc) < 1e-9 * max(1.0, t_arc)
    # every arc is the same (periodic radial motion), speed w at every contact
    np.testing.assert_allclose(np.diff(res.contact_phi), phi_arc, atol=3e-9)
    np.testing.assert_allclose(np.diff(res.contact_times), t_arc, atol=3e-9 * max(1, t_arc))
    np.testing.assert_allclose(np.linalg.norm(res.contact_velocities, axis=1), w, atol=1e-10)
    # the velocity direction after contact n: pi - 2 arcsin b - (n - 1) phi_arc
    n = np.arange(4)
    np.testing.assert_allclose(res.contact_theta, math.pi - 2 * math.asin(b) - n * phi_arc,
                               atol=1e-8)


@pytest.mark.parametrize("b,w", [(0.9, 1.2), (0.5, 0.8), (0.0, 0.9)])
def test_square_well_bound_geometry(b, w):
    """Square well: straight chords between |r| = 1 and r_crit, reflected at r_crit."""
    rc = 1.5
    res = integrate_impact(bridge.square_well(rc), b, w, 0.7, max_contacts=3)
    assert res.outcome == "bound" and res.r_max == rc
    assert abs(res.phi_arc - 2 * (math.asin(b) - math.asin(b / rc))) < 1e-13
    t_arc = 2 * (math.sqrt(rc * rc - b * b) - math.sqrt(1 - b * b)) / w
    assert abs(res.t_arc - t_arc) < 1e-13


def test_square_well_kick_rule():
    """At r_crit the radial kinetic energy pays E_loss = 1 (in E_loss units)."""
    rc, b, w = 1.5, 0.6, 2.0
    res = integrate_impact(bridge.square_well(rc), b, w, 1.0, D=3)
    n = res.r_final / np.linalg.norm(res.r_final)
    vr_in = math.sqrt(w * w - (b * w / rc) ** 2)
    assert abs(res.v_final @ n - math.sqrt(vr_in**2 - 1.0)) < 1e-12
    assert abs(np.linalg.norm(res.v_final - (res.v_final @ n) * n) - b * w / rc) < 1e-12


def test_zero_range_bridge():
    model = bridge.minimal(1.0)
    for b in [0.0, 0.5, 0.9]:
        wc = 1.0 / math.sqrt(1 - b * b)
        sc = integrate_impact(model, b, 1.01 * wc, 1.0)
        assert sc.outcome == "scattered"
        assert abs(np.linalg.norm(sc.v_final) - math.sqrt((1.01 * wc) ** 2 - 1)) < 1e-12
        assert integrate_impact(model, b, 0.99 * wc, 1.0).outcome == "bound"


def test_t_max_and_max_contacts():
    model = bridge.extended(1.5)
    res = integrate_impact(model, 0.5, 0.8, 1.0, t_max=0.1)
    assert res.outcome == "bound" and res.n_contacts == 1
    assert abs(res.t_final - (res.t_contact + 0.1)) < 1e-12
    assert math.isnan(res.phi_arc)
    res = integrate_impact(model, 0.5, 0.8, 1.0, max_contacts=2)
    assert res.outcome == "bound" and res.n_contacts == 2


def test_record_is_time_ordered():
    res = integrate_impact(bridge.minimal(1.5), 0.7, 1.6, 2.0, record=True)
    tr = res.trajectory
    assert np.all(np.diff(tr.t) >= 0) and tr.r.shape == tr.v.shape == (tr.t.size, 2)
    assert not tr.bridged[0] and not tr.bridged[-1] and tr.bridged.any()
    assert integrate_impact(bridge.minimal(1.5), 0.7, 1.6, 2.0).trajectory is None


def test_validation():
    m = bridge.minimal(1.5)
    with pytest.raises(ParameterError, match="r0"):
        integrate_collision(m, [0.5, 0.0], [1.0, 0.0])
    with pytest.raises(ParameterError, match="v0"):
        integrate_collision(m, [-2.0, 0.0], [0.0, 0.0])
    with pytest.raises(ParameterError, match="r0, v0"):
        integrate_collision(m, [-2.0, 0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ParameterError, match="r0"):
        integrate_collision(m, [np.nan, 0.0], [1.0, 0.0])
    with pytest.raises(ParameterError, match="max_contacts"):
        integrate_collision(m, [-2.0, 0.0], [1.0, 0.0], max_contacts=1)
    with pytest.raises(ParameterError, match="b"):
        integrate_impact(m, 1.0, 2.0, 1.0)
    with pytest.raises(ParameterError, match="b"):
        integrate_collision(m, [-2.0, 1.0], [1.0, 0.0])
    with pytest.raises(ParameterError, match="x_i"):
        integrate_impact(m, 0.5, 2.0, -1.0)
    with pytest.raises(ParameterError, match="dim"):
        integrate_impact(m, 0.5, 2.0, 1.0, D=1)
    with pytest.raises(ParameterError, match="model"):
        integrate_collision("minimal", [-2.0, 0.0], [1.0, 0.0])


def test_custom_force_law():
    """A Willett-type law (paper Eq. (ForceLaw)), tabulated by BridgeModel: the integrator
    uses the linear interpolation of the force table, so energies agree with the Simpson
    depth table only to the table's resolution (~1e-8)."""
    model = bridge.from_force_law(lambda s: 1.0 / (1.0 + 0.74 * s + 1.25 * s * s), 1.4)
    rng = np.random.default_rng(8)
    for _ in range(10):
        b, w = rng.uniform(0.0, 0.95), rng.uniform(0.5, 2.5)
        wc = float(v_crit(model, b))
        if abs(w - wc) < 1e-4:
            continue
        res = integrate_impact(model, b, w, 1.0)
        assert res.outcome == ("scattered" if w > wc else "bound")
        if res.scattered:
            assert abs(np.linalg.norm(res.v_final) - math.sqrt(w * w - 1)) < 1e-7
