"""Covariant Lyapunov vectors: Ginelli's backward pass on cocycles with known answers and
on the gas (covariance by an independent replay, exponents, symplectic pairing)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.observables import packing_fraction
from wetgas.tangent.covariant import (
    _eus,
    _fit_normal,
    analyse,
    clv_geometry,
    covariant_vectors,
    eus_angle,
    ginelli_backward,
    symplectic_products,
)
from wetgas.tangent.spectrum import kick_map, propagate_tangent, rescale_kick


def forward_qr(As, k, rng):
    """GS vectors and R factors of a cocycle (columns: vectors), A_n Q_{n-1} = Q_n R_n."""
    Q = np.linalg.qr(rng.normal(size=(As[0].shape[0], k)))[0]
    Qs, Rs = [Q], []
    for A in As:
        Q, R = np.linalg.qr(A @ Q)
        Qs.append(Q)
        Rs.append(R)
    return Qs, Rs


def clvs(Qs, Rs, keep, n_clv=None):
    C, growth = ginelli_backward(Rs, n_clv, keep=keep)
    return {n: Qs[n][:, :C[n].shape[0]] @ C[n] for n in keep}, growth


def parallel(u, w):
    """|cos| of the angle between the columns of u and w."""
    return np.abs(np.sum(u * w, axis=0)) / (np.linalg.norm(u, axis=0)
                                            * np.linalg.norm(w, axis=0))


def test_constant_map_gives_its_eigenvectors_and_eigenvalues():
    """A = S diag(lam) S^-1 with real distinct eigenvalues: CLVs = columns of S (not
    orthogonal, so the GS vectors differ from them), ln g_j = ln|lam_j| at every step."""
    rng = np.random.default_rng(3)
    lam = np.array([2.5, -1.6, 1.1, 0.7, -0.3])
    S = rng.normal(size=(5, 5))
    A = S @ np.diag(lam) @ np.linalg.inv(S)
    Qs, Rs = forward_qr([A] * 160, 5, rng)   # forward and backward transients: 60 steps
    V, growth = clvs(Qs, Rs, keep=[70, 90])
    for n in (70, 90):
        np.testing.assert_allclose(parallel(V[n], S), 1.0, atol=1e-10)
        assert np.min(1 - parallel(Qs[n], S)[1:]) > 1e-3  # the GS vectors are not these
    np.testing.assert_allclose(growth[60:100], np.broadcast_to(np.log(np.abs(lam)), (40, 5)),
                               atol=1e-10)


def test_random_cocycle_matches_the_intersection_of_oseledets_subspaces():
    """Random matrices: v_j(n) = span(first j forward GS vectors) ∩ span(directions of
    exponents j..k), the latter from a QR iteration of the inverse cocycle run backward
    from the future (independent of the triangular solves); and covariance."""
    rng = np.random.default_rng(7)
    m, M, n0 = 5, 160, 80
    As = [np.diag([1.6, 1.3, 1.0, 0.8, 0.6]) @ (np.eye(m) + 0.3 * rng.normal(size=(m, m)))
          for _ in range(M)]
    Qs, Rs = forward_qr(As, m, rng)
    V, growth = clvs(Qs, Rs, keep=[n0, n0 + 1])
    for j in range(m):
        # fastest growth of the inverse cocycle, backward from n0 + 60 to n0
        P = np.linalg.qr(rng.normal(size=(m, m - j)))[0]
        for n in range(n0 + 60, n0, -1):
            P = np.linalg.qr(np.linalg.solve(As[n - 1], P))[0]
        basis = np.concatenate([Qs[n0][:, :j + 1], P], axis=1)   # m + 1 columns
        null = np.linalg.svd(basis)[2][-1]
        w = Qs[n0][:, :j + 1] @ null[:j + 1]
        assert parallel(V[n0][:, j:j + 1], w[:, None])[0] == pytest.approx(1.0, abs=1e-9)
    # covariance of the stored vectors over one step, growth factor included
    AV = As[n0] @ V[n0]
    np.testing.assert_allclose(AV, V[n0 + 1] * np.exp(growth[n0]), atol=1e-10)
    # mean local growth = the GS exponents (the sums differ by bounded end terms)
    lam_clv = growth[20:140].mean(axis=0)
    lam_gs = np.mean([np.log(np.abs(np.diag(R))) for R in Rs[20:140]], axis=0)
    np.testing.assert_allclose(lam_clv, lam_gs, atol=0.1)
    assert np.all(np.diff(lam_clv) < 0)


def random_symplectic(m2, rng):
    """A product of a position shear and a momentum shear (symmetric S, T), 2 m2 x 2 m2."""
    S, T = rng.normal(size=(2, m2, m2))
    S, T = 0.5 * (S + S.T), 0.5 * (T + T.T)
    I, Z = np.eye(m2), np.zeros((m2, m2))
    return np.block([[I, S], [Z, I]]) @ np.block([[I, Z], [T, I]])


def test_symplectic_cocycle_pairs_covariant_vectors_only():
    """omega(v_i, v_j) = 0 unless lambda_i + lambda_j = 0 for the CLVs (invariance of
    omega); a cocycle that is not symplectic breaks it (the test can fail)."""
    m2, M, n0 = 3, 400, 200   # slowest convergence: (lambda_2 + lambda_4) n0 = 0.11 n0
    anti = np.fliplr(np.eye(2 * m2, dtype=bool))
    Om = np.block([[np.zeros((m2, m2)), np.eye(m2)], [-np.eye(m2), np.zeros((m2, m2))]])
    worst = []
    for squeeze in (1.0, 1.2):
        rng = np.random.default_rng(11)
        P = np.diag([squeeze] + [1.0] * (2 * m2 - 1))
        As = [P @ random_symplectic(m2, rng) for _ in range(M)]
        assert np.allclose(As[0].T @ Om @ As[0], Om) == (squeeze == 1.0)
        Qs, Rs = forward_qr(As, 2 * m2, rng)
        V, _ = clvs(Qs, Rs, keep=[n0])
        W = symplectic_products(V[n0].T, m2, 1)
        worst.append(np.max(np.abs(W[~anti])))
        if squeeze == 1.0:
            assert np.min(np.abs(W[anti])) > 1e-3
    assert worst[0] < 1e-7
    assert worst[1] > 1e-2


def test_backward_pass_refuses_bad_input():
    R = np.triu(np.ones((3, 3)))
    with pytest.raises(ParameterError, match="n_clv"):
        ginelli_backward([R], n_clv=4)
    with pytest.raises(ParameterError, match="keep"):
        ginelli_backward([R], keep=[2])
    with pytest.raises(ParameterError, match="singular"):
        ginelli_backward([np.diag([1.0, 1.0, 0.0])])
    with pytest.raises(ParameterError):
        ginelli_backward([])


def one(sample):
    """The one engine piece between a sample and the next."""
    assert len(sample["logs"]) == 1
    return sample["logs"][0]


def gas(n=4, density=0.1, seed=2, model="dry", **kw):
    st = random_state(2, n, packing_fraction(2, density), 1.0, seed=seed,
                      rcrit=kw.get("rcrit", 1.0))
    return covariant_vectors(st, transient=200, collisions=200, backward=400,
                             sample_every=n, keep_logs=True, model=model, seed=seed,
                             blocks=4, **kw)


@pytest.fixture(scope="module")
def dry():
    return gas()


def test_gas_clvs_are_covariant_under_an_independent_replay(dry):
    """propagate_tangent carries the CLVs of one sample to the next: each lands on the
    next sample's CLV of the same index (the replay shares only the event log)."""
    N, D = dry.n, dry.dim
    for a in (0, 20, 40):
        s0, s1 = dry.samples[a], dry.samples[a + 1]
        rep = propagate_tangent(s0["state"], one(s0), s0["clv"], s1["time"])
        np.testing.assert_allclose(parallel(rep.vectors.T, s1["clv"].T), 1.0, atol=1e-8)
        # the growth factors of the backward pass over those steps
        g = np.exp(dry.log_growth[s0["index"]:s1["index"]].sum(axis=0))
        np.testing.assert_allclose(np.linalg.norm(rep.vectors, axis=1), g, rtol=1e-7)
    # t_next is the first event after a sample: free flight up to it (cos2_clv_mid)
    assert all(s["t_next"] == one(s)["time"][0] > s["time"] for s in dry.samples[:-1])
    assert "t_next" not in dry.samples[-1]
    # the GS vectors are not covariant (the check can fail)
    s0, s1 = dry.samples[20], dry.samples[21]
    rep = propagate_tangent(s0["state"], one(s0), s0["gs"], s1["time"])
    assert np.min(parallel(rep.vectors.T, s1["gs"].T)[:2 * D * N - 1]) < 0.99


