"""Tangent-space dynamics: every linearised event map against finite differences of two
real nearby engine trajectories, the replay against the engine, exact spectrum identities.
"""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.errors import InelasticCollapse, ParameterError
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.state import SimState
from wetgas.tangent.spectrum import (
    andersen_kick,
    andersen_map,
    kick_map,
    ks_entropy,
    lyapunov_spectrum,
    propagate_tangent,
)

WET_SW = {"model": "squarewell", "eloss": 1.0, "rcrit": 1.5}
WET_STEPS = {"model": "extended", "eloss": 0.5, "rcrit": 1.5, "steps": 4}


def _seq(log):
    return [(k, min(a, b), max(a, b)) for k, a, b in zip(log["kind"], log["i"], log["j"])]


def _shifted(st: SimState, delta: np.ndarray) -> SimState:
    N, D = st.n, st.dim
    return SimState(dim=D, box=st.box, pos=st.pos + delta[:N * D].reshape(N, D),
                    vel=st.vel + delta[N * D:].reshape(N, D), time=st.time, bonds=st.bonds,
                    bond_step=st.bond_step, bond_pending=st.bond_pending, params=st.params)


def _run(st, T, kw):
    sim = Simulation(st, log_events=True, **kw)
    sim.run(time=T)
    return sim.state(), sim.event_log(), sim


def _clear_state(dim, n, phi, kw, seed):
    """A state with no pair within 1e-4 of an event surface (so +-h keeps the cores apart)."""
    rc = kw.get("rcrit", 1.0)
    sim = Simulation(random_state(dim, n, phi, seed=seed, rcrit=max(rc, 1.0)), **kw)
    while True:
        sim.run(time=0.0137)
        s = sim.state()
        d = s.pos[:, None] - s.pos[None]
        d -= s.box * np.round(d / s.box)
        r = np.sqrt((d**2).sum(-1))
        r[np.diag_indices(s.n)] = 9.0
        R = sim.R if sim.wet else np.array([1.0])
        if np.min(np.abs(r[..., None] - R)) > 1e-4:
            return s


def _fd_jacobian(st, T, kw, h=2e-6):
    """Central differences of the engine flow map, Richardson-extrapolated (h, h/2) to
    remove the O(h^2) term (large near grazing events); NaN rows where the event
    sequence of a perturbed run differs."""
    J1, log0, sim0, s0 = _fd_central(st, T, kw, h)
    J2 = _fd_central(st, T, kw, h / 2)[0]
    return (4.0 * J2 - J1) / 3.0, log0, sim0, s0


def _fd_central(st, T, kw, h):
    N, D = st.n, st.dim
    m = 2 * N * D
    s0, log0, sim0 = _run(st, T, kw)
    ref = _seq(log0)
    J = np.full((m, m), np.nan)
    for a in range(m):
        e = np.zeros(m)
        e[a] = h
        sp, lp, _ = _run(_shifted(st, e), T, kw)
        sm, lm, _ = _run(_shifted(st, -e), T, kw)
        if _seq(lp) != ref or _seq(lm) != ref:
            continue
        dx = sp.pos - sm.pos
        dx -= st.box * np.round(dx / st.box)
        J[a] = np.concatenate([dx.ravel(), (sp.vel - sm.vel).ravel()]) / (2 * h)
    return J, log0, sim0, s0


@pytest.mark.parametrize("dim, kw, kinds", [
    (2, {"model": "dry"}, {"core"}),
    (2, {"model": "dry", "restitution": 0.8}, {"core"}),
    (2, WET_SW, {"capture", "rupture", "reflection"}),
    (2, WET_STEPS, {"capture", "core", "step_out", "step_in", "rupture", "reflection"}),
    (3, {"model": "dry", "restitution": 0.9}, {"core"}),
    (3, WET_SW, {"capture", "rupture"}),
])
def test_maps_match_finite_differences(dim, kw, kinds):
    n = 16 if dim == 2 else 27
    st = _clear_state(dim, n, 0.2, kw, seed=1)
    # short runs: the FD truncation error grows like the cube of the tangent growth
    T = 2.0 if dim == 2 else 0.8
    J_fd, log, sim, s_end = _fd_jacobian(st, T, kw)
    ok = ~np.isnan(J_fd[:, 0])
    assert ok.sum() >= 0.9 * len(ok)  # nearly every perturbation keeps the event sequence
    assert kinds <= set(log["kind"])  # the run exercises the maps named
    rep = propagate_tangent(st, log, np.eye(J_fd.shape[0])[ok], st.time + T,
                            sim.R if sim.wet else None)
    scale = np.maximum(1.0, np.abs(J_fd[ok]).max(axis=1, keepdims=True))
    assert np.max(np.abs(rep.vectors - J_fd[ok]) / scale) < 1e-6
    # the replay reproduces the engine's trajectory
    assert rep.max_velocity_mismatch == 0.0
    assert rep.max_normal_mismatch < 1e-10 and rep.max_radius_mismatch < 1e-10
    dx = rep.pos - s_end.pos
    dx -= st.box * np.round(dx / st.box)
    assert np.max(np.abs(dx)) < 1e-10
    assert np.array_equal(rep.vel, s_end.vel)


