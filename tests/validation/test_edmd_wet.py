"""The wet (square-well) gas against two-body theory and mean-field kinetics.

Sources (README_edmd.md): the bound fraction of new bridges under the flux measure of
real collisions and under the paper's Maxwell pair measure
(wetgas.sim.observables.bound_fraction, derived there and checked by Monte Carlo in
tests/sim/test_observables.py); the mean-field free-cooling law
(observables.free_cooling_temperature) with the Enskog collision frequency; the paper's
bond-number figure (Fig. CoordinationPlot: 3-D, n sigma^3 = 0.074).
"""

import math

import numpy as np
import pytest

from wetgas.sim import observables as ob
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state


def first_arrivals(log, eps, rc, sync_times, bond_numbers):
    """Walk an event log: for every new bridge, its two-body prediction and its outcome.

    Returns a list of (predicted_bound, bound, clean, isolated): ``clean`` if neither
    particle had another event (and no thermostat kick came) between the capture and the
    first arrival at r_crit, ``isolated`` if both particles were unbridged before.
    """
    kinds, ii, jj, tt = log["kind"], log["i"], log["j"], log["time"]
    nbonds = {int(p): int(k) for p, k in enumerate(bond_numbers)}
    pending: dict[tuple, list] = {}
    by_particle: dict[int, set] = {}
    out = []
    for k in range(len(kinds)):
        i, j = int(ii[k]), int(jj[k])
        key = (min(i, j), max(i, j))
        kind = kinds[k]
        if kind in ("rupture", "reflection") and key in pending:
            pred, clean, iso, t0 = pending.pop(key)
            for p in key:
                by_particle[p].discard(key)
            kicked = np.any((sync_times >= t0) & (sync_times < tt[k]))
            out.append((pred, kind == "reflection", clean and not kicked, iso))
        for p in (i, j):  # any other event of either grain perturbs a pending passage
            for other in by_particle.get(p, ()):
                if other != key or kind != "capture":
                    pending[other][1] = False
        if kind == "capture":
            g = log["vj_before"][k] - log["vi_before"][k]
            gm = np.linalg.norm(g)
            b2 = max(0.0, 1.0 - (g @ log["normal"][k] / gm) ** 2)
            pred = gm < 2.0 * math.sqrt(eps) / math.sqrt(1.0 - b2 / rc**2)
            iso = nbonds.get(i, 0) == 0 and nbonds.get(j, 0) == 0
            pending[key] = [pred, True, iso, tt[k]]
            for p in key:
                by_particle.setdefault(p, set()).add(key)
            nbonds[i] = nbonds.get(i, 0) + 1
            nbonds[j] = nbonds.get(j, 0) + 1
        elif kind == "rupture":
            nbonds[i] -= 1
            nbonds[j] -= 1
    return np.array(out, dtype=bool).reshape(-1, 4)


def thermostatted_gas(eps, rc=1.05, phi=0.005, n=1000, collisions=40_000, seed=3):
    s = random_state(3, n, phi, temperature=1.0, seed=seed, rcrit=rc)
    # Andersen-like thermostat: keeps the velocity distribution itself Maxwellian (a
    # rescaling thermostat would keep the slow-particle excess that bridges build up)
    sim = Simulation(s, model="minimal", eloss=eps, rcrit=rc, thermostat="andersen",
                     andersen_fraction=0.1, temperature=1.0, chunk=100, log_events=True)
    sim.run(collisions=10_000)
    sim.event_log()
    sim.mark()
    k0 = sim.bond_numbers()
    h0 = len(sim.history)
    sim.run(collisions=collisions)
    sync = np.array([h["time"] for h in sim.history[h0:]])
    return sim, first_arrivals(sim.event_log(), eps, rc, sync, k0)


def check_bound_fraction(eps, rc=1.05, **kw):
    sim, fa = thermostatted_gas(eps, rc, **kw)
    pred, bound, clean, iso = fa.T
    # 1. the engine's outcome IS the two-body rule for every unperturbed first passage
    assert clean.sum() > 100
    assert np.array_equal(pred[clean], bound[clean])
    # 2. the captures of the thermostatted gas are flux-weighted Maxwell collisions
    p_log = pred.mean()
    err = math.sqrt(p_log * (1 - p_log) / len(pred))
    flux = ob.bound_fraction(eps, rc, 3, "flux")
    assert p_log == pytest.approx(flux, abs=4 * err)
    # 3. the raw fraction of all new bridges differs from it only through many-body
    #    perturbations of the first passage (third-body hits, bridges on bridged grains)
    s = sim.summary()
    p_all = s["new_bridges_bound"] / (s["new_bridges_bound"] + s["new_bridges_scattered"])
    e_all = math.sqrt(p_all * (1 - p_all) / len(fa))
    assert abs(p_all - flux) <= 4 * e_all + (~clean).mean()
    return {"eps": eps, "measured_all": p_all, "measured_all_err": e_all,
            "two_body_of_logged_collisions": p_log, "two_body_err": err, "flux": flux,
            "isolated_fraction": float(iso.mean()),
            "maxwell": ob.bound_fraction(eps, rc, 3, "maxwell"),
            "perturbed_fraction": float((~clean).mean())}


