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
        ``ratio_21`` and ``ratio_21_err`` (P(2)/P(1) per temperature), ``ratio_20`` and
        ``ratio_20_err`` (P(2)/P(0): two bridges against none), and the run parameters.
    """
    phi = ob.packing_fraction(3, n_sigma3)
    kmax = 13  # at most 13 bridges end on a sphere for r_crit < 1.0709 sigma
    if rcrit >= 1.0709:
        raise ValueError("bond_numbers assumes r_crit < 1.0709 sigma (kissing number 13)")
    p_mean, p_err, ratio, ratio_err, r20, r20_err = [], [], [], [], [], []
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
        r = block[:, 2] / block[:, 0]
        r20.append(float(r.mean()))
        r20_err.append(float(r.std(ddof=1) / np.sqrt(blocks)))
    return {"t_over_e": list(t_over_e), "k": list(range(kmax + 1)),
            "p": np.array(p_mean).tolist(), "p_err": np.array(p_err).tolist(),
            "ratio_21": ratio, "ratio_21_err": ratio_err, "ratio_20": r20,
            "ratio_20_err": r20_err,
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
    bar is the standard error over seeds.  ``T_bridged`` is the energy that bridges formed
    but not yet ruptured still owe the law (E_loss each), in units of T: the mean-field
    law books their loss at the capture.
    """
    runs = []
    owed = []
    collisions = []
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
        times, temps, held = [0.0], [sim.temperature()], [0.0]
        for _ in range(points):
            sim.run(time=t_end / points)
            times.append(sim.time)
            temps.append(sim.temperature())
            held.append(float(sim.nb.sum() // 2) * eps0 * 2.0 / (dim * (n - 1)))
        ts = np.array(times)
        collisions.append(sim.summary()["collisions"])
        runs.append(temps)
        owed.append(held)
    runs = np.array(runs)
    pred = ob.free_cooling_temperature(ts, 1.0, nu1, eps0, dim, n)
    return {"t": ts.tolist(), "T": runs.mean(axis=0).tolist(),
            "T_err": (runs.std(axis=0, ddof=1) / np.sqrt(len(seeds))).tolist(),
            "T_mean_field": pred.tolist(), "T_bridged": np.mean(owed, axis=0).tolist(),
            "nu1": nu1,
            "params": {"dim": dim, "n": n, "phi": phi, "eps0": eps0, "rcrit": rcrit,
                       "model": "minimal (square well)", "thermostat": "none",
                       "seeds": list(seeds), "collisions": collisions}}


def kse_density(eps=(0.0, 0.1), densities=(0.0255, 0.0637, 0.127), *, dim: int = 2,
                n: int = 36, rcrit: float = 1.1, collisions: int = 8000,
                transient: int = 800, blocks: int = 8, seed: int = 5,
                kinetic_n: int = 16, kinetic_collisions: int = 16000,
                progress=None) -> dict:
    """KS entropy measured from full Lyapunov spectra against the dilute theory.

    For each E_loss/T in ``eps`` (0: dry hard disks/spheres) and each density n sigma^D,
    one run of :func:`wetgas.tangent.spectrum.lyapunov_spectrum` (square well of width
    ``rcrit``, rescaling thermostat at every re-orthonormalisation, same seed for every
    point so that wet - dry differences share the initial state).  The measured quantity
    is h_KS / (N nu_enc), nu_enc counting new binary encounters (captures in the wet gas,
    every core collision in the dry one), the normalisation of the theory's
    -A ln(n sigma^D) + B; errors are block errors of each run.  The theory's A and B come
    from :func:`wetgas.theory.kse.kse_coefficients` in the paper's and in the flux measure.

    Returns
    -------
    dict
        ``eps``, ``density``, ``h`` and ``h_err`` (len(eps) x len(density)),
        ``theory`` ({measure: {"A": [...], "B": [...]}} per eps), ``kinetic`` ({"h",
        "h_err", "params"}: the kinetic prediction, ``theory kse --stretching kinetic``,
        the wet Kac process with the bridge partners' shadow and compact clusters
        (:data:`wetgas.analysis.kac_wet.PREDICTION_CLUSTERS`) at ``kinetic_n`` grains and
        ``kinetic_collisions`` collisions, its rescaling thermostat's term kept),
        ``cores_per_capture``, and the run parameters.
    """
    from wetgas.analysis.kac_wet import PREDICTION_CLUSTERS, kac_wet_lyapunov
    from wetgas.tangent.spectrum import lyapunov_spectrum
    from wetgas.theory.kse import kse_coefficients

    h, h_err, cores = [], [], []
    for e in eps:
        row, row_err, row_c = [], [], []
        for d in densities:
            if progress:
                progress(f"KS entropy: E_loss/T = {e:g}, n sigma^{dim} = {d:g}")
            phi = ob.packing_fraction(dim, d)
            state = random_state(dim, n, phi, temperature=1.0, seed=seed, rcrit=rcrit)
            kw = ({"model": "dry"} if e == 0 else
                  {"model": "squarewell", "eloss": float(e), "rcrit": rcrit})
            res = lyapunov_spectrum(state, collisions=collisions, transient=transient,
                                    blocks=blocks, thermostat="rescale", seed=seed, **kw)
            row.append(res.h_per_encounter)
            row_err.append(res.h_per_encounter_error)
            c = res.counts
            row_c.append((c.get("core", 0) + c.get("capture", 0)) / max(c.get("capture", 0), 1)
                         if e else 1.0)
        h.append(row)
        h_err.append(row_err)
        cores.append(row_c)
    kin, kin_err = [], []
    for e in eps:
        if progress:
            progress(f"KS entropy, kinetic prediction: E_loss/T = {e:g}")
        runs = [kac_wet_lyapunov(dim, kinetic_n, d, float(e), rcrit,
                                 collisions=kinetic_collisions, seed=seed, shielding=True,
                                 repeat_pairs=False, clusters=PREDICTION_CLUSTERS)
                for d in densities]
        kin.append([r.h_enc for r in runs])
        kin_err.append([r.h_enc_error for r in runs])
    kinetic = {"h": kin, "h_err": kin_err,
               "params": {"n": kinetic_n, "collisions": kinetic_collisions, "seed": seed,
                          "process": f"wet Kac process with the bridge partners' shadow, "
                                     f"{PREDICTION_CLUSTERS} clusters, no immediate repeat "
                                     "of a pair, rescaling thermostat every N/4 collisions "
                                     "(its term kept)"}}
    theory = {}
    for measure in ("paper", "flux"):
        # the paper's bound time and dimer (kse's default is the best estimate): the
        # figure compares the measurement with the paper's theory in both measures
        co = kse_coefficients(dim, np.asarray(eps, float), rcrit, model="squarewell",
                              measure=measure, bound_time="paper", dimer="paper")
        theory[measure] = {"A": np.ravel(co.A).tolist(), "B": np.ravel(co.B).tolist(),
                           "choices": co.choices}
    # dry hard disks, simulations: A = 1/2 exactly, B = 0.679 (van Beijeren, Dorfman,
    # Posch, Dellago, PRE 56, 5272 (1997), as the paper quotes it); none known for D = 3
    literature = {"A": 0.5, "B": 0.679, "source": "van Beijeren et al., PRE 56, 5272 "
                  "(1997)"} if dim == 2 else None
    return {"eps": list(eps), "density": list(densities), "h": h, "h_err": h_err,
            "theory": theory, "kinetic": kinetic, "dry_literature": literature,
            "cores_per_capture": cores,
            "params": {"dim": dim, "n": n, "rcrit": rcrit, "model": "square well",
                       "thermostat": "rescale", "collisions": collisions,
                       "transient": transient, "blocks": blocks, "seed": seed,
                       "normalisation": "h_KS / (N nu_enc)"}}


def transport_dilute(*, dim: int = 3, n: int = 256, density: float = 0.05,
                     collisions: int = 300_000, seed: int = 3, progress=None) -> dict:
    """Dry transport at low density against Chapman–Enskog: the running Green–Kubo D(t)
    and the Einstein–Helfand eta(t), kappa(t) (slopes of the moments) over Enskog's
    first-Sonine values, with the measured ratios (block errors) and the exact dilute
    factors from the collision integrals (:func:`wetgas.theory.transport.dilute`)."""
    from wetgas.analysis.transport import TransportMeter
    from wetgas.theory.transport import dilute, enskog

    if progress:
        progress(f"transport: {dim}-D dry gas, N = {n}, n sigma^D = {density:g}")
    phi = ob.packing_fraction(dim, density)
    state = random_state(dim, n, phi, temperature=1.0, seed=seed)
    sim = Simulation(state, log_events=True, seed=seed)
    sim.run(collisions=20 * n)
    meter = TransportMeter(sim, lags=60, block_collisions=collisions // 10)
    meter.advance(collisions)
    r = meter.result()
    ens = enskog(dim, r.density, ob.contact_value(dim, phi), r.temperature)
    th = dilute(dim, 0.0, order=3)
    c = r.curves
    t = np.asarray(c["lag_time"])
    keys = ("self_diffusion", "shear_viscosity", "thermal_conductivity")
    vals = (r.self_diffusion, r.shear_viscosity, r.thermal_conductivity)
    errs = (r.self_diffusion_error, r.shear_viscosity_error, r.thermal_conductivity_error)
    return {"t": t.tolist(),
            "gk": (np.asarray(c["gk"]) / ens["self_diffusion"]).tolist(),
            "shear": (np.gradient(c["shear"], t) / ens["shear_viscosity"]).tolist(),
            "heat": (np.gradient(c["heat"], t) / ens["thermal_conductivity"]).tolist(),
            "ratio": [v / ens[k] for k, v in zip(keys, vals, strict=True)],
            "ratio_err": [e / ens[k] for k, e in zip(keys, errs, strict=True)],
            "dilute_factor": [th[k] / th["first_sonine"][k] for k in keys],
            "fit_window": list(r.fit_window), "blocks": r.blocks,
            "params": {"dim": dim, "n": n, "density": density, "collisions": collisions,
                       "seed": seed, "model": "dry"}}
