"""Isolated bound clusters: a pair is integrable, a trimer is chaotic (issue 16, goal 2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wetgas.analysis.clusters import _eloss, bound_cluster_state, cluster_entropy
from wetgas.errors import ParameterError
from wetgas.sim.engine import Simulation
from wetgas.tangent.spectrum import lyapunov_spectrum


@pytest.mark.parametrize("dim", [2, 3])
def test_the_cluster_is_bridged_compact_and_at_rest(dim):
    st = bound_cluster_state(dim, 5, 1.2, seed=3)
    r = np.linalg.norm(st.pos[:, None] - st.pos[None], axis=-1)
    assert (r[np.triu_indices(5, 1)] >= 1.0).all()
    near = {(i, j) for i in range(5) for j in range(i + 1, 5) if r[i, j] < 1.2}
    assert {tuple(b) for b in st.bonds} == near
    assert np.allclose(st.vel.sum(0), 0.0, atol=1e-12)
    assert np.isclose((st.vel ** 2).sum(1).mean(), 1.0)
    z = bound_cluster_state(dim, 5, 1.2, seed=3, rotation="zero")
    c = z.pos - z.pos.mean(0)
    if dim == 2:
        L = (c[:, 0] * z.vel[:, 1] - c[:, 1] * z.vel[:, 0]).sum()
    else:
        L = np.cross(c, z.vel).sum(0)
    assert np.allclose(L, 0.0, atol=1e-12)


def test_bad_input_is_named():
    with pytest.raises(ParameterError, match="size"):
        bound_cluster_state(2, 1, 1.1)
    with pytest.raises(ParameterError, match="rcrit"):
        bound_cluster_state(2, 3, 1.0)
    with pytest.raises(ParameterError, match="rotation"):
        bound_cluster_state(2, 3, 1.1, rotation="spin")
    with pytest.raises(ParameterError, match="collisions"):
        cluster_entropy(2, 3, 1.1, collisions=10)


def test_a_bound_pair_is_integrable_its_entropy_falls_as_one_over_t():
    short = cluster_entropy(2, 2, 1.1, seeds=(1, 2), collisions=1000)
    long = cluster_entropy(2, 2, 1.1, seeds=(1, 2), collisions=8000)
    # 1/t: eight times the run, an eighth of the entropy per collision (0.25 would be
    # far slower than 1/t; a chaotic cluster keeps its value, see below)
    assert long.g < 0.25 * short.g
    assert long.g < 0.005


def test_a_bound_trimer_is_chaotic():
    short = cluster_entropy(2, 3, 1.1, seeds=(1, 2), collisions=1000)
    long = cluster_entropy(2, 3, 1.1, seeds=(1, 2), collisions=8000)
    assert min(long.g_seed) > 0.1          # nats per core collision
    assert long.g > 0.6 * short.g          # no 1/t decay
    assert long.rotation == "thermal" and long.size == 3


def test_the_trimer_exponent_agrees_with_finite_differences_of_two_trajectories():
    """lambda_max of the tangent replay against the engine alone: two trajectories 1e-8
    apart, renormalised every time unit (Benettin with finite differences)."""
    st = bound_cluster_state(2, 3, 1.1, seed=[5, 0])
    eloss = _eloss(st)

    def advance(s, dt):
        sim = Simulation(s, model="squarewell", eloss=eloss, rcrit=1.1)
        sim.run(time=dt)
        return sim.state()

    rng = np.random.default_rng(0)
    d0 = 1e-8
    u = rng.normal(size=(2, *st.pos.shape))
    u /= np.linalg.norm(u)
    a = st
    b = dataclasses.replace(st.copy(), pos=st.pos + d0 * u[0], vel=st.vel + d0 * u[1])
    logs = []
    for _ in range(400):
        a, b = advance(a, 1.0), advance(b, 1.0)
        dp, dv = b.pos - a.pos, b.vel - a.vel
        d = np.sqrt((dp ** 2).sum() + (dv ** 2).sum())
        logs.append(np.log(d / d0))
        b = dataclasses.replace(b, pos=a.pos + dp * d0 / d, vel=a.vel + dv * d0 / d,
                                bonds=a.bonds, bond_step=a.bond_step,
                                bond_pending=a.bond_pending)
    blocks = np.array(logs).reshape(8, -1).mean(1)      # per time unit
    fd, fd_err = blocks.mean(), blocks.std(ddof=1) / np.sqrt(len(blocks))
    r = lyapunov_spectrum(st, model="squarewell", eloss=eloss, rcrit=1.1,
                          collisions=a.counters["collisions"], blocks=8)
    assert fd > 1.0                                   # clearly chaotic
    assert abs(fd - r.exponents[0]) < 3 * np.hypot(fd_err, r.errors[0])


def test_a_circling_pair_with_a_log_stops_with_a_clear_error(monkeypatch):
    """A bound pair whose impact parameter exceeds sigma never collides; a logged run of
    it used to fill the memory (23 GB before the OOM killer) instead of ending."""
    import wetgas.sim.engine as engine
    from wetgas.errors import NoCollisions
    from wetgas.sim.state import SimState

    monkeypatch.setattr(engine, "MAX_LOGGED_EVENTS", 20_000)
    st = SimState(dim=2, box=np.full(2, 50.0), pos=np.array([[25.0, 25.0], [26.05, 25.0]]),
                  vel=np.array([[0.0, -0.5], [0.0, 0.5]]),      # b = 1.05 > sigma
                  bonds=np.array([[0, 1]]), bond_step=np.zeros(1, np.int64),
                  bond_pending=np.zeros(1, bool))
    sim = Simulation(st, model="squarewell", eloss=10.0, rcrit=1.1, log_events=True)
    with pytest.raises(NoCollisions, match="without colliding"):
        sim.run(collisions=1)
    assert sim.counters()["collisions"] == 0
