"""The unstable subspace along a tangent run, against the paper's velocity-space picture.

:func:`measure_manifold` runs :class:`wetgas.tangent.spectrum.LyapunovRun` with
k = D N - D - 1 tangent vectors (the number of positive exponents of a gas that
conserves energy and momentum), so that after the transient the vectors span E^u.  At
every piece boundary (every ``sample_every`` core collisions) it records, with
:mod:`wetgas.tangent.geometry`, the principal angles between E^u and velocity space,
the log volume of E^u projected on velocity space, the block-diagonal fit
dq_i = Z_i dp_i and each grain's time tau_i since its last velocity change.

With ``per_collision=True`` the engine runs one core collision per piece (chunk = 1):
then the QR of every piece gives the growth of the E^u volume over one free flight and
collision, and the change of the projected log volume turns it into the growth of the
velocity-space volume that the paper's Eq. (KSe1) counts.  Each increment is set
against the paper's ln|det M| of that collision (exact dry form of
:func:`wetgas.theory.deviation.det_deviation`, with the collision's logged b and
x_i = v_i t_free from :class:`~wetgas.analysis.ensemble.EncounterScanner`): the
mean difference is the per-collision gap of the velocity-space conjecture with the
cycle factorisation, free of any ensemble assumption.  In the wet gas the increments
are sorted by the class of the piece's one collision (captures of two free grains that
scatter or bind, captures on a bridged grain or on a grain of a bound pair, cores inside
a bridge, pieces with a thermostat kick), and summed into collision cycles
(:mod:`wetgas.analysis.wet_cycles`), each against the theory's wet ln|det M| with that
cycle's logged b, v_i, x_i, t_3 and deflection.
"""

from __future__ import annotations

import math

import numpy as np

from wetgas.analysis import wet_cycles
from wetgas.analysis.ensemble import EncounterScanner, jackknife
from wetgas.errors import ParameterError, check_range
from wetgas.sim.initial import random_state
from wetgas.sim.observables import packing_fraction
from wetgas.tangent.geometry import (
    block_z,
    log_volume_in_velocity_space,
    principal_angles,
    time_since_last_event,
)
from wetgas.tangent.spectrum import LyapunovRun
from wetgas.theory.deviation import det_deviation


def paper_log_det(b, x_i, dim: int) -> np.ndarray:
    """ln|det M| of a dry hard-sphere collision with impact parameter b and free path x_i.

    theta = pi - 2 arcsin b, d theta / d b = -2 / sqrt(1 - b^2); the exact determinant
    (1 + X theta_b) (cos theta + (X/b) sin theta)^(D-2), X = x_i + sqrt(1 - b^2).
    """
    b = np.asarray(b, dtype=float)
    th = math.pi - 2.0 * np.arcsin(b)
    thb = -2.0 / np.sqrt(1.0 - b * b)
    return np.log(np.abs(det_deviation(th, thb, b, math.inf, x_i, dim, form="exact")))


def _fit(x, y):
    """Least-squares slope, intercept and correlation of y on x."""
    if len(x) < 3 or np.std(x) == 0:
        return math.nan, math.nan, math.nan
    a, c = np.polyfit(x, y, 1)
    return float(a), float(c), float(np.corrcoef(x, y)[0, 1])


