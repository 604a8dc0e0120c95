"""Tests of wetgas.models.forcelaw: the Willett law, bridge energy, restitution."""

import numpy as np
import pytest
from scipy import integrate

from wetgas.errors import ParameterError
from wetgas.models import forcelaw as F
from wetgas.models.integrate import integrate_impact

WATER = dict(surface_tension=0.072, contact_angle=0.3, volume=1e-12, diameter=1e-3)


def test_contact_force_and_herminghaus_form():
    f0 = F.willett_force(0.0, **WATER)
    assert f0 == pytest.approx(np.pi * 0.072 * 1e-3 * np.cos(0.3), rel=1e-15)
    # Herminghaus (2005): 1 + 1.05 s' + 2.5 s'^2 with s' = s sqrt(R / V), R = sigma / 2
    s = np.linspace(0.0, 2e-4, 7)
    sp = s * np.sqrt(0.5e-3 / 1e-12)
    herm = f0 / (1 + 1.05 * sp + 2.5 * sp**2)
    assert np.allclose(F.willett_force(s, **WATER), herm, rtol=3e-3)


@pytest.mark.parametrize("a1,a2", [(0.74, 1.25), (3.0, 1.0), (2.0, 1.0)])
def test_closed_form_energy_matches_quadrature(a1, a2):
    """arctan, atanh and double-root branches of the antiderivative vs adaptive quad."""
    for refined in (False, True):
        sc = F.rupture_distance(WATER["volume"], WATER["contact_angle"], refined=refined)
        closed = F.willett_bridge_energy(s_crit=sc, a1=a1, a2=a2, **WATER)
        quad = F.bridge_energy(lambda s: F.willett_force(s, a1=a1, a2=a2, **WATER), sc)
        assert closed == pytest.approx(quad, rel=1e-12)


def test_bridge_energy_of_simple_laws():
    assert F.bridge_energy(lambda s: 2.0, 0.3) == pytest.approx(0.6, rel=1e-14)
    assert F.bridge_energy(lambda s: 2.0 * (0.3 - s), 0.3) == pytest.approx(0.09, rel=1e-13)


def test_rupture_distance():
    assert F.rupture_distance(8.0) == pytest.approx(2.0)
    assert F.rupture_distance(8.0, 0.4, refined=True) == pytest.approx(2.4)
    assert F.rupture_distance(8.0, 0.4) == pytest.approx(2.0)


def test_willett_model():
    model, e_loss = F.willett_model(**WATER, refined=True)
    sc = F.rupture_distance(WATER["volume"], WATER["contact_angle"], refined=True)
    assert model.kind == "custom"
    assert model.r_crit == pytest.approx(1.0 + sc / WATER["diameter"], rel=1e-15)
    assert e_loss == pytest.approx(
        F.bridge_energy(lambda s: F.willett_force(s, **WATER), sc), rel=1e-12)
    # the reduced force does unit work, and the depth profile is its tail integral
    work, _ = integrate.quad(model.force_reduced, 1.0, model.r_crit, limit=200)
    assert work == pytest.approx(1.0, rel=1e-6)
    r = 1.0 + 0.3 * (model.r_crit - 1.0)
    tail, _ = integrate.quad(model.force_reduced, r, model.r_crit, limit=200)
    assert model.depth(r) == pytest.approx(tail, rel=1e-6)
    assert model.depth(1.0) == pytest.approx(1.0)


def test_v_loss_and_restitution_identities():
    assert F.v_loss(0.25) == pytest.approx(1.0)
    assert F.v_loss(1.0, mass=4.0) == pytest.approx(1.0)
    w = np.array([1.0, 1.5, 3.0, np.inf])
    assert np.allclose(F.restitution(w) ** 2, F.energy_restitution(w))
    assert F.restitution(np.inf) == 1.0


def test_restitution_matches_direct_integration():
    """Final relative speed of scattered pairs (Minimal, Extended, Willett) = eps(w) w."""
    willett, _ = F.willett_model(**WATER)
    from wetgas.models.bridge import extended, minimal

    for model in (minimal(1.5), extended(1.3), willett):
        for b, w in ((0.2, 1.4), (0.5, 2.5)):
            res = integrate_impact(model, b, w, 1.5, rtol=1e-12, atol=1e-13)
            assert res.outcome == "scattered"
            speed = float(np.linalg.norm(res.v_final))
            # an energy error dE of the integration moves the speed by dE / (2 v^2): the
            # tabulated Willett force has 4096 kinks, DOP853 conserves E to ~3e-9 there
            tol = 1e-11 + res.energy_drift / (2 * (w * w - 1))
            assert res.energy_drift < 1e-8
            assert abs(speed / w / F.restitution(w) - 1) < tol


@pytest.mark.parametrize("call", [
    lambda: F.willett_force(-1.0, **WATER),
    lambda: F.willett_force(0.0, **{**WATER, "volume": 0.0}),
    lambda: F.willett_force(0.0, **{**WATER, "contact_angle": 2.0}),
    lambda: F.rupture_distance(-1.0),
    lambda: F.bridge_energy(3.0, 1.0),
    lambda: F.restitution(0.5),
    lambda: F.energy_restitution(np.nan),
    lambda: F.v_loss(-1.0),
])
def test_invalid_input(call):
    with pytest.raises(ParameterError):
        call()
