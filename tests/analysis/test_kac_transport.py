"""Transport of the wet Kac process: the estimator (D, the kinetic stress and heat
current) against a brute-force replay of the event log (kicks included), the dry process
against Chapman–Enskog's exact dilute D, eta and kappa (Monte Carlo against quadrature;
kappa extrapolated in 1 / N), kac_wet's public process interface, the CLI, and bad
input."""

import json
import math

import numpy as np
import pytest

from wetgas.analysis.kac_transport import _track, kac_self_diffusion
from wetgas.analysis.kac_wet import (
    C_CORE,
    WetKacProcess,
    contact_rate,
    initial_velocities,
    kick_interval,
    wet_kac_log,
)
from wetgas.errors import ParameterError
from wetgas.tangent import _kernels as TK
from wetgas.theory.transport import dilute


def test_running_green_kubo_matches_a_brute_force_replay_of_the_log():
    # every grain's velocity history rebuilt from the log with numpy (its own events and
    # the kicks), positions integrated per segment, v(t0).(x(t0+t) - x(t0)) summed over
    # all origins by brute force; the kernel's streamed sums, its time integral of K and
    # its bridge counts must agree, and so must the running Green-Kubo sums of the
    # kinetic stress and heat current
    D, N, E, seed, dt, L = 2, 8, 0.3, 3, 0.37, 12
    log, (ke, kf, kvm), st = wet_kac_log(D, N, 0.1, E, 1.1, collisions=3000, seed=seed)
    kind, t, ii, jj, _, _, _, via, vja, _ = log
    vel0 = initial_velocities(D, N, np.random.default_rng(seed))
    assert len(ke) > 100 and np.count_nonzero(kind == TK.T_REFLECT) > 50
    x, v, tl, deg = np.zeros((N, D)), vel0.copy(), np.zeros(N), np.zeros(N, dtype=np.int64)
    clock, state, integ = np.zeros(2), np.zeros(3, dtype=np.int64), np.zeros(3)
    acc, cnt = np.zeros((1, L)), np.zeros((1, L), dtype=np.int64)
    accb, cntb = np.zeros((1, L)), np.zeros((1, L), dtype=np.int64)
    cur, acce, acch = np.zeros((2, 4)), np.zeros((1, L)), np.zeros((1, L))
    cur[0] = _currents_brute(vel0).sum(axis=0)
    _track(kind, t, ii, jj, via, vja, ke, kf, kvm, x, v, tl, deg, clock,
           np.zeros((L + 1, N, D)), np.zeros((L + 1, N, D)), np.zeros((L + 1, N), bool),
           state, acc, cnt, accb, cntb, 0, dt, L, integ, cur, np.zeros((L + 1, 2, 4)),
           acce, acch)
    np.testing.assert_allclose(v, st.vel, atol=1e-12)
    assert state[1] == st.nb[0] and np.array_equal(deg, st.deg)
    assert state[2] == np.count_nonzero(st.deg)
    # brute force: segments (start time, velocity) per grain
    starts = [[0.0] for _ in range(N)]
    vels = [[vel0[p]] for p in range(N)]
    bonds = [[0] for _ in range(N)]  # bridges each grain carries from each start on
    q = 0
    for e in range(len(t)):
        step = {TK.T_CAPTURE: 1, TK.T_RUPTURE: -1}.get(int(kind[e]), 0)
        for p, w in ((ii[e], via[e]), (jj[e], vja[e])):
            starts[p].append(t[e])
            vels[p].append(w)
            bonds[p].append(bonds[p][-1] + step)
        while q < len(ke) and ke[q] == e:
            for p in range(N):
                starts[p].append(t[e])
                vels[p].append(kvm[q][p] * kf[q])
                bonds[p].append(bonds[p][-1])
            q += 1
    s = np.arange(int(state[0])) * dt
    assert s[-1] <= t[-1] < s[-1] + dt
    X = np.zeros((N, len(s), D))
    V = np.zeros((N, len(s), D))
    B = np.zeros((N, len(s)), dtype=bool)
    # int J dt, J = sum over grains of (vx vy, (vx^2 - vy^2)/2, vx v^2/2, vy v^2/2)
    G = np.zeros((len(s), 4))
    J = np.zeros((len(s), 4))
    K = 0.0
    for p in range(N):
        T0, W = np.array(starts[p]), np.array(vels[p])
        seg = np.diff(np.append(T0, t[-1]))
        Xc = np.vstack([np.zeros(D), np.cumsum(W * seg[:, None], axis=0)])[:-1]
        k = np.searchsorted(T0, s, side="right") - 1
        X[p] = Xc[k] + W[k] * (s - T0[k])[:, None]
        V[p] = W[k]
        B[p] = np.array(bonds[p])[k] > 0
        Sp = _currents_brute(W)
        Gc = np.vstack([np.zeros(4), np.cumsum(Sp * seg[:, None], axis=0)])[:-1]
        G += Gc[k] + Sp[k] * (s - T0[k])[:, None]
        J += Sp[k]
        K += 0.5 * float(np.sum(np.sum(W * W, axis=1) * seg))
    brute = [np.sum(V[:, :-lag] * (X[:, lag:] - X[:, :-lag])) for lag in range(1, L + 1)]
    np.testing.assert_allclose(acc[0], brute, rtol=1e-10, atol=1e-10)
    prod = [np.sum(V[:, :-lag] * (X[:, lag:] - X[:, :-lag]), axis=2) for lag in range(1, L + 1)]
    lags = range(1, L + 1)
    np.testing.assert_allclose(accb[0], [np.sum(pr[B[:, :-lag]]) for pr, lag in
                                         zip(prod, lags, strict=True)], rtol=1e-10, atol=1e-10)
    assert np.array_equal(cntb[0], [np.count_nonzero(B[:, :-lag]) for lag in lags])
    assert 0 < cntb[0, 0] < N * cnt[0, 0]
    for got, c in ((acce[0], slice(0, 2)), (acch[0], slice(2, 4))):
        np.testing.assert_allclose(got, [np.sum(J[:-lag, c] * (G[lag:, c] - G[:-lag, c]))
                                         for lag in lags], rtol=1e-9, atol=1e-9)
    assert np.array_equal(cnt[0], len(s) - np.arange(1, L + 1))
    assert abs(integ[0] - K) < 1e-9 * K