def measure_manifold(dim: int, n: int, density: float, *, model: str = "dry",
                     eloss: float = 0.0, rcrit: float = 1.0, thermostat=False,
                     temperature: float = 1.0, transient: int | None = None,
                     collisions: int = 10_000, sample_every: int | None = None,
                     per_collision: bool = False, seed: int = 1, blocks: int = 10,
                     keep_cycles: bool = False) -> dict:
    """Geometry of E^u along one tangent run (see the module docstring).

    Parameters
    ----------
    dim, n, density : the gas (n sigma^D).
    model, eloss, rcrit, thermostat : as for :class:`LyapunovRun`.
    temperature : float
    transient : int, optional
        Core collisions before sampling (default 100 N): the vectors converge onto E^u.
    collisions : int
        Core collisions sampled.
    sample_every : int, optional
        Collisions between geometry samples (default N; 1 with ``per_collision``).
    per_collision : bool
        Increments collision by collision (chunk = 1, slower).  Dry: against the paper's
        ln|det M|; wet: by class of the piece's collision (``increments_by_class``).
    seed : int
    blocks : int
        Blocks (in time) for the error bars.
    keep_cycles : bool
        Wet, ``per_collision``: also return the per-cycle arrays (``cycle_table``).

    Returns
    -------
    dict
        ``exponents`` summary (``h_per_collision`` and error, ``k``, ``k_positive``);
        ``mean_cos2`` (mean cos^2 of the principal angles), ``min_cos`` (mean over
        samples of the smallest cosine), ``log_volume_per_dim`` (mean projected log
        volume / k), ``z_residual`` (unexplained fraction of ||dq||^2), the fits
        ``z_transverse_vs_tau`` and ``z_parallel_vs_tau`` ({slope, intercept, corr},
        with jackknife errors of slope and intercept), ``mean_free_time``; with
        ``per_collision`` also ``increments``: mean measured increment, mean paper
        ln|det M| with the logged x_i (``mean_paper``) and with x_i replaced by
        v_i (Z_i + Z_j)/2, the grains' transverse Z just before the collision
        (``mean_paper_z``), the mean gaps with errors, the fits of the measured
        increments on each, and the gap by quartile of x_i and of b; wet, with
        ``per_collision``, ``increments_by_class`` and ``cycles`` (the pieces summed into
        collision cycles against the theory's ln|det M| of each,
        :func:`wetgas.analysis.wet_cycles.cycle_statistics`, with the thermostat's
        ``kick_check`` and the bookkeeping ``sum_pieces`` = ``sum_cycles_and_unassigned``).
    """
    if model == "dry" and eloss:
        raise ParameterError("eloss", eloss, "0 for the dry gas")
    check_range("density", density, 0.0, lo_open=True)
    check_range("collisions", collisions, blocks)
    N, D = int(n), int(dim)
    k = D * N - D - 1
    transient = 100 * N if transient is None else int(transient)
    every = 1 if per_collision else (N if sample_every is None else int(sample_every))
    check_range("sample_every", every, 1)
    st = random_state(D, N, packing_fraction(D, density), temperature, seed=seed,
                      rcrit=rcrit if model != "dry" else 1.0)
    run = LyapunovRun(st, model=model, eloss=eloss, rcrit=rcrit, collisions=collisions,
                      k=k, transient=transient, chunk=every, blocks=blocks,
                      thermostat=thermostat, seed=seed)
    last = np.full(N, -np.inf)
    scanner = EncounterScanner(N, D, wet=model != "dry") if per_collision else None
    samples = {key: [] for key in ("time", "cos2", "min_cos", "lvol", "resid")}
    pooled = {key: [] for key in ("t", "tau", "zt", "zp")}
    inc = {key: [] for key in ("time", "measured", "paper", "paper_z", "b", "x", "x_z")}
    wet_inc = {key: [] for key in ("time", "measured", "record", "kick", "i", "j", "ln_f",
                                   "ev_piece", "ev_i", "ev_j", "ev_rupture")}
    kin_prev = None  # kinetic energy after the previous piece (the kick's f, below)
    wet = model != "dry"
    lvol_prev, z_prev, t_prev = None, None, None
    while not run.finished:
        run.advance(every)
        s = run.state
        tau = time_since_last_event(run.last_log, s.time, last)
        if scanner is not None:
            n0 = scanner.nrec
            scanner.add(run.last_log)
        if run.collisions_done <= run.transient:
            if per_collision and run.collisions_done == run.transient:
                lvol_prev = log_volume_in_velocity_space(run.vectors, N, D)
                z_prev, t_prev = block_z(run.vectors, N, D, s.vel)["z_transverse"], s.time
            continue
        V = run.vectors
        if per_collision:
            lv = log_volume_in_velocity_space(V, N, D)
            rec = scanner.records(n0)  # this piece's collision only
            r = slice(0, scanner.nrec - n0)
            tf, b = rec["t_free"][r], rec["b"][r]
            if wet and lvol_prev is not None:
                wet_inc["time"].append(s.time)
                wet_inc["measured"].append(float(np.sum(run.last_log_r)) + lv - lvol_prev)
                wet_inc["record"].append(n0 if scanner.nrec > n0 else -1)
                kick = bool(thermostat) and run.collisions_done % run.every == 0
                wet_inc["kick"].append(kick)
                kinds = np.asarray(run.last_log["kind"])
                c = np.flatnonzero((kinds == "core") | (kinds == "capture"))[-1]
                wet_inc["i"].append(int(run.last_log["i"][c]))
                wet_inc["j"].append(int(run.last_log["j"][c]))
                # the bridges' own events in the piece (their cycles, see _wet_cycles)
                ev = np.flatnonzero((kinds == "reflection") | (kinds == "rupture"))
                wet_inc["ev_piece"].extend([len(wet_inc["time"]) - 1] * len(ev))
                wet_inc["ev_i"].extend(run.last_log["i"][ev].tolist())
                wet_inc["ev_j"].extend(run.last_log["j"][ev].tolist())
                wet_inc["ev_rupture"].extend((kinds[ev] == "rupture").tolist())
                # the rescaling kick multiplies velocity deviations by f = sqrt(K0 / K):
                # K before it from the energy ledger (the square well loses E_loss per
                # rupture and nothing else)
                lnf = 0.0
                if kick and kin_prev is not None:
                    k_before = kin_prev - eloss * int(np.sum(kinds == "rupture"))
                    lnf = 0.5 * math.log(run.K0 / k_before)
                wet_inc["ln_f"].append(lnf)
            elif lvol_prev is not None and len(tf) == 1 and np.isfinite(tf[0]) and b[0] < 1:
                i, j = rec["i"][r][0], rec["j"][r][0]
                x = rec["v_rel"][r][0] * tf[0]
                # Z just before the collision: the last boundary's plus the free flight
                xz = rec["v_rel"][r][0] * (0.5 * (z_prev[i] + z_prev[j]) + s.time - t_prev)
                inc["time"].append(s.time)
                inc["measured"].append(float(np.sum(run.last_log_r)) + lv - lvol_prev)
                inc["paper"].append(float(paper_log_det(b[0], x, D)))
                inc["paper_z"].append(float(paper_log_det(b[0], max(xz, 0.0), D)))
                inc["b"].append(float(b[0]))
                inc["x"].append(float(x))
                inc["x_z"].append(float(xz))
            lvol_prev = lv
            kin_prev = 0.5 * float(np.sum((s.vel - s.vel.mean(axis=0)) ** 2))
        th = principal_angles(V, N, D)
        bz = block_z(V, N, D, s.vel)
        if per_collision:
            z_prev, t_prev = bz["z_transverse"], s.time
            if (run.collisions_done - run.transient) % N:
                continue
        ok = np.isfinite(tau)
        samples["time"].append(s.time)
        samples["cos2"].append(float(np.mean(np.cos(th) ** 2)))
        samples["min_cos"].append(float(np.cos(th.max())))
        samples["lvol"].append(float(np.sum(np.log(np.cos(th)))) / k)
        samples["resid"].append(bz["residual"])
        pooled["t"].append(np.full(ok.sum(), s.time))
        pooled["tau"].append(tau[ok])
        pooled["zt"].append(bz["z_transverse"][ok])
        pooled["zp"].append(bz["z_parallel"][ok])
    res = run.result()
    out = {"dim": D, "n": N, "density": float(density), "model": model, "eloss": eloss,
           "rcrit": rcrit, "thermostat": thermostat or "none", "k": k,
           "k_positive": int(np.sum(res.exponents > 3 * res.errors)),
           "h_per_collision": res.h_per_collision,
           "h_per_collision_error": res.h_per_collision_error,
           "h_per_encounter": res.h_per_encounter,
           "h_per_encounter_error": res.h_per_encounter_error,
           "smallest_exponent_kept": float(res.exponents[k - 1]),
           "mean_free_time": 1.0 / res.collision_frequency,
           "collisions": collisions, "transient": transient, "seed": seed,
           "samples": len(samples["time"])}
    ts = np.array(samples["time"])
    edges = np.linspace(ts.min(), ts.max() + 1e-9, blocks + 1) if len(ts) else None
    for key, name in (("cos2", "mean_cos2"), ("min_cos", "min_cos"),
                      ("lvol", "log_volume_per_dim"), ("resid", "z_residual")):
        out[name], out[name + "_error"] = _block_mean(ts, np.array(samples[key]), edges)
    T = np.concatenate(pooled["t"]) if pooled["t"] else np.zeros(0)
    tau = np.concatenate(pooled["tau"]) if pooled["tau"] else np.zeros(0)
    for key, name in (("zt", "z_transverse_vs_tau"), ("zp", "z_parallel_vs_tau")):
        z = np.concatenate(pooled[key]) if pooled[key] else np.zeros(0)
        out[name] = _fit_blocks(T, tau, z, edges)
    if per_collision and not wet:
        out["increments"] = _increments(inc, blocks)
    elif per_collision:
        out["increments_by_class"] = _wet_classes(wet_inc, scanner.records(), blocks)
        out["cycles"], table = _wet_cycles(wet_inc, scanner.records(), N, D, eloss, rcrit,
                                           density, k, blocks)
        if keep_cycles:
            out["cycle_table"] = table
    return out