def test_gas_clv_exponents_and_symplectic_pairing(dry):
    """Mean local growth rates = GS exponents within errors; omega(v_i, v_j) ~ 0 off the
    conjugate pairs (and off the zero-exponent block); E^u = span of the leading GS."""
    N, D = dry.n, dry.dim
    r = analyse(dry, blocks=4)
    m = 2 * D * N
    nu = D * N - D - 1
    assert np.all(np.abs(r["lambda_clv"] - r["lambda_gs"])
                  < 3 * np.hypot(r["lambda_clv_error"], r["lambda_gs_error"]) + 1e-3)
    assert np.all(r["lambda_clv"][:nu] > 0) and np.all(r["lambda_clv"][m - nu:] < 0)
    lam = r["lambda_clv"]
    far = np.abs(lam[:, None] + lam[None, :]) > 0.2 * lam[0]
    worst = 0.0
    for s in dry.samples[5:-5]:
        worst = max(worst, np.max(np.abs(symplectic_products(s["clv"], N, D)[far])))
        for j in (1, nu):
            pu = np.linalg.qr(s["clv"][:j].T)[0]
            pg = s["gs"][:j].T
            assert np.linalg.norm(pg - pu @ (pu.T @ pg)) < 1e-8
    assert worst < 1e-6


def test_geometry_on_constructed_vectors():
    """cos^2 = ||dp||^2, participation 1 (even) and 1/N (one grain), the E^u-E^s angle and
    the Z fit dq_perp = (a tau + c) dp_perp exactly recovered on a built example."""
    n, D = 3, 2
    m = n * D
    rng = np.random.default_rng(5)
    vel = rng.normal(size=(n, D))
    tau = np.array([0.5, 1.0, 2.0])
    a, c = 1.3, 0.4
    rows = []
    for _ in range(4):   # vectors with dq_i = (a tau_i + c) dp_i
        dp = rng.normal(size=(n, D))
        dq = (a * tau + c)[:, None] * dp
        rows.append(np.concatenate([dq.ravel(), dp.ravel()]))
    V = np.array(rows)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    g = clv_geometry(V, n, D, 2, vel, tau)
    np.testing.assert_allclose(g["cos2"], np.sum(V[:, m:] ** 2, axis=1))
    fa, fc, r2 = _fit_normal(g["normal"])
    np.testing.assert_allclose(fa, a, rtol=1e-12)
    np.testing.assert_allclose(fc, c, rtol=1e-12)
    np.testing.assert_allclose(r2, 1.0, atol=1e-12)
    # E^s = E^u rotated: angle known
    e = np.eye(2 * m)
    th = 0.3
    Vt = np.array([e[0], e[1], math.cos(th) * e[1] + math.sin(th) * e[2], e[3]])
    assert clv_geometry(Vt, n, D, 2)["min_angle_us"] == pytest.approx(th, abs=1e-12)
    even = np.ones(2 * m) / math.sqrt(2 * m)
    assert clv_geometry(np.array([even, e[0], e[2], e[4]]), n, D, 1)["participation"][
        :2] == pytest.approx([1.0, 1.0 / n])
    with pytest.raises(ParameterError, match="V"):
        clv_geometry(V, n, D, 3)