def _currents_brute(w):
    """Per velocity row: (vx vy, (vx^2 - vy^2) / 2), the 2-D traceless stress pieces, and
    (vx, vy) v^2 / 2, the heat current's."""
    e = 0.5 * np.sum(w * w, axis=1)
    return np.stack([w[:, 0] * w[:, 1], 0.5 * (w[:, 0] ** 2 - w[:, 1] ** 2),
                     w[:, 0] * e, w[:, 1] * e], axis=1)


@pytest.mark.parametrize("dim", [2, 3])
def test_dry_kac_diffusion_equals_chapman_enskog_exact_dilute(dim):
    # the dry Kac process is the Boltzmann equation of hard disks / spheres: D n must be
    # the order-4 Sonine value (1.027 / 1.019 times the first Sonine one), within three
    # block errors; N = 256 leaves a finite-N shortfall of about 0.7 / N = 0.3 %; the
    # window [8, 16] mean free times starts where C(t) (decay time ~ one) has died out
    n = 0.01
    r = kac_self_diffusion(dim, 256, n, 0.0, 1.1, collisions=300_000, seed=4, lags=64)
    exact = dilute(dim, 0.0, order=4)["self_diffusion"]
    first = dilute(dim, 0.0, order=1)["self_diffusion"]
    assert r.mismatch == 0.0 and abs(r.temperature - 1.0) < 1e-9
    # the error resolves the Sonine correction (1.9 % / 2.7 %) at three errors
    assert 3 * r.self_diffusion_error * n < exact - first
    assert abs(r.self_diffusion * n - exact) < 3 * r.self_diffusion_error * n
    # the running integral has converged: the second half of the window is flat
    half = r.running[len(r.running) // 2:]
    assert abs(half[-1] - half[0]) < 3 * r.self_diffusion_error
    assert math.isclose(r.collision_frequency / n, _dry_rate(dim), rel_tol=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_dry_kac_viscosity_equals_chapman_enskog_exact_dilute(dim):
    # the kinetic stress's Green-Kubo integral of the dry process is the Boltzmann eta:
    # the order-4 Sonine value within three block errors (one collective J per
    # component: 4e6 collisions of N = 128, ~1 min each)
    r = kac_self_diffusion(dim, 128, 0.01, 0.0, 1.1, collisions=4_000_000, seed=5, lags=64)
    exact = dilute(dim, 0.0, order=4)["shear_viscosity"]
    assert r.shear_viscosity_error < 0.03 * exact
    assert abs(r.shear_viscosity - exact) < 3 * r.shear_viscosity_error


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_dry_kac_heat_conductivity_extrapolates_to_chapman_enskog_exact_dilute(dim):
    # the kinetic heat current's Green-Kubo integral of the dry process is the Boltzmann
    # kappa up to a finite-N shortfall ~ b / N (b ~ 5: the sixth velocity moment of a
    # gas of fixed energy and momentum, docs/transport.md section 7); kappa(N) at N = 32
    # and 64, extrapolated linearly in 1 / N, must be the order-4 Sonine value within
    # three errors, and each N must fall short of it (~1 min each dim)
    runs = [kac_self_diffusion(dim, n, 0.01, 0.0, 1.1, collisions=c, seed=6, lags=64)
            for n, c in ((32, 2_000_000), (64, 4_000_000))]
    (k32, e32), (k64, e64) = [(r.thermal_conductivity, r.thermal_conductivity_error)
                              for r in runs]
    exact = dilute(dim, 0.0, order=4)["thermal_conductivity"]
    limit, err = 2.0 * k64 - k32, math.hypot(2.0 * e64, e32)
    assert err < 0.04 * exact
    assert abs(limit - exact) < 3 * err
    assert k32 + 3 * e32 < exact and k64 + 3 * e64 < exact


def _dry_rate(D):  # n S <|g|> / n at T = 1: 4 sqrt(pi) in 3-D, 2 sqrt(pi) in 2-D
    return 4.0 * math.sqrt(math.pi) if D == 3 else 2.0 * math.sqrt(math.pi)


@pytest.mark.parametrize("kw,name", [({"lags": 3}, "lags"), ({"blocks": 1}, "blocks"),
                                     ({"collisions": 5}, "collisions"),
                                     ({"sample": 0.0}, "sample"), ({"dim": 4}, "dim"),
                                     ({"eloss": -0.1}, "eloss")])
def test_bad_input(kw, name):
    args = {"dim": 2, "n": 8, "density": 0.05, "eloss": 0.1, "rcrit": 1.1,
            "collisions": 100} | kw
    with pytest.raises(ParameterError) as exc:
        kac_self_diffusion(**args)
    assert exc.value.name == name


def test_cli_theory_transport_kinetic_prints_the_kinetic_coefficients():
    # the CLI's JSON carries the process' D, its error and the ratio to the dry dilute D,
    # and the kinetic eta and kappa with their errors: the same numbers as the API call
    # with the CLI's defaults (shadow, kicks every N)
    from typer.testing import CliRunner

    from wetgas.cli.main import app

    args = ["theory", "transport", "--dim", "2", "--eps", "0.1", "--density", "0.05",
            "--kinetic", "--kinetic-n", "16", "--kinetic-collisions", "20000", "--json"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    r = kac_self_diffusion(2, 16, 0.05, 0.1, 1.1, collisions=20000, kick_every=16, seed=1)
    assert d["self_diffusion_kinetic"] == pytest.approx(r.self_diffusion, rel=1e-12)
    assert d["self_diffusion_kinetic_error"] == pytest.approx(r.self_diffusion_error)
    dry = dilute(2, 0.0, order=4, density=0.05)["self_diffusion"]
    assert d["self_diffusion_kinetic_over_dry"] == pytest.approx(r.self_diffusion / dry)
    assert d["kinetic"]["shadow"] is True and d["kinetic"]["n"] == 16
    assert d["shear_viscosity_kinetic"] == pytest.approx(r.shear_viscosity, rel=1e-12)
    assert d["thermal_conductivity_kinetic"] == pytest.approx(r.thermal_conductivity,
                                                              rel=1e-12)
    assert d["thermal_conductivity_kinetic_error"] == pytest.approx(
        r.thermal_conductivity_error, rel=1e-12)
    assert 0 < r.thermal_conductivity_error < r.thermal_conductivity


def test_the_process_interface_counts_its_collisions_and_names_bad_input():
    # kac_wet's public interface (what kac_transport runs on): stretch by stretch the
    # process moves on from its state; each stretch's collision count is the number of
    # captures and cores in its own log, and the log continues where the last one ended
    proc = WetKacProcess(2, 12, 0.08, 0.3, 1.1, kick_every=12, seed=2, shielding=True)
    t_end, total = 0.0, 0
    for c in (500, 1, 700):
        out = proc.generate(c)
        kind, t = out.log[0], out.log[1]
        assert out.collisions == np.count_nonzero((kind == TK.T_CAPTURE)
                                                  | (kind == TK.T_CORE)) == c
        assert t[0] >= t_end and t[-1] == proc.state.now[0]
        assert np.all(out.kicks[0] < len(t)) and len(out.kicks[1]) == len(out.kicks[2])
        t_end, total = t[-1], total + c
    assert np.count_nonzero(kind == TK.T_REFLECT) > 0
    assert int(out.counts.sum()) > 0 and proc.state.count[C_CORE] > 0
    assert math.isclose(contact_rate(3, 10, 0.2), math.pi * 0.2 / 10)
    assert kick_interval(10, False, 3) == 0 and kick_interval(10, True, None) == 2
    for kw, name in (({"kick_every": 0}, "kick_every"), ({"rcrit": 1.0}, "rcrit"),
                     ({"dim": 1}, "dim")):
        args = {"dim": 2, "n": 8, "density": 0.05, "eloss": 0.1, "rcrit": 1.1} | kw
        with pytest.raises(ParameterError) as exc:
            WetKacProcess(**args)
        assert exc.value.name == name
