"""Where the early free-cooling residual comes from (docs/validation.md).

The mean-field law books a loss of E_loss per capture at the Enskog capture rate.  This
script measures, for the set-up of ``wetgas reproduce`` (3-D, N = 1000, phi = 0.01,
E_loss/T0 = 0.01, r_crit = 1.05 sigma):

1. T - T_law over many seeds (``experiments.free_cooling``) and the energy still owed by
   bridges formed but not yet ruptured (``T_bridged``);
2. the number of captures over the run against the Enskog prediction integrated over
   the measured T(t);
3. the same ratio for the dry gas (collisions / Enskog) at the same density and T = 1;
4. captures / Enskog in steady state at T = 1 (rescaling thermostat) for E_loss/T = 0.01,
   and for E_loss = 0 (bridges that cost nothing), with the fraction of core collisions
   that happen inside an existing bridge (a bound pair's rattling, or a pair pushed back
   together by a third grain before it reached r_crit): those are not captures;
5. in the same steady state, the mean relative speed of all pairs against Maxwell's
   4 sqrt(T / pi): is the deficit in the velocity distribution?

Usage:  python benchmarks/free_cooling_bias.py [--seeds 48]   (about 4 min)
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from wetgas.runs.experiments import free_cooling
from wetgas.sim import observables as ob
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state

DIM, N, PHI, EPS0, RCRIT = 3, 1000, 0.01, 0.01, 1.05


def _nu1(state):
    n_density = N / float(np.prod(state.box))
    return ob.enskog_collision_frequency(DIM, n_density, 1.0) * ob.finite_size_factor(DIM, N)


def _enskog_captures(sim, nu1, pieces, **run):
    """Run ``pieces`` times ``sim.run(**run)``; return the Enskog collisions N nu1 / 2
    integral of sqrt(T) dt over them (trapezoids on the T sampled after each piece)."""
    expected, t_prev, time_prev = 0.0, sim.temperature(), sim.time
    for _ in range(pieces):
        sim.run(**run)
        t_now = sim.temperature()
        expected += N * nu1 / 2 * 0.5 * (t_prev**0.5 + t_now**0.5) * (sim.time - time_prev)
        t_prev, time_prev = t_now, sim.time
    return expected


def capture_ratio(seed, points=40):
    """Captures over the cooling run / the Enskog captures for the measured T(t)."""
    state = random_state(DIM, N, PHI, temperature=1.0, seed=seed, rcrit=RCRIT)
    sim = Simulation(state, model="minimal", eloss=EPS0, rcrit=RCRIT)
    nu1 = _nu1(state)
    t_end = 0.3 * 2 * DIM * (N - 1) / (N * nu1 * EPS0)
    expected = _enskog_captures(sim, nu1, points, time=t_end / points)
    return sim.counters()["captures"] / expected


def dry_ratio(seed):
    """Collision frequency of the dry gas / Enskog (with the finite-N factor), T = 1."""
    state = random_state(DIM, N, PHI, temperature=1.0, seed=seed)
    sim = Simulation(state, model="dry")
    sim.run(collisions=2000)
    sim.mark()
    sim.run(collisions=20000)
    summ = sim.summary()
    nu = _nu1(state) * sim.temperature() ** 0.5
    return summ["collision_frequency"] / nu


def _steady(seed, eloss):
    """A gas held at T = 1 by the rescaling thermostat (eloss > 0), or NVE, and its nu1."""
    state = random_state(DIM, N, PHI, temperature=1.0, seed=seed, rcrit=RCRIT)
    sim = Simulation(state, model="minimal", eloss=eloss, rcrit=RCRIT,
                     thermostat=eloss > 0, temperature=1.0)
    return sim, _nu1(state)


def steady_capture_ratio(seed, eloss, pieces=200):
    """Captures / Enskog near T = 1, thermostatted (eloss > 0) or NVE.

    Between two kicks (every N collisions) a thermostatted wet gas cools by about
    E_loss / (1.5 T) of its kinetic energy, so the Enskog rate is integrated over T(t)
    sampled every N/10 collisions, not taken at the kicked T.
    """
    sim, nu1 = _steady(seed, eloss)
    sim.run(collisions=2000)
    c0 = sim.counters()
    expected = _enskog_captures(sim, nu1, pieces, collisions=N // 10)
    c = sim.counters()
    captures = c["captures"] - c0["captures"]
    collisions = c["collisions"] - c0["collisions"]
    return captures / expected, (collisions - captures) / collisions


def steady_relative_speed(seed, eloss, samples=10):
    """<|v_i - v_j|> over all pairs / 4 sqrt(T/pi), averaged over snapshots."""
    sim, _ = _steady(seed, eloss)
    sim.run(collisions=5000)
    iu, ju = np.triu_indices(N, 1)
    out = []
    for _ in range(samples):
        sim.run(collisions=2000)
        v = sim.vel[:, :DIM] - sim.vel[:, :DIM].mean(axis=0)
        g = np.linalg.norm(v[iu] - v[ju], axis=1).mean()
        out.append(g / (4.0 * np.sqrt(sim.temperature() / np.pi)))
    return float(np.mean(out))


def _mean_err(x):
    x = np.asarray(x, dtype=float)
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(len(x)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=48)
    args = ap.parse_args(argv)
    seeds = range(5, 5 + args.seeds)
    r = free_cooling(seeds=seeds)
    print(json.dumps({"t": r["t"],
                      "T_minus_law": (np.array(r["T"]) - r["T_mean_field"]).tolist(),
                      "T_err": r["T_err"], "T_bridged": r["T_bridged"]}), flush=True)
    wet = _mean_err([capture_ratio(s) for s in seeds])
    dry = _mean_err([dry_ratio(s) for s in seeds])
    steady = np.array([steady_capture_ratio(s, EPS0) for s in seeds])
    free = np.array([steady_capture_ratio(s, 0.0) for s in seeds])
    g_wet = _mean_err([steady_relative_speed(s, EPS0) for s in seeds[:12]])
    g_free = _mean_err([steady_relative_speed(s, 0.0) for s in seeds[:12]])
    print(json.dumps({"captures_over_enskog": wet, "dry_collisions_over_enskog": dry,
                      "steady_captures_over_enskog": _mean_err(steady[:, 0]),
                      "steady_cores_inside_bridges": _mean_err(steady[:, 1]),
                      "costless_bridges_captures_over_enskog": _mean_err(free[:, 0]),
                      "costless_cores_inside_bridges": _mean_err(free[:, 1]),
                      "steady_relative_speed_over_maxwell": g_wet,
                      "costless_relative_speed_over_maxwell": g_free,
                      "seeds": args.seeds}), flush=True)


if __name__ == "__main__":
    main()
