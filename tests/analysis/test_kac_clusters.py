"""The wet Kac process with compact clusters (``clusters='compact'``): an isolated cluster
against the EDMD engine event for event, the geometry checked after every event of a
random run (bridges in the annulus, no overlaps, labels = connected components, every
logged event at its radius), the dilute limit against the tree model, energy
bookkeeping, the exact linearisation against finite differences, and bad input."""

import numpy as np
import pytest

from wetgas.analysis.clusters import bound_cluster_state
from wetgas.analysis.kac_wet import (
    C_CAP_BRIDGED,
    C_CAPTURE,
    C_SHIELDED,
    WetKacState,
    _cluster_kernel,
    _WetReplay,
    initial_velocities,
    kac_wet_lyapunov,
    wet_kac_log,
)
from wetgas.errors import ParameterError
from wetgas.sim.engine import Simulation
from wetgas.tangent import _kernels as TK

RC = 1.1
ENGINE_KIND = {"core": TK.T_CORE, "capture": TK.T_CAPTURE, "reflection": TK.T_REFLECT,
               "rupture": TK.T_RUPTURE}


def _cluster_state(sim_state, rcrit):
    """A WetKacState holding one compact cluster: positions, bridges, one label."""
    st = WetKacState(sim_state.vel.copy())
    st.x[:] = sim_state.pos
    st.cl[:] = 0
    st.nextlab[0] = len(st.cl)
    for a, b in sim_state.bonds:
        st.slot[a, b] = st.slot[b, a] = 1
        st.deg[a] += 1
        st.deg[b] += 1
    return st


def _run(st, events, eloss, lam=1e-300, kick_every=0, seed=0):
    return _cluster_kernel(st.vel, st.now, st.x, st.cl, st.nextlab, st.slot, st.deg,
                           st.firstm, st.count, st.lastp, 10**9, events, lam, RC, eloss,
                           kick_every, st.K0, np.random.default_rng(seed), True, True)


@pytest.mark.parametrize("dim,size,seed", [(2, 3, 1), (2, 4, 2), (3, 4, 3)])
def test_an_isolated_cluster_moves_as_in_the_engine(dim, size, seed):
    # no random contacts (vanishing density): the cluster's own events -- cores of bridged
    # pairs, captures of unbridged pairs of the cluster, reflections at r_crit -- must be
    # those of the event-driven engine on the same state, event for event
    sst = bound_cluster_state(dim, size, RC, seed=seed)
    eloss = 1e3
    sim = Simulation(sst.copy(), model="squarewell", eloss=eloss, rcrit=RC, log_events=True)
    sim.run(collisions=150, time=1e4)
    ref = sim.event_log()
    m = len(ref["time"])
    assert m > 150
    st = _cluster_state(sst, RC)
    (kind, t, ii, jj, nrm, vib, vjb, via, vja, rad), _, _, _ = _run(st, m, eloss)
    assert len(t) == m
    assert [ENGINE_KIND[k] for k in ref["kind"]] == kind.tolist()
    pairs = [tuple(sorted(p)) for p in zip(ref["i"], ref["j"], strict=True)]
    assert pairs == [tuple(sorted(p)) for p in zip(ii, jj, strict=True)]
    # clusters of three or more are chaotic: the two codes' rounding differences grow
    # (to ~1e-6 by the 250th event of a 4-cluster), so times are compared on the first
    # 100 events, kinds and pairs on all
    np.testing.assert_allclose(t[:100], ref["time"][:100], rtol=0, atol=1e-9)
    sgn = np.where(ii == ref["i"], 1.0, -1.0)[:, None]  # the normal points from i to j
    np.testing.assert_allclose((nrm * sgn)[:100], ref["normal"][:100], atol=1e-9)
    kinds = set(kind.tolist())
    assert TK.T_CORE in kinds and TK.T_REFLECT in kinds


def _components(slot):
    N = slot.shape[0]
    lab = -np.ones(N, dtype=int)
    for s in range(N):
        if lab[s] < 0:
            lab[s] = s
            todo = [s]
            while todo:
                p = todo.pop()
                for q in np.nonzero(slot[p] >= 0)[0]:
                    if lab[q] < 0:
                        lab[q] = s
                        todo.append(q)
    return lab


