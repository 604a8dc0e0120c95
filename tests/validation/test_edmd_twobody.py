"""Two-body runs of the EDMD engine against the continuous two-body theory.

Sources: v_crit(b) from wetgas.models.critical (maximisation of h_b(r), paper Eqs.
(MCMkrit)/(ECMkrit)); scattering angles from wetgas.models.orbits (quadrature of the
continuous orbit).  The staircase (wetgas.sim.engine.staircase) predicts: v_crit exact
for the Minimal model (maximum of h_b at r_crit), O(K^-2) for the Extended model
(interior maximum sampled at the step radii), scattering angles O(K^-1).
"""

import numpy as np
import pytest

from wetgas.models import critical, orbits
from wetgas.models.bridge import BridgeModel
from wetgas.sim.engine import Simulation
from wetgas.sim.state import SimState


def pair(b, w, model, steps, dim=3):
    """Relative speed w v_loss (E_loss = 1, v_loss = 2), impact parameter b."""
    g = 2.0 * w
    box = np.full(dim, 14.0)
    pos = np.full((2, dim), 7.0)
    pos[0, 0] -= 1.2
    pos[1, 0] += 1.2
    pos[1, 1] += b
    vel = np.zeros((2, dim))
    vel[0, 0], vel[1, 0] = 0.5 * g, -0.5 * g
    sim = Simulation(SimState(dim=dim, box=box, pos=pos, vel=vel), model=model, eloss=1.0,
                     steps=steps, log_events=True, delta=0.5)
    sim.run(collisions=1)
    return sim


def bound_first(b, w, model, steps):
    sim = pair(b, w, model, steps)
    while True:
        c = sim.counters()
        if c["new_bridges_scattered"] + c["new_bridges_bound"]:
            return c["new_bridges_bound"] == 1
        sim.run(time=1.0)


def engine_vcrit(b, model, steps, tol=1e-11):
    lo, hi = 1.0, 3.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if bound_first(b, mid, model, steps) else (lo, mid)
    return 0.5 * (lo + hi)


def engine_angle(b, w, model, steps):
    sim = pair(b, w, model, steps)
    while sim.counters()["ruptures"] == 0:
        sim.run(time=0.5)
    log = sim.event_log()
    k = list(log["kind"]).index("rupture")
    g = log["vi_after"][k] - log["vj_after"][k]
    if log["i"][k] == 1:
        g = -g  # relative velocity of particle 0 with respect to particle 1
    return -np.arctan2(g[1], g[0])  # deflection towards the side of the impact parameter


def wrap(d):
    return (d + np.pi) % (2 * np.pi) - np.pi


KS = (8, 16, 32, 64, 128)


def order(ks, err):
    return -np.polyfit(np.log(ks), np.log(np.abs(err)), 1)[0]


@pytest.mark.parametrize("b", [0.0, 0.5, 0.9])
def test_minimal_staircase_vcrit_is_exact_at_every_k(b):
    m = BridgeModel("minimal", 1.3)
    exact = float(critical.v_crit(m, b))
    for K in (1, 4, 16):
        assert engine_vcrit(b, m, K) == pytest.approx(exact, abs=3e-11)


def test_extended_staircase_vcrit_converges_at_second_order():
    m = BridgeModel("extended", 1.3)
    b = 0.5
    exact = float(critical.v_crit(m, b))
    err = np.array([engine_vcrit(b, m, K) - exact for K in KS])
    assert np.all(err <= 1e-10)  # sampling h_b at the steps can only miss the maximum
    # bound from the curvature of h_b at its maximum: w^2 error <= max|h''| (dr)^2 / 8
    r = np.linspace(1.0, 1.3, 200001)
    h = (1.0 - m.depth(r)) / (1.0 - b * b / r**2)
    h2 = np.abs(np.gradient(np.gradient(h, r), r)).max()
    dr = 0.3 / np.array(KS)
    assert np.all(np.abs(err) <= h2 * dr**2 / 8 / (2 * exact) * 1.01)
    assert 1.6 < order(KS[1:], err[1:]) < 2.8


@pytest.mark.parametrize("kind", ["minimal", "extended"])
def test_staircase_scattering_angle_converges_at_first_order(kind):
    m = BridgeModel(kind, 1.3)
    b, w = 0.5, 1.6
    exact = float(orbits.scattering_angle(m, b, w))
    err = np.array([wrap(engine_angle(b, w, m, K) - exact) for K in KS])
    p = order(KS, err)
    assert 0.9 < p < 1.1
    assert abs(err[-1]) < 3e-4
    # and the error constant is stable: Richardson extrapolation gains an order
    rich = 2 * err[1:] - err[:-1]
    assert np.all(np.abs(rich[-2:]) < 0.1 * np.abs(err[-2:]))


def test_square_well_angle_matches_closed_form():
    # square well: Phi = arcsin b - arcsin(b / r_c) in the paper's formula (orbits docstring)
    m = BridgeModel("squarewell", 1.2)
    for b, w in ((0.3, 1.5), (0.8, 2.5), (0.0, 1.1)):
        eps = np.sqrt(1 - 1 / w**2)
        theta = np.pi - np.arcsin(b) - np.arcsin(b / (eps * 1.2)) \
            - (np.arcsin(b) - np.arcsin(b / 1.2))
        assert wrap(engine_angle(b, w, m, 1) - theta) == pytest.approx(0.0, abs=1e-12)
        assert float(orbits.scattering_angle(m, b, w)) == pytest.approx(theta, abs=1e-10)