def test_dropping_the_time_shift_or_flipping_dn_is_caught():
    """The finite-difference check can fail: two wrong maps the reference warns about."""

    def flight(i, t, x, v, tl, dq, dv):  # free flight of particle i to time t
        x[i] += v[i] * (t - tl[i])
        dq[:, i] += dv[:, i] * (t - tl[i])
        tl[i] = t

    st = _clear_state(2, 16, 0.2, WET_SW, seed=2)
    J_fd, log, sim, _ = _fd_jacobian(st, 1.0, WET_SW)
    ok = ~np.isnan(J_fd[:, 0])
    good = propagate_tangent(st, log, np.eye(64)[ok], st.time + 1.0, sim.R).vectors
    assert np.max(np.abs(good - J_fd[ok])) < 1e-6
    # replay the two wrong variants in Python
    dq0 = np.eye(64)[ok][:, :32].reshape(-1, 16, 2).copy()
    dv0 = np.eye(64)[ok][:, 32:].reshape(-1, 16, 2).copy()
    for variant in ("no_shift", "flip_dn"):
        dq, dv = dq0.copy(), dv0.copy()
        x, v, tl = st.pos.copy(), st.vel.copy(), np.zeros(st.n)
        for e in range(len(log["kind"])):
            i, j, t = log["i"][e], log["j"][e], log["time"][e] - st.time
            flight(i, t, x, v, tl, dq, dv)
            flight(j, t, x, v, tl, dq, dv)
            n = log["normal"][e]
            u = log["vj_before"][e] - log["vi_before"][e]
            vr = u @ n
            vr2 = (log["vj_after"][e] - log["vi_after"][e]) @ n
            fp = vr2 / vr if log["kind"][e] in ("core", "capture") else vr / vr2
            s = 1.0 if log["kind"][e] in ("core", "capture") else sim.R[-1]
            jump = vr2 - vr
            dr = dq[:, j] - dq[:, i]
            du = dv[:, j] - dv[:, i]
            dtau = -(dr @ n) / vr if variant == "flip_dn" else 0.0 * vr
            dn = (dr + np.outer(dtau, u)) / s
            if variant == "flip_dn":
                dn = -dn
            dvr = du @ n + dn @ u
            ddu = np.outer((fp - 1.0) * dvr, n) + jump * dn
            dv[:, i] -= 0.5 * ddu
            dv[:, j] += 0.5 * ddu
            dq[:, i] += 0.5 * jump * np.outer(dtau, n)
            dq[:, j] -= 0.5 * jump * np.outer(dtau, n)
            v[i], v[j] = log["vi_after"][e], log["vj_after"][e]
        for i in range(st.n):
            flight(i, 1.0, x, v, tl, dq, dv)
        bad = np.concatenate([dq.reshape(len(dq), -1), dv.reshape(len(dv), -1)], axis=1)
        assert np.max(np.abs(bad - J_fd[ok])) > 0.1  # O(1) error, caught


def test_determinants_and_symplecticity_from_finite_differences():
    """det of the flow map: e^(2 n_core) with restitution e, 1 across ruptures (FD Jacobian)."""
    e = 0.8
    kw = {"model": "dry", "restitution": e}
    st = _clear_state(2, 16, 0.2, kw, seed=4)
    J, log, _, _ = _fd_jacobian(st, 1.0, kw)
    assert not np.any(np.isnan(J))
    ncore = int(np.sum(log["kind"] == "core"))
    assert ncore >= 3
    sign, logdet = np.linalg.slogdet(J)
    assert logdet == pytest.approx(2 * ncore * np.log(e), abs=1e-5)
    # square well with elastic cores: det 1 per capture, rupture and reflection, and
    # the map is symplectic (a Hamiltonian step potential)
    st = _clear_state(2, 16, 0.2, WET_SW, seed=4)
    J, log, _, _ = _fd_jacobian(st, 1.5, WET_SW)
    assert not np.any(np.isnan(J))
    assert {"capture", "rupture"} <= set(log["kind"])
    assert np.linalg.slogdet(J)[1] == pytest.approx(0.0, abs=1e-5)
    m = J.shape[0] // 2
    Om = np.block([[np.zeros((m, m)), np.eye(m)], [-np.eye(m), np.zeros((m, m))]])
    M = J.T  # rows of J are images of unit vectors: J[a] = M e_a
    assert np.max(np.abs(M.T @ Om @ M - Om)) < 1e-5