@pytest.mark.parametrize("dim", [2, 3])
def test_geometry_holds_after_every_event(dim):
    # one event per call (the process is memoryless, so re-drawing the pending contact
    # changes nothing in law): after each, every bridge is in the annulus [sigma, r_crit],
    # no two grains of a cluster overlap, the labels are the bridge graph's components,
    # the event's pair sits at the logged radius along the logged normal; only ruptures
    # change the kinetic energy, by exactly -E_loss (the rescaling kicks every second
    # collision keep the gas warm)
    N, E = 10, 0.4
    rng = np.random.default_rng(20 + dim)
    st = WetKacState(initial_velocities(dim, N, rng))
    seen = dict.fromkeys((TK.T_CAPTURE, TK.T_CORE, TK.T_RUPTURE, TK.T_REFLECT), 0)
    merged = internal_captures = splits = 0
    for step in range(3000):
        lab0 = st.cl.copy()
        deg0 = st.deg.copy()
        K0 = 0.5 * float(np.sum(st.vel ** 2))
        (kind, t, ii, jj, nrm, vib, vjb, via, vja, rad), ke, _, _ = _cluster_kernel(
            st.vel, st.now, st.x, st.cl, st.nextlab, st.slot, st.deg, st.firstm, st.count,
            st.lastp, 10, 1, 1.0 / N, RC, E, 2, st.K0, rng, True, True)
        k, i, j = int(kind[0]), int(ii[0]), int(jj[0])
        seen[k] += 1
        r = st.x[j] - st.x[i]
        assert abs(np.linalg.norm(r) - rad[0]) < 1e-9
        np.testing.assert_allclose(nrm[0], r / np.linalg.norm(r), atol=1e-9)
        dK = 0.5 * float(np.sum(st.vel ** 2)) - K0
        if len(ke) == 0:  # no thermostat kick after this event
            assert abs(dK + (E if k == TK.T_RUPTURE else 0.0)) < 1e-9
        if k == TK.T_CAPTURE:
            if lab0[i] == lab0[j]:
                internal_captures += 1
            elif deg0[i] + deg0[j] > 0:
                merged += 1
        if k == TK.T_RUPTURE and st.cl[i] != st.cl[j]:
            splits += 1
        comp = _components(st.slot)
        for p in range(N):
            for q in range(p + 1, N):
                same = st.cl[p] == st.cl[q]
                assert same == (comp[p] == comp[q])
                if same:
                    d = np.linalg.norm(st.x[q] - st.x[p])
                    assert d > 1.0 - 1e-9
                    if st.slot[p, q] >= 0:
                        assert d < RC + 1e-9
    assert min(seen.values()) > 50
    assert merged > 10 and internal_captures > 0 and splits > 10
    assert st.count[C_SHIELDED] > 0


@pytest.mark.parametrize("eloss,seed", [(0.0, 2), (0.0, 3)])
def test_without_clusters_of_three_it_is_the_tree_model(eloss, seed):
    # a dilute run in which no capture touches a bridged grain: the compact and tree
    # models are then one process, random draw for random draw and event for event --
    # rejected candidates included, whose time counts in both (thinning)
    kw = dict(collisions=3000, seed=seed, shielding=True, repeat_pairs=False)
    tree, _, st = wet_kac_log(2, 12, 0.001, eloss, RC, **kw)
    comp = wet_kac_log(2, 12, 0.001, eloss, RC, clusters="compact", **kw)[0]
    assert st.count[C_CAP_BRIDGED] == 0
    assert np.array_equal(tree[0], comp[0]) and len(tree[0]) > 3000
    np.testing.assert_allclose(comp[1], tree[1], rtol=1e-9)
    sgn = np.where(comp[2] == tree[2], 1.0, -1.0)[:, None]  # i and j may be swapped
    np.testing.assert_allclose(comp[4] * sgn, tree[4], atol=1e-7)


