"""Collision cycles of a tangent run: measured velocity-space growth against the theory's
ln|det M| of every cycle (issue 11, parts 2 and 3, wet gas).

A *cycle* (the paper's collision cycle) starts at an encounter (dry: a core collision; wet:
the capture of two grains, i.e. their contact forming a bridge) and ends at the rupture of
that pair's bridge.  :func:`wetgas.analysis.manifold.measure_manifold` with
``per_collision=True`` runs one core collision per piece and measures, piece by piece, the
growth of the velocity-space volume of E^u (``increment``).  :func:`assign_pieces` gives
every piece to the cycle of its one core collision: a capture starts its own cycle, a core
inside a bridge belongs to the open cycle of that pair (the latest capture of the pair).
The increments of a cycle's pieces add up to the cycle's measured growth (a bound cycle
collects its capture and all the cores inside its bridge; a capture by a third grain on
one of its grains starts a cycle of its own, as in the paper's T_5 picture).  A piece also
holds the reflections at r_crit and ruptures of other bridges since the previous core
collision; :func:`reassign_events` fits their mean growth per kind of event and moves it
to their own cycles (the totals are unchanged).  The rescaling thermostat's share, k ln f
per kick, is removed by the caller (:func:`wetgas.analysis.manifold.measure_manifold`).

For the same cycle :func:`theory_log_det` evaluates the theory's own ln|det M| with the
cycle's logged b, v_i, x_i = v_i t_free and, for bound cycles, t_3 (capture to rupture)
and the deflection chi:

* scattering (theory: w > w_crit(b)): Eq. (DetM)
  ln(x_i |theta_b|) + (D - 2) [c_eps ln eps_v + ln((x_i / b) |sin theta|)],
  theta, theta_b of the binary orbit (:func:`wetgas.models.orbits.scattering_quantities`),
  and its exact form ln|det M'| (:func:`wetgas.theory.deviation.det_deviation`);
* bound (w < w_crit(b)): Eq. (DetM) with Eq. (ThBoundApprox), theta_b = v_i t_3 / sigma^2:
  ln(x_i v_i t_3) + (D - 2) ln((x_i / b) |sin chi|); and the same with ln t_3 replaced by
  the theory's <ln t_3 | V> = -ln k(V) - gamma_E for the pair's own centre-of-mass speed V
  (kinetic rate k of :func:`wetgas.theory.kse.bound_pair_collision_rate`), which isolates
  the measured t_3 law from the rest.

The theory classifies a cycle by its (b, w) as a binary pair would; the engine's outcome
can differ where a third grain took part (captures on bridged grains), and such cycles
are counted (``theory_class_mismatch``).

Units: sigma = m = 1; lengths in sigma, times in the simulation's units; v_loss from
E_loss = m v_loss^2 / 4.
"""

from __future__ import annotations

import math

import numpy as np

from wetgas.analysis.ensemble import OUTCOME_BOUND, OUTCOME_SCATTER, jackknife
from wetgas.errors import ParameterError, check_dimension, check_range
from wetgas.models import orbits
from wetgas.models.bridge import square_well
from wetgas.theory.deviation import det_deviation
from wetgas.theory.kse import bound_pair_collision_rate

#: Cycle classes of :func:`cycle_statistics` (the first five partition the closed cycles).
CYCLE_CLASSES = ("scatter_free", "bound_free", "bridged_scatter", "bridged_bound",
                 "dry")
#: Subsets reported besides the partition.
CYCLE_SUBSETS = ("bridged", "on_bound_pair", "after_bound", "bound")
#: Theory columns of :func:`theory_log_det`.
THEORY_FORMS = ("leading", "exact", "leading_t3_theory")


