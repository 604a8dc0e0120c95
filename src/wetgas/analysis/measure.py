"""One measurement of the collision ensemble on the engine: what ``wetgas ensemble`` runs.

The gas is built by :func:`wetgas.sim.initial.random_state`, warmed up, and then run in
``blocks`` equal pieces of collisions with the event log on.  Every piece is one block of
the error analysis; its mean speed <|v|> is the exact time average from the log and the
velocities at the piece's start (thermostat kicks between events are not in the log:
with a rescaling thermostat this is exact to the size of one kick).  The log of the
warm-up is scanned too, so that every grain has a past when the measurement starts.
"""

from __future__ import annotations

import math

import numpy as np

from wetgas.analysis.chaos import (
    free_distance_pdf_prediction,
    free_distance_prediction,
    time_mean_speed,
)
from wetgas.analysis.ensemble import EncounterScanner, ensemble_statistics
from wetgas.errors import ParameterError, check_range
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.observables import packing_fraction
from wetgas.theory.pair import free_distance_pdf, free_distance_stats

THERMOSTATS = ("none", "rescale", "andersen")
MODELS = ("dry", "minimal", "extended")
#: Keys of the ``wetgas ensemble --json`` document, as issue 11 asks for them.
JSON_KEYS = ("mean_xi_over_l", "mean_xi_over_l_error", "mean_ln_xi_over_l",
             "mean_ln_xi_over_l_error", "mean_free_path", "encounters",
             "consecutive_correlations", "recollision_fraction", "paper_prediction",
             "collision_ensemble_prediction")


def predictions(dim: int) -> dict:
    """The paper's Eq. (average) and the molecular-chaos collision ensemble, <x/l>, <ln x/l>."""
    p = free_distance_stats(dim, "paper")
    c = free_distance_prediction(dim, "flux", "kinetic")
    return {"paper_prediction": {"mean_xi_over_l": p.mean, "mean_ln_xi_over_l": p.mean_log},
            "collision_ensemble_prediction": {k: c[k] for k in ("mean_xi_over_l",
                                                                "mean_ln_xi_over_l")}}