def test_tangent_of_an_isolated_trimer_matches_finite_differences():
    # the replay's exact maps on a compact cluster's log (cores, reflections and the
    # captures of unbridged grains of the cluster) against central differences of the
    # generator itself, in every direction of (x, v) of the three grains
    sst = bound_cluster_state(2, 3, RC, seed=1)
    events = 60

    def final(z):
        s2 = sst.copy()
        s2.pos = z[:6].reshape(3, 2).copy()
        s2.vel = z[6:].reshape(3, 2).copy()
        st = _cluster_state(s2, RC)
        out = _run(st, events, 1e3)
        return out, st

    z0 = np.concatenate([sst.pos.ravel(), sst.vel.ravel()])
    (arrs, ke, kf, kvm), st0 = final(z0)
    assert len(ke) == 0 and len(arrs[0]) == events
    t_f = float(st0.now[0]) + 0.01

    def state(z):
        _, st = final(z)
        return np.concatenate([(st.x + st.vel * (t_f - st.now[0])).ravel(), st.vel.ravel()])

    h = 1e-7
    rep = _WetReplay(3, 2, 12, np.random.default_rng(0))
    rep.x = sst.pos.copy()
    rep.T[:] = 0.0
    fd = np.empty((12, 12))
    for a in range(12):  # directions: dx (6), dv (6); replay rows: per grain dq, dv
        dz = np.zeros(12)
        dz[a] = h
        fd[:, a] = (state(z0 + dz) - state(z0 - dz)) / (2 * h)
        p, d = divmod(a % 6, 2)
        rep.T[4 * p + d + (2 if a >= 6 else 0), a] = 1.0
    v = sst.vel.copy()
    rep.kicks = (ke, kf, kvm)
    rep._run(arrs, v, 0, events)
    TK.sync_all(t_f, rep.x, v, rep.tl, rep.T, rep.none)
    rows = [4 * p + d for p in range(3) for d in range(2)]
    tan = np.concatenate([rep.T[rows], rep.T[[r + 2 for r in rows]]])
    np.testing.assert_allclose(tan, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))
    assert {TK.T_CORE, TK.T_REFLECT} <= set(arrs[0].tolist())
    np.testing.assert_allclose(v, st0.vel, atol=1e-12)


@pytest.mark.parametrize("kw,name", [({"clusters": "ring"}, "clusters"),
                                     ({"clusters": "compact"}, "shielding"),
                                     ({"clusters": "compact", "shielding": True,
                                       "bridged_captures": False}, "bridged_captures")])
def test_bad_input_names_the_parameter(kw, name):
    with pytest.raises(ParameterError) as err:
        kac_wet_lyapunov(2, 8, 0.01, 0.1, RC, collisions=100, **kw)
    assert err.value.name == name


def test_counters_of_a_compact_run():
    log, _, st = wet_kac_log(2, 12, 0.02, 0.3, RC, collisions=5000, seed=9,
                             shielding=True, clusters="compact")
    kind = log[0]
    assert st.count[C_CAPTURE] == np.sum(kind == TK.T_CAPTURE)
    assert np.sum((kind == TK.T_CORE) | (kind == TK.T_CAPTURE)) == 5000



@pytest.mark.parametrize("eps,density,warned", [(0.3, 0.02, "at 0.3 the kinetic"),
                                                (0.1, 0.002, "3-5 %"), (0.1, 0.01, None)])
def test_kinetic_prediction_warns_where_it_was_measured_off(eps, density, warned):
    # the regimes docs/kse-map.md measured off are named in the JSON's warnings
    import json

    from typer.testing import CliRunner

    from wetgas.cli.main import app

    res = CliRunner().invoke(app, [
        "theory", "kse", "--dim", "2", "--eps", str(eps), "--rcrit", "1.1", "--accuracy",
        "fast", "--stretching", "kinetic", "--density", str(density), "--kac-n", "6",
        "--kac-collisions", "1000", "--json"])
    assert res.exit_code == 0, res.output
    kinetic = [w for w in json.loads(res.stdout)["warnings"] if "kinetic prediction" in w]
    if warned is None:
        assert kinetic == []
    else:
        assert len(kinetic) == 1 and warned in kinetic[0]
