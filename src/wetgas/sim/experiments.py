"""Small, complete simulation experiments behind the reproduced figures.

Each function runs the engine, measures with honest error bars and returns plain arrays
(JSON-ready dicts); :mod:`wetgas.figures.simulation` draws them and :mod:`wetgas.reproduce`
stores them.  Units: sigma = m = k_B = 1, energies in units of the initial temperature.
"""

from __future__ import annotations

import numpy as np

from wetgas.sim import observables as ob
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state


def bond_numbers(t_over_e=(10.0, 5.0, 2.0), *, n: int = 2000, n_sigma3: float = 0.074,
                 rcrit: float = 1.07, warmup: int = 100_000, samples: int = 40,
                 every: int = 5_000, blocks: int = 5, seed: int = 7,
                 progress=None) -> dict:
    """Bond-number distribution P(k) of a thermostatted 3-D wet gas (the paper's figure).

    The paper's figure: 3-D, volume fraction 3.9 % (n sigma^3 = 0.074), several T/E_loss.
    The Minimal model runs as the hysteretic square well with r_crit = 1.07 sigma; the
    rescaling thermostat holds T (every N collisions one common factor; the shape of the
    velocity distribution is the gas's own).  P(k) is the fraction of particles with k bridges,
    sampled every ``every`` collisions after ``warmup``; the error is the standard error
    of ``blocks`` block means (consecutive samples are correlated).

    Returns
    -------
    dict
        ``t_over_e`` (list), ``k`` (0..kmax), ``p`` and ``p_err`` (lists of lists),
        ``ratio_21`` and ``ratio_21_err`` (P(2)/P(1) per temperature), and the run
        parameters.
    """
    phi = ob.packing_fraction(3, n_sigma3)
    kmax = 13  # at most 13 bridges end on a sphere for r_crit < 1.0709 sigma
    if rcrit >= 1.0709:
        raise ValueError("bond_numbers assumes r_crit < 1.0709 sigma (kissing number 13)")
    p_mean, p_err, ratio, ratio_err = [], [], [], []
    for i, t_e in enumerate(t_over_e):
        if progress:
            progress(f"bond numbers: T/E_loss = {t_e:g}")
        state = random_state(3, n, phi, temperature=1.0, seed=seed + i, rcrit=rcrit)
        sim = Simulation(state, model="minimal", eloss=1.0 / t_e, rcrit=rcrit,
                         thermostat=True, temperature=1.0, chunk=n)
        sim.run(collisions=warmup)
        hist = []
        for _ in range(samples):
            sim.run(collisions=every)
            hist.append(ob.bond_histogram(sim.bond_numbers(), kmax=kmax))
        block = np.array(hist).reshape(blocks, -1, kmax + 1).mean(axis=1)
        p_mean.append(block.mean(axis=0))
        p_err.append(block.std(axis=0, ddof=1) / np.sqrt(blocks))
        r = block[:, 2] / block[:, 1]
        ratio.append(float(r.mean()))
        ratio_err.append(float(r.std(ddof=1) / np.sqrt(blocks)))
    return {"t_over_e": list(t_over_e), "k": list(range(kmax + 1)),
            "p": np.array(p_mean).tolist(), "p_err": np.array(p_err).tolist(),
            "ratio_21": ratio, "ratio_21_err": ratio_err,
            "params": {"dim": 3, "n": n, "n_sigma3": n_sigma3, "phi": phi, "rcrit": rcrit,
                       "model": "minimal (square well)", "thermostat": "rescale",
                       "warmup": warmup, "samples": samples, "every": every,
                       "blocks": blocks, "seed": seed}}


def free_cooling(*, dim: int = 3, n: int = 1000, phi: float = 0.01, eps0: float = 0.01,
                 rcrit: float = 1.05, drop: float = 0.3, points: int = 10,
                 seeds=(5, 6, 7), progress=None) -> dict:
    """Early free cooling (T0 >> E_loss) against the mean-field law.

    While T >> E_loss almost every capture ruptures on its first arrival and costs E_loss,
    so sqrt(T) falls linearly in time at the rate N nu1 E_loss / (2 D (N - 1))
    (:func:`wetgas.sim.observables.free_cooling_temperature`, nu1 the Enskog collision
    frequency at T = 1 with the finite-N factor).  The run lasts until the law predicts
    sqrt(T) to have fallen by ``drop``; T(t) is averaged over independent seeds, the error
    bar is the standard error over seeds.
    """
    runs = []
    ts = None
    for seed in seeds:
        if progress:
            progress(f"free cooling: seed {seed}")
        state = random_state(dim, n, phi, temperature=1.0, seed=seed, rcrit=rcrit)
        sim = Simulation(state, model="minimal", eloss=eps0, rcrit=rcrit)
        n_density = n / float(np.prod(state.box))
        nu1 = (ob.enskog_collision_frequency(dim, n_density, 1.0)
               * ob.finite_size_factor(dim, n))
        t_end = drop * 2 * dim * (n - 1) / (n * nu1 * eps0)
        times, temps = [0.0], [sim.temperature()]
        for _ in range(points):
            sim.run(time=t_end / points)
            times.append(sim.time)
            temps.append(sim.temperature())
        ts = np.array(times)
        runs.append(temps)
    runs = np.array(runs)
    pred = ob.free_cooling_temperature(ts, 1.0, nu1, eps0, dim, n)
    return {"t": ts.tolist(), "T": runs.mean(axis=0).tolist(),
            "T_err": (runs.std(axis=0, ddof=1) / np.sqrt(len(seeds))).tolist(),
            "T_mean_field": pred.tolist(), "nu1": nu1,
            "params": {"dim": dim, "n": n, "phi": phi, "eps0": eps0, "rcrit": rcrit,
                       "model": "minimal (square well)", "seeds": list(seeds)}}