def test_bound_fraction_of_new_bridges_eps_0_1():
    r = check_bound_fraction(0.1)
    assert r["maxwell"] > 2 * r["flux"]  # the paper's measure over-weights slow pairs


@pytest.mark.slow
@pytest.mark.parametrize("eps", [0.3, 1.0, 3.0])
def test_bound_fraction_of_new_bridges_scan(eps):
    check_bound_fraction(eps, collisions=150_000)


def cooling_run(dim, seed, n=1000, phi=0.01, eps0=0.01, rc=1.05, drop=0.3, points=6):
    """T(t) of a freely cooling wet gas and the mean-field law, T0 = 1 >> E_loss."""
    s = random_state(dim, n, phi, temperature=1.0, seed=seed, rcrit=rc)
    sim = Simulation(s, model="minimal", eloss=eps0, rcrit=rc)
    n_density = n / np.prod(s.box)
    nu1 = ob.enskog_collision_frequency(dim, n_density, 1.0) * ob.finite_size_factor(dim, n)
    t_end = drop * 2 * dim * (n - 1) / (n * nu1 * eps0)  # sqrt(T) falls by `drop`
    ts, Ts = [0.0], [1.0]
    for _ in range(points):
        sim.run(time=t_end / points)
        ts.append(sim.time)
        Ts.append(sim.temperature())
    pred = ob.free_cooling_temperature(np.array(ts), 1.0, nu1, eps0, dim, n)
    # noise: T(t) = 1 - 2 E C(t) / (D (N - 1)) with C the (roughly Poisson) capture count
    c = (1.0 - pred) * dim * (n - 1) / (2 * eps0)
    sig = 2 * eps0 * np.sqrt(c) / (dim * (n - 1))
    return np.array(Ts), pred, sig


def check_cooling(dim, seeds):
    runs = [cooling_run(dim, seed) for seed in seeds]
    T = np.mean([r[0] for r in runs], axis=0)
    pred = runs[0][1]
    sig = runs[0][2] / np.sqrt(len(runs))
    assert np.all(np.abs(T - pred) <= 4 * sig + 2e-3 * (1 - pred))
    assert T[-1] == pytest.approx(0.49, abs=0.01)  # the law's (1 - 0.3)^2


def test_early_free_cooling_follows_the_mean_field_law_3d():
    check_cooling(3, (5,))


@pytest.mark.slow
@pytest.mark.parametrize("dim", [2, 3])
def test_early_free_cooling_follows_the_mean_field_law(dim):
    # T0 >> E_loss: (almost) every capture ruptures on its first arrival and costs
    # E_loss; dilute and short bridges keep re-collisions inside bridges (which are not
    # captures) at ~0.1 % of the collisions
    check_cooling(dim, (5, 6, 7, 8))


@pytest.mark.slow
def test_bond_number_distribution_paper_figure():
    # 3-D, n sigma^3 = 0.074 (phi = 3.9 %); T/E_loss = 10, 5, 2: P(k), P(2)/P(1)
    phi = ob.packing_fraction(3, 0.074)
    ratios = []
    for t_over_e in (10.0, 5.0, 2.0):
        s = random_state(3, 2000, phi, temperature=1.0, seed=7, rcrit=1.07)
        sim = Simulation(s, model="minimal", eloss=1.0 / t_over_e, rcrit=1.07,
                         thermostat=True, temperature=1.0, chunk=2000)
        sim.run(collisions=100_000)
        hist = []
        for _ in range(40):
            sim.run(collisions=5_000)
            hist.append(ob.bond_histogram(sim.bond_numbers(), kmax=13))
        p = np.mean(hist, axis=0)
        assert p.sum() == pytest.approx(1.0)
        ratios.append(p[2] / p[1])
    assert ratios[0] < ratios[1] < ratios[2]  # more multiply-bridged grains when colder


@pytest.mark.slow
@pytest.mark.parametrize("model", ["minimal", "extended"])
def test_long_run_invariants(model):
    s = random_state(3, 4000, 0.1, temperature=1.0, seed=11, rcrit=1.2)
    sim = Simulation(s, model=model, eloss=0.3, rcrit=1.2, steps=8, thermostat=True,
                     temperature=1.0)
    e0 = sim.ledger()
    for _ in range(10):
        sim.run(collisions=200_000)
        assert abs(sim.ledger() - e0) < 1e-10 * e0
        assert sim.summary()["max_overlap"] < 1e-9
        assert np.abs(sim.state().momentum()).max() < 1e-9