def test_dry_spectrum_pairs_zeros_and_sum():
    st = random_state(2, 16, 0.05, seed=3)
    # a short fixed interval keeps every QR near full precision (spread <= 15 nats), so
    # the identities hold to round-off
    r = lyapunov_spectrum(st, collisions=2000, transient=200, blocks=4, reortho_every=4)
    assert r.max_spread < 16
    lam = r.exponents
    assert lam.shape == (64,)
    assert np.all(np.diff(lam) <= 0)
    # conjugate pairing (a symplectic flow): within the block errors of the pair
    err = r.errors[:32] + r.errors[::-1][:32]
    assert np.all(np.abs(r.pair_sums()) < err)
    assert abs(lam.sum()) < 1e-9 * lam[0]
    # 2 D + 2 = 6 vanishing exponents (momentum, translation, energy, time)
    small = np.abs(lam) < 0.02 * lam[0]
    assert small.sum() == 6
    assert r.ks_entropy == pytest.approx(ks_entropy(lam))
    assert r.replay_mismatch[1] < 1e-9 and r.replay_mismatch[2] < 1e-9
    assert r.collision_frequency > 0 and r.h_per_collision == r.h_per_encounter


def test_inelastic_spectrum_sum_is_the_phase_space_contraction():
    e = 0.9
    st = random_state(2, 16, 0.05, seed=3)
    r = lyapunov_spectrum(st, collisions=600, restitution=e, blocks=3, reortho_every=4)
    rate = r.collisions / r.time  # core collisions per time (whole system)
    assert r.exponents.sum() == pytest.approx(2 * np.log(e) * rate, rel=1e-8)


def test_kick_map_matches_finite_differences():
    rng = np.random.default_rng(0)
    N, D = 5, 2
    q, p = rng.normal(size=N * D), rng.normal(size=N * D)
    K0 = 3.0

    def kick(z):
        pp = z[N * D:]
        return np.concatenate([z[:N * D], pp * np.sqrt(K0 / (0.5 * pp @ pp))])

    z = np.concatenate([q, p])
    h = 1e-6
    J = np.array([(kick(z + h * e) - kick(z - h * e)) / (2 * h) for e in np.eye(2 * N * D)])
    f = np.sqrt(K0 / (0.5 * p @ p))
    Jk = kick_map(p.reshape(N, D), np.eye(2 * N * D), f)
    assert np.max(np.abs(Jk - J)) < 1e-8
    # singular along the energy direction
    assert np.linalg.matrix_rank(Jk) == 2 * N * D - 1


def test_andersen_map_matches_finite_differences():
    rng = np.random.default_rng(1)
    N, D = 6, 3
    q, p = rng.normal(size=N * D), rng.normal(size=N * D)
    pick = np.array([1, 4])
    fresh = rng.normal(size=(2, D))
    K0 = 4.0

    def kick(z):  # the deterministic map for these draws
        v = andersen_kick(z[N * D:].reshape(N, D), pick, fresh, K0)[0]
        return np.concatenate([z[:N * D], v.ravel()])

    z = np.concatenate([q, p])
    h = 1e-6
    J = np.array([(kick(z + h * e) - kick(z - h * e)) / (2 * h) for e in np.eye(2 * N * D)])
    v, f, vmid = andersen_kick(p.reshape(N, D), pick, fresh, K0)
    assert 0.5 * np.sum(v * v) == pytest.approx(K0, rel=1e-14)
    assert np.allclose(v.mean(axis=0), 0.0, atol=1e-15)
    Ja = andersen_map(vmid, pick, np.eye(2 * N * D), f)
    assert np.max(np.abs(Ja - J)) < 1e-8
    # null directions: the re-drawn velocities, D each (removing the mean and rescaling
    # are one-to-one on what is left, which does not contain the velocities themselves)
    assert np.linalg.matrix_rank(Ja) == 2 * N * D - D * len(pick)


def test_andersen_spectrum_holds_the_energy_and_is_reproducible():
    st = random_state(2, 16, 0.05, seed=6, rcrit=1.5)
    kw = {"model": "squarewell", "eloss": 0.5, "rcrit": 1.5, "collisions": 400,
          "blocks": 2, "thermostat": "andersen", "andersen_fraction": 0.25}
    r = lyapunov_spectrum(st, **kw)
    assert r.temperature[1] == pytest.approx(r.temperature[0], rel=1e-9)
    assert r.exponents[0] > 0 and r.ks_entropy > 0
    assert r.exponents[-1] < -20 * abs(r.exponents[0])  # annihilated directions
    assert max(r.replay_mismatch) < 1e-9
    r2 = lyapunov_spectrum(st, **kw)
    assert np.array_equal(r.exponents, r2.exponents)
    r3 = lyapunov_spectrum(st, **{**kw, "thermostat": "rescale"})
    assert not np.array_equal(r.exponents, r3.exponents)