def assign_pieces(i, j, record, n: int, events=None):
    """The cycle (encounter record) of every piece, and of the bridges' own events.

    Parameters
    ----------
    i, j : array_like of int, shape (P,)
        The grains of each piece's one core collision (order as the log gives them).
    record : array_like of int, shape (P,)
        The encounter record the piece's collision started (a capture, or a dry core
        collision), -1 for a core inside an existing bridge.
    n : int
        Number of grains.
    events : tuple of arrays, optional
        ``(piece, i, j, rupture)``, shape (E,) each, in log order: the reflections at
        r_crit (``rupture`` False) and ruptures that happened in each piece before its core
        collision.

    Returns
    -------
    piece_cycle : ndarray of int, shape (P,)
        Record index of the cycle each piece belongs to; -1 for cores inside a bridge
        whose capture is not among the records (bridges open before the log started).
    event_cycle : ndarray of int, shape (E,)
        Only with ``events``: the cycle of each event's pair (-1 as above).
    """
    i, j = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
    record = np.asarray(record, dtype=np.int64)
    if not (i.shape == j.shape == record.shape):
        raise ParameterError("i, j, record", (i.shape, j.shape, record.shape), "one shape")
    if i.size and (min(i.min(), j.min()) < 0 or max(i.max(), j.max()) >= n):
        raise ParameterError("i, j", (int(min(i.min(), j.min())), int(max(i.max(), j.max()))),
                             f"grain indices in [0, {n})")
    if events is None:
        ep = np.zeros(0, dtype=np.int64)
        ei = ej = ep
        eu = np.zeros(0, dtype=bool)
    else:
        ep, ei, ej = (np.asarray(a, dtype=np.int64) for a in events[:3])
        eu = np.asarray(events[3], dtype=bool)
        if np.any(np.diff(ep) < 0):
            raise ParameterError("events.piece", "decreasing", "events in log order")
    open_cycle = {}  # pair -> record of its open bridge's capture
    out = np.full(i.shape, -1, dtype=np.int64)
    ev_out = np.full(ep.shape, -1, dtype=np.int64)
    e = 0
    for p in range(i.size):
        while e < ep.size and ep[e] == p:
            key = (min(ei[e], ej[e]), max(ei[e], ej[e]))
            ev_out[e] = open_cycle.pop(key, -1) if eu[e] else open_cycle.get(key, -1)
            e += 1
        key = (min(i[p], j[p]), max(i[p], j[p]))
        if record[p] >= 0:
            open_cycle[key] = int(record[p])
            out[p] = record[p]
        else:
            out[p] = open_cycle.get(key, -1)
    return (out, ev_out) if events is not None else out


def reassign_events(measured, time, piece_cycle, piece_group, event_piece, event_cycle,
                    event_kind, ncycles: int, blocks: int = 10) -> dict:
    """Move the mean growth of bridge events from the piece they fell in to their cycle.

    A piece runs from one core collision to the next, and the reflections at r_crit and
    ruptures of *other* pairs in between fall into it.  A linear model of the piece
    increments, one mean per piece group (capture or core, by class of its cycle) plus
    a_k per foreign event of kind k, gives the mean growth a_k of each kind of event;
    a_k is then subtracted from the piece it fell in and added to the cycle of its pair.
    The total is unchanged.

    Parameters
    ----------
    measured, time : array_like, shape (P,)
        Piece increments and times.
    piece_cycle : array_like of int, shape (P,)
        :func:`assign_pieces`.
    piece_group : array_like of int, shape (P,)
        Group code of each piece (0 .. G-1).
    event_piece, event_cycle, event_kind : array_like of int, shape (E,)
        The piece each event fell in, its pair's cycle (-1: unknown) and its kind
        (0 .. K-1).
    ncycles : int
    blocks : int
        Time blocks of the pieces for the jackknife errors of a_k.

    Returns
    -------
    dict
        ``coefficients`` a_k and ``coefficient_errors``, ``foreign_fraction`` (events
        outside their cycle's pieces), ``per_cycle`` (shape (ncycles,)) the reassigned
        cycle sums.
    """
    m = np.asarray(measured, dtype=float)
    pc = np.asarray(piece_cycle, dtype=np.int64)
    g = np.asarray(piece_group, dtype=np.int64)
    ep, ec = np.asarray(event_piece, dtype=np.int64), np.asarray(event_cycle, dtype=np.int64)
    ek = np.asarray(event_kind, dtype=np.int64)
    P, G = m.size, int(g.max()) + 1 if m.size else 0
    K = int(ek.max()) + 1 if ek.size else 0
    foreign = (ec != pc[ep]) | (ec < 0)
    counts = np.zeros((P, K))
    np.add.at(counts, (ep[foreign], ek[foreign]), 1.0)
    X = np.hstack([np.eye(G)[g], counts])
    keep = np.flatnonzero(X.any(axis=0))  # groups or kinds that never occur

    def solve(rows):
        sol = np.zeros(G + K)
        sol[keep] = np.linalg.lstsq(X[np.ix_(rows, keep)], m[rows], rcond=None)[0]
        return sol[G:]

    a = solve(np.ones(P, dtype=bool))
    edges = np.linspace(np.min(time), np.max(time) + 1e-9, blocks + 1)
    blk = np.clip(np.searchsorted(edges, time, side="right") - 1, 0, blocks - 1)
    loo = np.array([solve(blk != b) for b in range(blocks)])
    err = np.sqrt((blocks - 1) / blocks * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))
    corrected = m - counts @ a
    per = aggregate(corrected, pc, ncycles)
    mine = foreign & (ec >= 0)
    per += np.bincount(ec[mine], weights=a[ek[mine]], minlength=int(ncycles))[:int(ncycles)]
    return {"coefficients": a.tolist(), "coefficient_errors": err.tolist(),
            "foreign_fraction": float(foreign.mean()) if foreign.size else 0.0,
            "per_cycle": per, "corrected_pieces": corrected}