def _wet_cycles(inc, rec, N, D, eloss, rcrit, density, k, blocks):
    """Pieces aggregated into collision cycles, against the theory's ln|det M| of each.

    The rescaling kick multiplies the k-volume of velocity deviations by f^k (E^u lies in
    the kinetic-energy-conserving directions, which the kick map leaves alone apart from
    the factor f): ``kick_term`` = k ln f per kick is removed from the pieces before they
    are summed into cycles (``measured``; ``measured_raw`` keeps it), and the mean excess
    of kick pieces over the others checks it (``kick_check``).  A piece also holds the
    reflections and ruptures of other bridges since the previous core collision: their mean
    growth per event (``event_terms``) is moved to their own cycles
    (:func:`~wetgas.analysis.wet_cycles.reassign_events`); ``by_piece`` gives the cycle
    statistics without that move.
    """
    m = np.array(inc["measured"])
    kick = np.array(inc["kick"], dtype=bool)
    term = k * np.array(inc["ln_f"])
    out = {"pieces": len(m)}
    if len(m) < 2 * blocks:
        return out, {}
    edges = np.linspace(min(inc["time"]), max(inc["time"]) + 1e-9, blocks + 1)
    t = np.array(inc["time"])
    out["kick_check"] = {"kicks": int(kick.sum()),
                         "mean_kick_term": float(term[kick].mean()) if kick.any() else 0.0,
                         "kick_minus_other": (_block_mean(t[kick], m[kick], edges)[0]
                                              - _block_mean(t[~kick], m[~kick], edges)[0])
                         if kick.sum() > 1 else math.nan}
    # its error: the two block means' errors in quadrature
    if kick.sum() > 1:
        e1 = _block_mean(t[kick], m[kick], edges)[1]
        e2 = _block_mean(t[~kick], m[~kick], edges)[1]
        out["kick_check"]["kick_minus_other_error"] = float(math.hypot(e1, e2))
    events = (inc["ev_piece"], inc["ev_i"], inc["ev_j"], inc["ev_rupture"])
    cyc, ev_cyc = wet_cycles.assign_pieces(inc["i"], inc["j"], inc["record"], N, events)
    R = len(rec["time"])
    th = wet_cycles.theory_log_det(rec, D, eloss=eloss, rcrit=rcrit, density=density)
    masks = wet_cycles.cycle_classes(rec, wet=eloss > 0)
    npieces = np.bincount(cyc[cyc >= 0], minlength=R)[:R]
    # cycles whose encounter came before the measurement have pieces missing
    masks = {c: v & (rec["time"] >= t.min()) & (npieces > 0) for c, v in masks.items()}
    # piece groups: capture or core, by the class of its cycle (last: no class)
    code = np.full(R, len(wet_cycles.CYCLE_CLASSES), dtype=np.int64)
    for n_c, c in enumerate(wet_cycles.CYCLE_CLASSES):
        code[masks[c]] = n_c
    group = 2 * np.where(cyc >= 0, code[np.maximum(cyc, 0)], len(wet_cycles.CYCLE_CLASSES))
    group += np.array(inc["record"]) >= 0
    # event kinds: reflections in bound cycles of two free grains (0) or in others (1),
    # ruptures ending a scattering (2) or a bound cycle (3)
    ev_rup = np.array(inc["ev_rupture"], dtype=bool)
    ev_c = np.maximum(ev_cyc, 0)
    ev_bound = (ev_cyc >= 0) & (rec["outcome"][ev_c] == 2)
    ev_free = (ev_cyc >= 0) & masks["bound_free"][ev_c]
    kind = np.where(ev_rup, np.where(ev_bound, 3, 2), np.where(ev_free, 0, 1))
    ra = wet_cycles.reassign_events(m - term, t, cyc, group, inc["ev_piece"], ev_cyc, kind,
                                    R, blocks)
    meas = ra["per_cycle"]
    by_piece = wet_cycles.aggregate(m - term, cyc, R)
    raw = wet_cycles.aggregate(m, cyc, R)
    out.update(wet_cycles.cycle_statistics(rec["time"], meas, th, masks, blocks))
    out["by_piece"] = wet_cycles.cycle_statistics(rec["time"], by_piece, th, masks, blocks)
    out["event_terms"] = {"kinds": list(EVENT_KINDS),
                          "mean_growth": ra["coefficients"],
                          "mean_growth_error": ra["coefficient_errors"],
                          "events": np.bincount(kind, minlength=len(EVENT_KINDS)).tolist(),
                          "foreign_fraction": ra["foreign_fraction"]}
    out["pieces_unassigned"] = int(np.sum(cyc < 0))
    out["sum_pieces"] = float(np.sum(m - term))
    # events of bridges without a record took their a_k out of the pieces, to no cycle
    lost = np.asarray(ra["coefficients"])[kind[ev_cyc < 0]] if len(kind) else np.zeros(0)
    out["sum_cycles_and_unassigned"] = float(meas.sum() + np.sum(ra["corrected_pieces"][cyc < 0])
                                             + lost.sum())
    out["pieces_per_cycle"] = float(np.mean(npieces[npieces > 0])) if np.any(npieces) else 0.0
    table = {"time": rec["time"], "measured": meas, "measured_by_piece": by_piece,
             "measured_raw": raw, "pieces": npieces,
             **{f"theory_{f}": th[f] for f in wet_cycles.THEORY_FORMS},
             "theory_bound": th["theory_bound"], "x_i": th["x_i"], "w": th["w"],
             **{f: rec[f] for f in ("b", "v_rel", "t_free", "t_cycle", "chi", "outcome",
                                    "bridged", "on_bound_pair", "after_bound", "third_hits",
                                    "speed_i", "speed_j", "cos_12")},
             **{f"class_{c}": v for c, v in masks.items()}}
    pieces = {"piece_time": t, "piece_measured": m - term, "piece_kick_term": term,
              "piece_cycle": cyc, "piece_group": group, "piece_record": np.array(inc["record"]),
              "event_piece": np.array(inc["ev_piece"], dtype=np.int64), "event_cycle": ev_cyc,
              "event_kind": kind}
    table |= pieces
    return out, table