def test_wet_rescaled_spectrum_has_one_annihilated_direction():
    st = random_state(2, 16, 0.05, seed=6, rcrit=1.5)
    r = lyapunov_spectrum(st, model="squarewell", eloss=0.5, rcrit=1.5, collisions=400,
                          blocks=2, thermostat="rescale")
    assert r.temperature[1] == pytest.approx(r.temperature[0], rel=1e-9)
    assert r.counts["capture"] > 0 and r.counts["rupture"] > 0
    assert r.exponents[-1] == -np.inf  # the kick's null direction
    assert r.ks_entropy > 0 and np.isfinite(r.h_per_encounter)


def test_a_rescaling_kick_annihilates_its_direction_exactly_so_its_exponent_is_minus_inf():
    """The kick maps every velocity on a ray to the same point: the radial direction is
    annihilated (not contracted), so its exponent is -inf.  The QR sees only round-off
    there, ln|R_kk| ~ ln(2^-52) at every kick, which made a finite number (-17 at N = 16)
    out of an undefined one."""
    import math

    from wetgas.tangent.spectrum import LyapunovRun, rescale_kick

    st = random_state(2, 16, 0.05, seed=3)
    v, K0 = st.vel, st.kinetic_energy()
    for h in (1e-3, 0.1):  # finite differences of the kick itself, along v
        moved = rescale_kick(v * (1 + h), K0)[0] - rescale_kick(v, K0)[0]
        assert np.max(np.abs(moved)) <= 4 * np.finfo(float).eps * np.max(np.abs(v))
    diag = []
    run = LyapunovRun(st, model="dry", collisions=800, blocks=2, transient=100,
                      thermostat="rescale", reortho_every=4,  # a QR at every kick
                      on_qr=lambda run, Q, R, t: diag.append(np.log(np.abs(np.diag(R)))))
    while not run.finished:
        run.advance(1)
    d = np.array(diag)
    assert np.all(d[:, -1] < -30) and np.all(d[:, :-1] > -10)
    assert abs(np.median(d[:, -1]) - math.log(2.0 ** -52)) < 3
    r = run.result()
    assert r.exponents[-1] == -math.inf and np.isnan(r.errors[-1])
    assert np.all(np.isfinite(r.exponents[:-1])) and np.all(np.isfinite(r.errors[:-1]))
    assert np.all(r.block_exponents[:, -1] == -math.inf)


def test_validation():
    st = random_state(2, 16, 0.05, seed=3)
    with pytest.raises(ParameterError, match="k"):
        lyapunov_spectrum(st, k=65)
    with pytest.raises(ParameterError, match="thermostat"):
        lyapunov_spectrum(st, thermostat="nose-hoover")
    with pytest.raises(ParameterError, match="andersen_fraction"):
        lyapunov_spectrum(st, thermostat="andersen", andersen_fraction=0.0)
    with pytest.raises(ParameterError, match="collisions"):
        lyapunov_spectrum(st, collisions=3, blocks=4)
    with pytest.raises(ParameterError, match="reortho_every"):
        lyapunov_spectrum(st, reortho_every=0)
    with pytest.raises(ParameterError, match="vectors"):
        propagate_tangent(st, {"kind": np.array([]), "time": np.array([])}, np.eye(3), 0.0)
    with pytest.raises(ParameterError, match="exponents"):
        ks_entropy([[1.0]])


def test_long_rescaled_run_keeps_its_temperature():
    # strong dissipation, many kicks: the round-off momentum must not take over the
    # kinetic energy (it did: T fell to 1 % of T0 in a 44 000-collision wet run)
    st = random_state(2, 16, 0.1, seed=6)
    r = lyapunov_spectrum(st, model="dry", restitution=0.5, elastic_speed=0.05,
                          collisions=6000, blocks=2, thermostat="rescale",
                          reortho_every=4)
    assert r.temperature[1] == pytest.approx(r.temperature[0], rel=1e-9)


def test_collapse_stops_a_spectrum_run_too():
    # the driver runs the engine in stretches of N/4 collisions (and rebuilds it at every
    # kick), so it tests for the collapse itself
    st = random_state(2, 400, 0.4, seed=1)
    with pytest.raises(InelasticCollapse, match="elastic_speed"):
        lyapunov_spectrum(st, model="dry", restitution=0.3, collisions=200_000, k=4,
                          blocks=2, thermostat="rescale")