def aggregate(values, cycle, ncycles: int) -> np.ndarray:
    """Sum of the pieces' ``values`` per cycle (shape (ncycles,)); pieces with cycle -1 are
    left out (their sum is ``values[cycle < 0].sum()``)."""
    values, cycle = np.asarray(values, dtype=float), np.asarray(cycle, dtype=np.int64)
    ok = cycle >= 0
    return np.bincount(cycle[ok], weights=values[ok], minlength=int(ncycles))[:int(ncycles)]


def theory_log_det(records: dict, dim: int, *, eloss: float, rcrit: float,
                   density: float | None = None, c_eps: float = 1.0) -> dict:
    """The theory's ln|det M| of every encounter record, with its logged parameters.

    Parameters
    ----------
    records : dict of arrays
        :meth:`~wetgas.analysis.ensemble.EncounterScanner.records` (keys ``b``,
        ``v_rel``, ``t_free``, ``t_cycle``, ``chi``, ``speed_i``, ``speed_j``, ``cos_12``).
    dim : int
        D (2 or 3).
    eloss : float
        E_loss in the simulation's energy units (0: dry hard spheres, every cycle
        scatters).
    rcrit : float
        Rupture distance of the engine's square well, sigma.
    density : float, optional
        n sigma^D, needed for ``leading_t3_theory`` (NaN there without it).
    c_eps : float
        Coefficient of (D - 2) ln eps_v (1: derived; 0.5: the paper's).

    Returns
    -------
    dict of ndarray, shape (R,)
        ``leading`` (Eq. DetM with the logged t_3 for bound cycles), ``exact``
        (ln|det M'| for scattering cycles, equal to ``leading`` for bound ones),
        ``leading_t3_theory`` (bound: <ln t_3 | V> of the kinetic rate instead of ln t_3;
        scattering: as ``leading``), ``theory_bound`` (bool: the binary theory binds
        (b, w)), ``x_i`` and ``w``.  NaN where t_free is not finite, b = 0 in D > 2, or
        (bound) the cycle is still open.
    """
    D = check_dimension(dim)
    check_range("eloss", eloss, 0.0)
    b = np.asarray(records["b"], dtype=float)
    v = np.asarray(records["v_rel"], dtype=float)
    tf = np.asarray(records["t_free"], dtype=float)
    x = v * tf
    R = b.size
    ok = np.isfinite(x) & (x > 0) & (b < 1.0) & ((b > 0) | (D == 2))
    if eloss > 0:
        model = square_well(rcrit)
        w = v / (2.0 * math.sqrt(eloss))
        bound = np.zeros(R, dtype=bool)
        bound[ok] = orbits.is_bound(model, b[ok], w[ok])
    else:
        model, w, bound = None, np.full(R, np.inf), np.zeros(R, dtype=bool)
    lead = np.full(R, np.nan)
    exact = np.full(R, np.nan)
    sc = ok & ~bound
    if np.any(sc):
        if model is None:
            th = math.pi - 2.0 * np.arcsin(b[sc])
            thb = -2.0 / np.sqrt(1.0 - b[sc] ** 2)
        else:
            q = orbits.scattering_quantities(model, b[sc], w[sc])
            th, thb = q.theta, q.dtheta_db
        with np.errstate(divide="ignore", invalid="ignore"):
            eps_v = np.where(np.isinf(w[sc]), 1.0, np.sqrt(1.0 - 1.0 / w[sc] ** 2))
            lead[sc] = np.log(x[sc] * np.abs(thb))
            if D > 2:
                lead[sc] += (D - 2) * (c_eps * np.log(eps_v)
                                       + np.log(x[sc] / b[sc] * np.abs(np.sin(th))))
        exact[sc] = np.log(np.abs(det_deviation(th, thb, b[sc], w[sc], x[sc], D)))
    bd = ok & bound
    t3 = np.asarray(records["t_cycle"], dtype=float)
    closed = bd & (t3 > 0)
    lead_t3 = lead.copy()
    if np.any(closed):
        rest = np.log(x[closed] * v[closed])
        if D > 2:
            chi = np.asarray(records["chi"], dtype=float)[closed]
            rest = rest + (D - 2) * np.log(x[closed] / b[closed] * np.abs(np.sin(chi)))
        lead[closed] = rest + np.log(t3[closed])
        if density is not None:
            si, sj = records["speed_i"][closed], records["speed_j"][closed]
            c12 = records["cos_12"][closed]
            V = 0.5 * np.sqrt(np.maximum(si * si + sj * sj + 2.0 * si * sj * c12, 0.0))
            # the rate is in sqrt(T/m)/sigma; the run's T sets the unit (T = 1 here)
            k = bound_pair_collision_rate(D, density, V)
            lead_t3[closed] = rest - np.log(k) - np.euler_gamma
    exact[closed] = lead[closed]
    if density is None:
        lead_t3[bd] = np.nan
    return {"leading": lead, "exact": exact, "leading_t3_theory": lead_t3,
            "theory_bound": bound, "x_i": x, "w": w}