#: Kinds of bridge events whose mean growth is moved to their cycle (``event_terms``).
EVENT_KINDS = ("reflection_bound_free", "reflection_other", "rupture_scatter",
               "rupture_bound")
#: Classes of the one collision in a wet piece (``increments_by_class``).
WET_CLASSES = ("capture_free_scatter", "capture_free_bound", "capture_bridged",
               "capture_on_bound_pair", "core_in_bridge", "with_kick")
#: A subset of the free captures: the first cycle of a grain after a bound pair ruptured.
AFTER_BOUND = "capture_free_after_bound"


def _wet_classes(inc, rec, blocks) -> dict:
    """Velocity-space increments of wet pieces by the class of their collision."""
    t, m = np.array(inc["time"]), np.array(inc["measured"])
    r, kick = np.array(inc["record"], dtype=np.int64), np.array(inc["kick"], dtype=bool)
    if len(t) < 2 * blocks:
        return {"collisions": len(t)}
    has = r >= 0
    rr = np.where(has, r, 0)
    bridged = has & (rec["bridged"][rr] > 0)
    onbound = has & (rec["on_bound_pair"][rr] > 0)
    outcome = np.where(has, rec["outcome"][rr], -1)
    after = has & ~bridged & (rec["after_bound"][rr] > 0)
    masks = {"capture_free_scatter": has & ~bridged & (outcome == 1),
             "capture_free_bound": has & ~bridged & (outcome == 2),
             "capture_bridged": bridged & ~onbound, "capture_on_bound_pair": onbound,
             "core_in_bridge": ~has, "with_kick": kick, AFTER_BOUND: after}
    edges = np.linspace(t.min(), t.max() + 1e-9, blocks + 1)
    total = float(m.sum())
    out = {"collisions": len(t), "mean_measured": float(m.mean())}
    for name in (*WET_CLASSES, AFTER_BOUND):
        sel = masks[name] & (~kick if name != "with_kick" else True)
        mean, err = _block_mean(t[sel], m[sel], edges) if sel.sum() > 1 else (math.nan,
                                                                               math.nan)
        out[name] = {"count": int(sel.sum()), "fraction": float(sel.mean()),
                     "mean_increment": mean, "mean_increment_error": err,
                     "share_of_growth": float(m[sel].sum() / total) if total else math.nan}
    return out