def test_wet_thermostatted_run_stays_covariant():
    """Square well with the rescaling kick (R = R_kick R_flow where split): covariance by
    replay plus the exact kick map, across kick boundaries; n_clv = k - 1 by default."""
    cr = gas(n=4, density=0.1, seed=3, model="minimal", eloss=0.1, rcrit=1.1,
             thermostat="rescale", reortho_every=4)
    assert cr.n_clv == cr.k - 1
    R = Simulation(cr.samples[0]["state"], model="minimal", eloss=0.1, rcrit=1.1).R
    checked = 0
    for a in range(10, 30):
        s0, s1 = cr.samples[a], cr.samples[a + 1]
        rep = propagate_tangent(s0["state"], one(s0), s0["clv"], s1["time"], radii=R)
        _, f, vmid = rescale_kick(rep.vel, cr.K0)   # the kick at the end of the piece
        Y = kick_map(vmid, rep.vectors, f)
        np.testing.assert_allclose(parallel(Y.T, s1["clv"].T), 1.0, atol=1e-7)
        checked = max(checked, np.max(1 - parallel(rep.vectors.T, s1["clv"].T)))
    assert checked > 1e-4  # without the kick's map the CLVs are not carried onto each other


def test_eus_angle_units_change_angles_not_tangencies():
    """q_scale rescales dq: a shared direction of E^u and E^s stays at angle 0; a known
    angle changes as the scaled geometry says; the returned direction is in E^u."""
    n, D = 2, 1
    e = np.eye(4)
    th = 0.4
    # E^u = span(e0 (dq), e2 (dp)); E^s = span(cos th e2 + sin th e1, e3)
    V = np.array([e[0], e[2], math.cos(th) * e[2] + math.sin(th) * e[1], e[3]])
    assert eus_angle(V, n, D, 2) == pytest.approx(th, abs=1e-12)
    # dq x s: the E^s vector becomes (s sin th e1 + cos th e2) / norm
    s = 3.0
    assert eus_angle(V, n, D, 2, q_scale=s) == pytest.approx(
        math.atan2(s * math.sin(th), math.cos(th)), abs=1e-12)
    T = np.array([e[0], e[2], e[2], e[3] + e[1]])  # E^u and E^s share e2
    for s in (1.0, 0.1, 10.0):
        assert eus_angle(T, n, D, 2, q_scale=s) == pytest.approx(0.0, abs=1e-7)
    ang, u = _eus(V, n, D, 2, 1.0)
    assert abs(u[1]) < 1e-12 and abs(u[3]) < 1e-12 and np.linalg.norm(u) == pytest.approx(1)