def cycle_classes(records: dict, wet: bool) -> dict:
    """Boolean masks of the cycle classes (:data:`CYCLE_CLASSES`, :data:`CYCLE_SUBSETS`)
    over the encounter records; open cycles (no rupture yet) are in none."""
    out = np.asarray(records["outcome"])
    # a bound outcome is set at the first reflection: closed only once it ruptured
    closed = (out == OUTCOME_SCATTER) | ((out == OUTCOME_BOUND)
                                        & (np.asarray(records["t_cycle"]) > 0))
    if not wet:
        z = np.zeros(out.shape, dtype=bool)
        m = {c: z for c in CYCLE_CLASSES} | {s: z for s in CYCLE_SUBSETS}
        m["dry"] = closed
        return m
    bridged = closed & (np.asarray(records["bridged"]) > 0)
    bnd = closed & (out == OUTCOME_BOUND)
    sca = closed & (out == OUTCOME_SCATTER)
    return {"scatter_free": sca & ~bridged, "bound_free": bnd & ~bridged,
            "bridged_scatter": sca & bridged, "bridged_bound": bnd & bridged,
            "dry": np.zeros(out.shape, dtype=bool), "bridged": bridged,
            "on_bound_pair": closed & (np.asarray(records["on_bound_pair"]) > 0),
            "after_bound": closed & ~bridged & (np.asarray(records["after_bound"]) > 0),
            "bound": bnd}