def measure_ensemble(dim: int, n: int, *, phi: float | None = None,
                     density: float | None = None, model: str = "dry", eloss: float = 0.0,
                     rcrit: float = 1.0, steps: int = 8, thermostat: str = "none",
                     temperature: float = 1.0, warmup_collisions: int | None = None,
                     collisions: int = 100_000, seed: int = 0, blocks: int = 20,
                     progress=None):
    """Run the gas and measure its collision ensemble.

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Grains.
    phi, density : float
        Packing fraction or number density n sigma^D (exactly one).
    model : {'dry', 'minimal', 'extended'}
        'minimal' is the square well; 'extended' a ``steps``-step staircase.
    eloss, rcrit : float
        Bridge energy E_loss (in units of m sigma^2 / time^2, T0 sets the scale) and
        rupture distance r_crit / sigma (wet models).
    thermostat : {'none', 'rescale', 'andersen'}
    temperature : float
        T0.
    warmup_collisions : int, optional
        Default 20 N.
    collisions : int
        Core collisions measured (the wet gas's encounters are its captures, fewer).
    seed : int
    blocks : int
        Blocks of the error analysis (>= 2).
    progress : callable, optional
        ``progress(info)`` at the start, at the engine's synchronisation points (every
        ``max(10 N, 10000)`` collisions), after every block and at the end:
        ``phase`` ('warm-up', 'measure', 'done'), ``done`` and ``total`` (core collisions
        of the phase; measured: the ``collisions`` of the result), ``fraction`` of the
        whole run.

    Returns
    -------
    stats : dict
        :func:`~wetgas.analysis.ensemble.ensemble_statistics` plus the run's parameters,
        ``temperature_final``, ``mean_speed`` and both predictions.
    scanner : EncounterScanner
        The records, for histograms.
    """
    if (phi is None) == (density is None):
        raise ParameterError("phi/density", (phi, density), "exactly one of them")
    if dim not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    if isinstance(n, bool) or int(n) != n or n < 2:
        raise ParameterError("n", n, "an integer N >= 2")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ParameterError("seed", seed, "an integer >= 0")
    if density is not None:
        check_range("density", density, 0.0, lo_open=True)
        phi = packing_fraction(dim, density)
    if model not in MODELS:
        raise ParameterError("model", model, "one of " + ", ".join(MODELS))
    if thermostat not in THERMOSTATS:
        raise ParameterError("thermostat", thermostat, "one of " + ", ".join(THERMOSTATS))
    wet = model != "dry"
    if wet:
        check_range("eloss", eloss, 0.0, lo_open=True)
        check_range("rcrit", rcrit, 1.0, lo_open=True)
    check_range("collisions", collisions, 1)
    if isinstance(blocks, bool) or int(blocks) != blocks or blocks < 2:
        raise ParameterError("blocks", blocks, "an integer >= 2")
    warm = 20 * int(n) if warmup_collisions is None else int(warmup_collisions)
    check_range("warmup_collisions", warm, 0)
    state = random_state(dim, n, phi, temperature, seed=seed, rcrit=rcrit if wet else 1.0)
    kw = {"thermostat": False if thermostat == "none" else thermostat,
          "temperature": temperature, "log_events": True}
    if wet:
        kw.update(eloss=eloss, rcrit=rcrit, steps=steps if model == "extended" else 1)
    sim = Simulation(state, model=model, **kw)
    scanner = EncounterScanner(n, dim, wet)
    per = max(1, int(collisions) // int(blocks))
    total = per * int(blocks)

    def report(phase, c):
        meas = phase != "warm-up"
        progress({"phase": phase, "done": c - warm if meas else c,
                  "total": total if meas else warm, "fraction": c / (warm + total)})

    def at_sync(phase):  # the engine's callback (it never stops the run)
        return None if progress is None else (
            lambda info: report(phase, info["collisions"]))

    if progress is not None:
        report("warm-up" if warm else "measure", 0)
    if warm:
        sim.run(collisions=warm, progress=at_sync("warm-up"))
        scanner.add(sim.event_log())
    edges, speeds = [sim.time], []
    for _ in range(int(blocks)):
        v0, t0 = sim.state().vel, sim.time
        sim.run(collisions=per, progress=at_sync("measure"))
        log = sim.event_log()
        scanner.add(log)
        speeds.append(time_mean_speed(log, v0, t0, sim.time))
        edges.append(sim.time)
        if progress is not None:
            report("measure", warm + len(speeds) * per)
    edges = np.array(edges)
    dt = np.diff(edges)
    mean_speed = float(np.sum(np.array(speeds) * dt) / dt.sum())
    stats = ensemble_statistics(scanner, mean_speed, float(edges[-1] - edges[0]), edges,
                                block_speeds=speeds)
    if progress is not None:
        report("done", warm + total)
    stats.update(predictions(dim))
    stats.update({"dim": dim, "n": int(n), "phi": float(phi),
                  "density": float(n / state.volume), "model": model,
                  "eloss": float(eloss), "rcrit": float(rcrit), "thermostat": thermostat,
                  "temperature": float(temperature), "temperature_final": sim.temperature(),
                  "warmup_collisions": warm, "collisions": total, "seed": seed,
                  "blocks": int(blocks), "mean_speed": mean_speed,
                  "measurement_start": float(edges[0]),
                  "measurement_time": float(edges[-1] - edges[0])})
    return stats, scanner


def histograms(scanner: EncounterScanner, stats: dict, bins: int = 60):
    """Histograms of the measured ensemble with both predictions, as an xarray Dataset.

    Variables: ``pdf_x_over_l`` (measured density of x_i/l, with ``pdf_x_paper`` and
    ``pdf_x_collision`` from the two ensembles), ``pdf_b`` (with the molecular-chaos
    (D-1) b^(D-2)), ``pdf_v_rel`` (v_i / sqrt(T0)), ``pdf_t_free_nu``, ``pdf_chi``; each on
    its bin-centre coordinate, with the counts.
    """
    import xarray as xr

    rec = scanner.records()
    ok = np.isfinite(rec["t_free"]) & (rec["t_free"] > 0)
    ok &= rec["time"] >= stats["measurement_start"]  # not the warm-up
    D = stats["dim"]
    l_ = stats["mean_free_path"]
    nu = stats["encounter_rate"]
    data = {}
    coords = {}

    def add(name, values, edges, extra=None):
        h, e = np.histogram(values, bins=edges)
        c = 0.5 * (e[1:] + e[:-1])
        w = np.diff(e)
        dens = h / max(h.sum(), 1) / w
        coords[name] = c
        data[f"pdf_{name}"] = ((name,), dens)
        data[f"count_{name}"] = ((name,), h)
        for key, fn in (extra or {}).items():
            data[key] = ((name,), fn(c))

    x = rec["v_rel"][ok] * rec["t_free"][ok] / l_
    add("x_over_l", x, np.linspace(0.0, 4.0, bins + 1),
        {"pdf_x_paper": lambda y: free_distance_pdf(y, D, "paper"),
         "pdf_x_collision": lambda y: free_distance_pdf_prediction(y, D)})
    add("b", rec["b"][ok], np.linspace(0.0, 1.0, bins // 2 + 1),
        {"pdf_b_chaos": lambda b: (D - 1) * b ** (D - 2)})
    add("v_rel", rec["v_rel"][ok] / math.sqrt(stats["temperature"]),
        np.linspace(0.0, 8.0, bins + 1))
    add("t_free_nu", rec["t_free"][ok] * nu, np.linspace(0.0, 4.0, bins + 1))
    closed = ok & (rec["outcome"] > 0)
    add("chi", rec["chi"][closed], np.linspace(0.0, math.pi, bins // 2 + 1))
    attrs = {k: v for k, v in stats.items() if isinstance(v, int | float | str)}
    return xr.Dataset({k: xr.DataArray(v[1], dims=v[0]) for k, v in data.items()},
                      coords=coords, attrs=attrs)


def assumptions_figure_data(quick: bool = True, seed: int = 1) -> dict:
    """Data of :func:`wetgas.figures.assumptions.collision_ensemble` (JSON-able).

    A dry 2-D run at n sigma^2 = 0.01 for the histogram and dry runs over density in
    D = 2 and 3 for <ln x_i/l>.  ``quick``: N = 100/125 and 20 000 collisions per point
    (seconds); otherwise N = 400/512 and 200 000 (minutes).
    """
    C = 20_000 if quick else 200_000
    n2, n3 = (100, 125) if quick else (400, 512)
    st, sc = measure_ensemble(2, n2, density=0.01, collisions=C, seed=seed)
    ds = histograms(sc, st)
    hist = {"x": ds["x_over_l"].values.tolist(), "pdf": ds["pdf_x_over_l"].values.tolist(),
            "pdf_paper": ds["pdf_x_paper"].values.tolist(),
            "pdf_collision": ds["pdf_x_collision"].values.tolist(),
            "label": rf"D = 2, $n\sigma^2$ = 0.01, N = {n2}"}
    scan = []
    for dim, n, dens in ((2, n2, (0.0025, 0.01, 0.05)), (3, n3, (0.003, 0.01, 0.1))):
        pred = predictions(dim)
        for x in dens:
            s, _ = measure_ensemble(dim, n, density=x, collisions=C, seed=seed)
            scan.append({"dim": dim, "density": x, "n": n, "warmup": s["warmup_collisions"],
                         "mean_ln_xi_over_l": s["mean_ln_xi_over_l"],
                         "mean_ln_xi_over_l_error": s["mean_ln_xi_over_l_error"],
                         "chaos": pred["collision_ensemble_prediction"]["mean_ln_xi_over_l"],
                         "paper": pred["paper_prediction"]["mean_ln_xi_over_l"]})
    return {"histogram": hist, "density_scan": scan,
            "params": {"quick": quick, "collisions": C, "seed": seed, "thermostat": "none"}}