def test_analyse_on_constructed_samples():
    """analyse on a built run with known answers: the Z fit of every unstable CLV, the
    growth rates, and a tangency on a bound pair (angle 0, the nearest E^u direction all
    on the pair's grains) against a sample without bound pairs."""
    from types import SimpleNamespace

    from wetgas.tangent.covariant import CovariantRun

    n, D = 3, 2
    m, nu, kc = n * D, n * D - D - 1, 2 * n * D
    a, c = 1.2, 0.3
    rng = np.random.default_rng(9)
    samples = []
    for t in range(4):
        tau = rng.uniform(0.1, 2.0, n)
        V = rng.normal(size=(kc, 2 * m))
        for j in range(nu):   # dq_i = (a tau_i + c) dp_i exactly
            V[j, :m] = ((a * tau + c)[:, None] * V[j, m:].reshape(n, D)).ravel()
        bound = np.zeros((0, 2), dtype=np.int64)
        if t % 2:             # a tangency living on grains 0 and 1
            V[0, :m].reshape(n, D)[2] = 0.0
            V[0, m:].reshape(n, D)[2] = 0.0
            V[kc - 1] = V[0]
            bound = np.array([[0, 1]])
        V /= np.linalg.norm(V, axis=1, keepdims=True)
        samples.append({"time": float(t), "index": t, "clv": V, "vel": rng.normal(size=(n, D)),
                        "tau": tau, "bound": bound, "cos2_gs": np.full(kc, 0.5),
                        "participation_gs": np.full(kc, 0.5),
                        "half_backward_misalignment": np.zeros(kc), "t_next": t + 0.5})
    growth = np.tile(np.linspace(1.0, -1.0, kc), (3, 1))
    cr = CovariantRun(n=n, dim=D, k=kc, n_clv=kc, samples=samples, K0=1.0,
                      step_time=np.arange(4.0), log_growth=growth, log_r=growth,
                      result=SimpleNamespace(collision_frequency=1.0))
    r = analyse(cr, blocks=2)
    np.testing.assert_allclose(r["z_slope"], a, rtol=1e-10)
    np.testing.assert_allclose(r["z_offset"], c, rtol=1e-10)   # t_mf = 1
    np.testing.assert_allclose(r["z_r2"], 1.0, atol=1e-12)
    np.testing.assert_allclose(r["lambda_clv"], growth[0], rtol=1e-12)
    # halfway to the next event (0.5 later): dq + 0.25 dp, renormalised
    expect = []
    for smp in samples:
        W = smp["clv"].copy()
        W[:, :m] += 0.25 * W[:, m:]
        expect.append(np.sum(W[:, m:] ** 2, axis=1) / np.sum(W * W, axis=1))
    np.testing.assert_allclose(r["cos2_clv_mid"], np.mean(expect, axis=0), rtol=1e-12)
    bp = r["by_bound_pairs"]
    assert bp["1"]["samples"] == 2 and bp["0"]["samples"] == 2
    assert bp["1"]["median_angle_mfp"] < 1e-6 and bp["0"]["median_angle_mfp"] > 0.05
    assert bp["1"]["weight_on_bound_grains"] == pytest.approx(1.0, abs=1e-9)
    assert bp["1"]["bound_grain_fraction"] == pytest.approx(2 / 3)