def _fit(x, y):
    if len(x) < 3 or np.std(x) == 0:
        return math.nan, math.nan
    a, c = np.polyfit(x, y, 1)
    return float(a), float(c)


def cycle_statistics(time, measured, theory: dict, masks: dict, blocks: int = 10) -> dict:
    """Measured growth against the theory's ln|det M|, cycle by cycle, by class.

    Parameters
    ----------
    time : array_like, shape (R,)
        Time of each cycle's encounter (for the time blocks).
    measured : array_like, shape (R,)
        Measured velocity-space growth of each cycle (sum of its pieces).
    theory : dict
        :func:`theory_log_det` of the same records.
    masks : dict
        :func:`cycle_classes`.
    blocks : int
        Time blocks for the jackknife errors.

    Returns
    -------
    dict
        Per class (``CYCLE_CLASSES`` with any cycle, and ``CYCLE_SUBSETS``): ``count``,
        ``fraction`` (of the closed cycles with a finite theory value), ``mean_measured``,
        ``mean_<form>``, ``mean_gap_<form>`` (measured - theory) with ``_error``, and
        ``slope_<form>`` (least squares of measured on theory) with a jackknife
        ``_error``; ``share_gap_<form>``: the class's part of the mean gap over all cycles.
        At the top: ``cycles``, ``mean_measured``, ``mean_<form>``, ``mean_gap_<form>``
        with errors, over every closed cycle.
    """
    t = np.asarray(time, dtype=float)
    m = np.asarray(measured, dtype=float)
    check_range("blocks", blocks, 2)
    good = np.isfinite(theory["leading"]) & np.isfinite(m)
    closed = np.zeros(t.shape, dtype=bool)
    for c in CYCLE_CLASSES:
        closed |= masks[c]
    use = closed & good
    if use.sum() < 2 * blocks:
        return {"cycles": int(use.sum())}
    edges = np.linspace(t[use].min(), t[use].max() + 1e-9, blocks + 1)
    blk = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, blocks - 1)
    n_all = np.bincount(blk[use], minlength=blocks).astype(float)

    def mean(sel, y):
        return jackknife(lambda s, c: s / c if c > 0 else math.nan,
                         [np.bincount(blk[sel], y[sel], blocks),
                          np.bincount(blk[sel], None, blocks).astype(float)])

    def share(sel, y):  # sum over the class / number of all cycles
        return jackknife(lambda s, c: s / c, [np.bincount(blk[sel], y[sel], blocks), n_all])

    out = {"cycles": int(use.sum()), "theory_class_mismatch": int(np.sum(
        use & (theory["theory_bound"] != (masks["bridged_bound"] | masks["bound_free"])))),
           "mean_measured": mean(use, m)}
    for f in THEORY_FORMS:
        th = theory[f]
        ok = use & np.isfinite(th)
        out[f"mean_{f}"] = mean(ok, th)
        out[f"mean_gap_{f}"] = mean(ok, m - th)
    for c in (*CYCLE_CLASSES, *CYCLE_SUBSETS):
        sel = masks[c] & use
        if sel.sum() < 2:
            continue
        r = {"count": int(sel.sum()), "fraction": float(sel.sum() / use.sum()),
             "mean_measured": mean(sel, m),
             "theory_bound_fraction": float(np.mean(theory["theory_bound"][sel]))}
        for f in THEORY_FORMS:
            th = theory[f]
            s = sel & np.isfinite(th)
            if s.sum() < 2:
                continue
            r[f"mean_{f}"] = mean(s, th)
            r[f"mean_gap_{f}"] = mean(s, m - th)
            r[f"share_gap_{f}"] = share(s, m - th)
            slope = _fit(th[s], m[s])[0]
            loo = np.array([_fit(th[s & (blk != k)], m[s & (blk != k)])[0]
                            for k in range(blocks)])
            loo = loo[np.isfinite(loo)]
            err = (math.sqrt((len(loo) - 1) / len(loo) * np.sum((loo - loo.mean()) ** 2))
                   if len(loo) >= 2 else math.nan)
            r[f"slope_{f}"] = (slope, err)
        out[c] = r
    return out
