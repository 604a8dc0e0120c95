"""The KS entropy split by event class (h_by_event): the Cholesky bookkeeping against
brute-force log-volumes, the bridge-graph classes, and the split of whole runs (sum,
dry gas, the Sinai billiard, an isolated bound pair)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from wetgas.errors import ParameterError
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.tangent import _byevent as BE
from wetgas.tangent.spectrum import KIND_CODES, LyapunovRun, _log_arrays

WET = {"model": "squarewell", "eloss": 1.0, "rcrit": 1.5}


def _lnvol(V):
    """ln R_jj of V = Q R by numpy (the brute-force log-volume increments)."""
    return np.log(np.abs(np.diagonal(np.linalg.qr(V, mode="r"))))


def _chol(V):
    r = np.linalg.qr(V, mode="r")
    return np.ascontiguousarray(np.sign(np.diagonal(r))[:, None] * r)


def test_update_and_downdate_give_the_cholesky_factor_of_the_new_gram_matrix():
    rng = np.random.default_rng(3)
    m, k = 40, 12
    V = rng.normal(size=(m, k)) * np.exp(np.linspace(6.0, -6.0, k))  # spread 12 nats
    R = _chol(V)
    rows = [3, 17, 29]
    new = V.copy()
    new[rows] = rng.normal(size=(3, k)) * np.exp(np.linspace(6.0, -6.0, k))
    Xn = np.zeros((4, k))
    Xo = np.zeros((4, k))
    Xn[:3], Xo[:3] = new[rows], V[rows]
    BE.chol_rows(R, Xn, 3, Xo, 3)
    assert np.allclose(np.log(np.diagonal(R)), _lnvol(new), atol=1e-9, rtol=0)
    assert np.allclose(R, _chol(new), rtol=1e-8, atol=1e-8 * np.abs(R).max())


def _wet_log(seed=2, n=6, time=6.0):
    st = random_state(2, n, 0.25, seed=seed, rcrit=WET["rcrit"])
    sim = Simulation(st, log_events=True, **WET)
    sim.run(time=time)
    return st, sim


@pytest.mark.parametrize("adjoint", [False, True])
def test_every_local_share_is_the_brute_force_change_of_the_log_volumes(adjoint):
    st, sim = _wet_log()
    log = sim.event_log()
    assert {"capture", "rupture", "reflection", "core"} <= set(log["kind"])
    arrs = _log_arrays(log, sim.R, st.time)
    N, D = st.n, st.dim
    cls = np.empty(len(arrs[0]), dtype=np.int64)
    fsize = np.empty((len(cls), 2), dtype=np.int64)
    BE.classify(arrs[0], arrs[2], arrs[3], N, st.bonds, cls, fsize)
    k = 5
    rng = np.random.default_rng(1)
    M = rng.normal(size=(2 * D * N, k))
    none = np.empty((2 * D * N, 0))
    T, B = (none, M) if adjoint else (M, none)
    x, v, tl = st.pos.copy(), st.vel.copy(), np.zeros(N)
    diag, w = np.zeros(3), np.empty((3, k))
    XT, XB = np.zeros((2, 2 * D, T.shape[1])), np.zeros((2, 2 * D, B.shape[1]))

    sign = -1.0 if adjoint else 1.0
    worst, seen = 0.0, set()
    for e in range(len(cls)):
        V0 = (B if adjoint else T).copy()
        i, j, t = arrs[2][e], arrs[3][e], arrs[1][e]
        V1 = V0.copy()  # the two grains' free flights, by hand
        for g in (i, j):
            r = 2 * D * g
            if adjoint:
                V1[r + D:r + 2 * D] -= (t - tl[g]) * V1[r:r + D]
            else:
                V1[r:r + D] += (t - tl[g]) * V1[r + D:r + 2 * D]
        RT, RB = (np.zeros((0, 0)), _chol(V0)) if adjoint else (_chol(V0), np.zeros((0, 0)))
        acc = np.zeros((len(BE.CLASSES), k))
        BE.replay_book(*arrs, cls, x, v, tl, st.box, T, B, diag, e, e + 1, w, RT, RB, acc,
                       XT, XB, np.empty(k), fsize)
        V2 = B if adjoint else T
        flight = sign * (_lnvol(V1) - _lnvol(V0))
        event = sign * (_lnvol(V2) - _lnvol(V1))
        fc = sorted({BE.flight_class(fsize[e, 0]), BE.flight_class(fsize[e, 1])})
        worst = max(worst, np.max(np.abs(acc[fc].sum(axis=0) - flight)),
                    np.max(np.abs(acc[cls[e]] - event)))
        other = np.delete(acc, fc + [cls[e]], axis=0)  # the flights' classes: their sizes
        assert not np.any(other)
        seen |= {BE.CLASSES[c] for c in fc if np.any(acc[c])}
        seen.add(BE.CLASSES[cls[e]])
        if abs(event).max() > 1e-3:
            assert np.max(np.abs(acc[cls[e]])) > 1e-3  # not trivially zero
    assert worst < 1e-9
    assert {"capture", "rupture", "reflection_2", "core_bridge_2", "flight_free",
            "flight_bridge_2"} <= seen
    size = np.empty(N, dtype=np.int64)  # the graph followed through the log: the engine's
    BE.cluster_sizes(arrs[0], arrs[2], arrs[3], N, st.bonds, len(cls), size)
    b = sim.state().bonds
    _, lab = connected_components(coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])),
                                             shape=(N, N)), directed=False)
    assert np.array_equal(size, np.bincount(lab)[lab])


def test_the_classes_follow_the_bridge_graph():
    c, r, f, x = (KIND_CODES[k] for k in ("core", "capture", "rupture", "reflection"))
    # 0-1 bridged at the start; 2 hits 1 (third body, joins: cluster 0-1-2); 0-1 core in
    # a cluster of 3; 3 joins (4); 0-1 rupture; 1-2 core (cluster 1-2-3... of 3); 4-5
    # free capture; 4-5 reflection; 4-5 core (pair of 2)
    ev = [(r, 1, 2), (c, 0, 1), (r, 2, 3), (c, 0, 1), (f, 0, 1), (c, 1, 2), (r, 4, 5),
          (x, 4, 5), (c, 4, 5), (f, 4, 5), (f, 1, 2), (f, 2, 3), (c, 0, 1)]
    kind = np.array([e[0] for e in ev], dtype=np.int64)
    ii = np.array([e[1] for e in ev], dtype=np.int64)
    jj = np.array([e[2] for e in ev], dtype=np.int64)
    out = np.empty(len(ev), dtype=np.int64)
    fsize = np.empty((len(ev), 2), dtype=np.int64)
    nbr, deg = BE.classify(kind, ii, jj, 6, np.array([[0, 1]]), out, fsize)
    want = ["third_body", "core_bridge_3", "third_body", "core_bridge_4plus", "rupture",
            "core_bridge_3", "capture", "reflection_2", "core_bridge_2", "rupture",
            "rupture", "rupture", "core_free"]
    assert [BE.CLASSES[o] for o in out] == want
    assert fsize.tolist() == [[2, 1], [3, 3], [3, 1], [4, 4], [4, 4], [3, 3], [1, 1],
                              [2, 2], [2, 2], [2, 2], [3, 3], [2, 2], [1, 1]]
    assert not np.any(deg)
    size = np.empty(6, dtype=np.int64)
    BE.cluster_sizes(kind, ii, jj, 6, np.array([[0, 1]]), 4, size)  # after 3 joined
    assert size.tolist() == [4, 4, 4, 4, 1, 1]


def _split(st, **kw):
    return LyapunovRun(st, h_by_event=True, seed=1, **kw).run().result()


@pytest.mark.parametrize("kw", [
    {**WET, "thermostat": "rescale", "k": 16, "reortho_every": 20},   # direct, kicks
    {**WET, "thermostat": "andersen", "k": 32, "reortho_every": 20},  # Andersen, full k
    WET,                                                       # the halves
])
def test_the_parts_sum_to_ks_entropy_and_the_run_is_unchanged(kw):
    st = random_state(2, 8, 0.2, seed=3, rcrit=WET["rcrit"])
    run = dict(collisions=1200, transient=100, blocks=4, **kw)
    r = _split(st, **run)
    plain = LyapunovRun(st, seed=1, **run).run().result()
    assert np.array_equal(r.exponents, plain.exponents) and r.ks_entropy == plain.ks_entropy
    assert plain.h_by_event is None
    parts = r.h_by_event
    assert set(parts) == set(BE.CLASSES) == set(r.h_by_event_error)
    assert abs(sum(parts.values()) - r.ks_entropy) < 1e-6 * r.ks_entropy
    assert abs(r.h_by_event_check["residual"]) < 1e-8 * r.ks_entropy
    assert r.h_by_event_check["max_qr_mismatch"] < 1e-5
    # several classes take part, not one class holding everything
    assert sum(abs(v) > 0.02 * r.ks_entropy for v in parts.values()) >= 3
    assert (parts["kick"] != 0.0) == ("thermostat" in kw)
    assert parts["core_free"] == 0.0 and parts["step"] == 0.0  # wet contacts capture
    # the events per class, against the run's own counts by kind (measured part)
    ev = r.h_by_event_events
    contacts = ("core_free", "core_bridge_2", "core_bridge_3", "core_bridge_4plus",
                "third_body", "capture")
    assert sum(ev[c] for c in contacts) == r.counts["core"] + r.counts["capture"] \
        == r.collisions
    assert ev["rupture"] == r.counts["rupture"]
    assert sum(ev[f"reflection_{s}"] for s in ("2", "3", "4plus")) == r.counts["reflection"]
    assert ev["flight_free"] == ev["kick"] == 0


@pytest.mark.parametrize("n, phi", [(12, 0.1), (2, 0.002)])  # a dry gas; the Sinai billiard
def test_a_dry_gas_grows_by_its_cores_and_flights_only(n, phi):
    st = random_state(2, n, phi, seed=2)
    r = _split(st, model="dry", collisions=800 if n > 2 else 2000, blocks=4)
    parts = r.h_by_event
    assert {c for c, v in parts.items() if v != 0.0} == {"core_free", "flight_free"}
    assert abs(parts["core_free"] + parts["flight_free"] - r.ks_entropy) < 1e-6 * r.ks_entropy
    assert r.ks_entropy > 0 and parts["core_free"] > 0
    if n == 2:  # the relative coordinate is a Sinai billiard: one positive exponent
        assert np.sum(r.exponents > 1e-3 * r.exponents[0]) == 1


def test_an_isolated_bound_pair_stretches_nothing_in_any_class():
    # E_loss = 50 T: the pair captured once never ruptures; the annulus billiard is
    # integrable, tangent vectors grow linearly and every exponent ~ ln t / t
    kw = {"model": "squarewell", "eloss": 50.0, "rcrit": 1.5}
    sim = Simulation(random_state(2, 2, 0.05, seed=4, rcrit=1.5), **kw)
    while not len(sim.state().bonds):
        sim.run(collisions=1)
    st = sim.state()
    short, long = (_split(st, collisions=c, blocks=4, **kw) for c in (1000, 8000))
    active = {"core_bridge_2", "reflection_2", "flight_bridge_2"}
    for r in (short, long):
        assert {c for c, v in r.h_by_event.items() if v != 0.0} <= active
        assert abs(sum(r.h_by_event.values()) - r.ks_entropy) < 1e-6 * r.ks_entropy
    # 8x the time: ln t / t falls 6-fold; a chaotic part would stay put
    for c in active:
        assert abs(long.h_by_event[c]) < abs(short.h_by_event[c]) / 4.0
    assert long.ks_entropy < short.ks_entropy / 4.0


def test_a_checkpoint_carries_the_split_and_resumes_bitwise():
    st = random_state(2, 8, 0.2, seed=3, rcrit=WET["rcrit"])
    kw = dict(collisions=1200, transient=100, blocks=4, chunk=300, h_by_event=True, **WET)
    whole = LyapunovRun(st, **kw).run().result()
    part = LyapunovRun(st, **kw)
    part.advance(500)
    d = part.state_dict()
    back = LyapunovRun.from_state_dict(d, **kw).run().result()
    assert back.h_by_event == whole.h_by_event
    assert back.h_by_event_error == whole.h_by_event_error
    assert back.h_by_event_events == whole.h_by_event_events
    with pytest.raises(ParameterError, match="h_by_event"):
        LyapunovRun.from_state_dict(d, **{**kw, "h_by_event": False})
    with pytest.raises(ParameterError, match="h_by_event"):
        LyapunovRun(st, h_by_event="yes")


def test_a_failed_downdate_is_reported_not_hidden():
    R = np.eye(3)
    Xo = np.zeros((1, 3))
    Xo[0, 1] = 1.5  # removing more than the Gram matrix holds
    BE.chol_rows(R, np.zeros((1, 3)), 0, Xo, 1)
    assert math.isnan(R[1, 1])


def test_an_isolated_bound_trimer_is_chaotic_in_its_own_classes():
    # the contrast to the pair: three grains held in one cluster (E_loss = 50 T) form a
    # non-integrable billiard; h per collision stays put as the run grows
    kw = {"model": "squarewell", "eloss": 50.0, "rcrit": 1.1}
    sim = Simulation(random_state(2, 3, 0.3, seed=4, rcrit=1.1), **kw)
    while len(sim.state().bonds) < 2:
        sim.run(collisions=1)
    st = sim.state()
    short, long = (_split(st, collisions=c, blocks=4, **kw) for c in (1000, 4000))
    for r in (short, long):
        assert r.h_per_collision > 0.1
        big = {c for c, v in r.h_by_event.items() if abs(v) > 0.01 * r.ks_entropy}
        assert big <= {"core_bridge_3", "reflection_3", "flight_bridge_3"}
        assert "core_bridge_3" in big
    assert abs(long.h_per_collision - short.h_per_collision) < 0.15 * long.h_per_collision