def _block_mean(t, y, edges):
    if edges is None or len(y) < 2:
        return math.nan, math.nan
    blk = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(edges) - 2)
    B = len(edges) - 1
    return jackknife(lambda s, c: s / c, [np.bincount(blk, y, B), np.bincount(blk, None, B)
                                          .astype(float)])


def _fit_blocks(t, x, y, edges):
    """Slope/intercept/corr of y on x, jackknife errors over time blocks."""
    slope, icpt, corr = _fit(x, y)
    out = {"slope": slope, "intercept": icpt, "corr": corr}
    if edges is None:
        return out
    blk = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(edges) - 2)
    B = len(edges) - 1
    loo = np.array([_fit(x[blk != b], y[blk != b])[:2] for b in range(B)])
    loo = loo[np.all(np.isfinite(loo), axis=1)]
    if len(loo) >= 2:
        f = math.sqrt((len(loo) - 1) / len(loo))
        out["slope_error"] = float(f * math.sqrt(np.sum((loo[:, 0] - loo[:, 0].mean()) ** 2)))
        out["intercept_error"] = float(f * math.sqrt(np.sum((loo[:, 1] - loo[:, 1].mean())
                                                            ** 2)))
    return out


def _increments(inc, blocks) -> dict:
    t = np.array(inc["time"])
    m, p = np.array(inc["measured"]), np.array(inc["paper"])
    if len(t) < 2 * blocks:
        return {"collisions": len(t)}
    edges = np.linspace(t.min(), t.max() + 1e-9, blocks + 1)
    out = {"collisions": len(t)}
    out["mean_measured"], out["mean_measured_error"] = _block_mean(t, m, edges)
    out["mean_paper"], out["mean_paper_error"] = _block_mean(t, p, edges)
    out["mean_gap"], out["mean_gap_error"] = _block_mean(t, m - p, edges)
    out["measured_vs_paper"] = _fit_blocks(t, p, m, edges)
    pz = np.array(inc["paper_z"])
    out["mean_paper_z"], out["mean_paper_z_error"] = _block_mean(t, pz, edges)
    out["mean_gap_z"], out["mean_gap_z_error"] = _block_mean(t, m - pz, edges)
    out["measured_vs_paper_z"] = _fit_blocks(t, pz, m, edges)
    x, b = np.array(inc["x"]), np.array(inc["b"])
    out["measured_vs_ln_x"] = _fit_blocks(t, np.log(x), m, edges)
    # the gap by quartile of x_i and of b: where it sits
    for name, v in (("x", x), ("b", b)):
        q = np.quantile(v, [0.25, 0.5, 0.75])
        cls = np.searchsorted(q, v)
        out[f"gap_by_{name}_quartile"] = [float(np.mean((m - p)[cls == c])) for c in range(4)]
        out[f"{name}_quartile_edges"] = [float(e) for e in q]
    return out
