"""The collision ensemble measured from event logs: what the paper's Eq. (average) assumes.

An *encounter* is the event that starts a collision cycle: a core collision in the dry
gas, a capture (contact of two unbridged grains, which forms a bridge) in the wet gas.
At every encounter :class:`EncounterScanner` records, from the engine's event log
(:meth:`wetgas.sim.engine.Simulation.event_log`):

* the impact parameter b = |n x g_hat| (n the contact normal, g = v_i - v_j before),
  the relative speed v_i = |g|, both speeds and the cosine of the angle between v_1, v_2;
* t_free = t - max(t_last,i, t_last,j), with t_last the particle's last velocity change
  (its previous core, capture, reflection, step or rupture): the free flight both grains
  have had in common, the paper's t_free, and x_i = v_i t_free;
* each grain's own free time tau (time since its own last velocity change);
* the cycle's outcome: dry cycles end at once; a wet cycle ends at the rupture of its
  bridge and is *bound* if the bridge reflected the pair at r_crit at least once,
  *scattering* otherwise; its duration, and the deflection chi of the relative velocity
  between the encounter and the end of the cycle;
* whether a grain was already bridged to another grain (captures on bridged grains),
  whether one of them was part of a bound pair at that moment (the paper's T_5: a third
  grain hits a bound pair) and, for each bound cycle, how many such hits it took;
* recollisions: the pair met at the previous encounter of one of the two grains
  (``direct``: of both);
* ``after_bound``: the last cycle that ended for one of the grains was bound (the first
  cycle after the rupture of a bound pair).

Consecutive encounters of the same grain give the correlation of its free times, of
its impact parameters and the mean v_hat_k . v_hat_(k+1) of its directions of flight.

Units: sigma = m = 1; speeds in the simulation's units; x_i is reported over the lab
mean free path l = <|v|> / nu (nu encounters per grain per unit time).
"""

from __future__ import annotations

import math

import numpy as np

from wetgas._jit import jit
from wetgas.errors import ParameterError
from wetgas.sim.engine import EVENT_KINDS

KIND_CODES = {name: code for code, name in EVENT_KINDS.items()}
_CORE, _CAPTURE = KIND_CODES["core"], KIND_CODES["capture"]
_REFLECT, _RUPTURE = KIND_CODES["reflection"], KIND_CODES["rupture"]

#: Float fields of one encounter record, in order.
FLOAT_FIELDS = ("time", "b", "v_rel", "speed_i", "speed_j", "cos_12", "t_free", "tau_i",
                "tau_j", "chi", "t_cycle", "v_rel_final")
#: Integer fields of one encounter record, in order.
INT_FIELDS = ("i", "j", "recollision", "bridged", "outcome", "third_hits", "on_bound_pair",
              "after_bound")
#: Values of the ``outcome`` field.
OUTCOME_OPEN, OUTCOME_SCATTER, OUTCOME_BOUND = 0, 1, 2
#: Fields of one consecutive-encounter pair of a grain.
PAIR_FIELDS = ("time", "tau_prev", "tau_next", "b_prev", "b_next", "dot_vhat")

_NF, _NI = len(FLOAT_FIELDS), len(INT_FIELDS)
_GX = _NF  # columns _NF.._NF+2 of the float records hold g = v_i - v_j at the encounter
_MAXB = 16  # bridges per grain the scanner tracks (kissing bounds are 6 and 13)


def kind_codes(kinds) -> np.ndarray:
    """Integer codes of an event log's ``kind`` array (str names of EVENT_KINDS)."""
    kinds = np.asarray(kinds)
    out = np.full(kinds.shape, -1, dtype=np.int64)
    for name, code in KIND_CODES.items():
        out[kinds == name] = code
    if np.any(out < 0):
        bad = kinds[out < 0][0]
        raise ParameterError("kind", bad, "one of " + ", ".join(KIND_CODES))
    return out


@jit
def _norm(a):
    s = 0.0
    for d in range(a.shape[0]):
        s += a[d] * a[d]
    return math.sqrt(s)


@jit
def _find(partners, nb, p, q):
    for s in range(nb[p]):
        if partners[p, s] == q:
            return s
    return -1


@jit
def _drop(partners, pcyc, nb, p, s):
    last = nb[p] - 1
    partners[p, s] = partners[p, last]
    pcyc[p, s] = pcyc[p, last]
    nb[p] = last


@jit
def _scan_kernel(kind, t, ii, jj, nrm, vib, vjb, via, vja, enc_code, wet,
                 tlast, partner, ptau, pb, pvhat, partners, pcyc, nb, lastbound,
                 recf, reci, nrec, pairs, npair):
    """One pass over a log chunk; returns (nrec, npair, status) (status 1: too many bonds)."""
    D = nrm.shape[1]
    g = np.empty(D)
    for e in range(kind.shape[0]):
        k, i, j, te = kind[e], ii[e], jj[e], t[e]
        if k == enc_code:
            r = nrec
            nrec += 1
            gn = 0.0
            for d in range(D):
                g[d] = vib[e, d] - vjb[e, d]
                gn += g[d] * g[d]
            gn = math.sqrt(gn)
            c = 0.0
            for d in range(D):
                c += nrm[e, d] * g[d]
            c = c / gn if gn > 0.0 else 0.0
            si, sj = _norm(vib[e]), _norm(vjb[e])
            c12 = 0.0
            for d in range(D):
                c12 += vib[e, d] * vjb[e, d]
            recf[r, 0] = te
            recf[r, 1] = math.sqrt(max(0.0, 1.0 - c * c))
            recf[r, 2] = gn
            recf[r, 3] = si
            recf[r, 4] = sj
            recf[r, 5] = c12 / (si * sj) if si * sj > 0.0 else 0.0
            # inf (left out of the statistics) unless both grains have a past in the log
            recf[r, 6] = te - max(tlast[i], tlast[j]) if min(tlast[i], tlast[j]) > -np.inf \
                else np.inf
            recf[r, 7] = te - tlast[i]
            recf[r, 8] = te - tlast[j]
            for d in range(D):
                recf[r, _GX + d] = g[d]
            reci[r, 0] = i
            reci[r, 1] = j
            rc = 0
            if partner[i] == j:
                rc += 1
            if partner[j] == i:
                rc += 1
            reci[r, 2] = rc
            reci[r, 3] = nb[i] + nb[j]
            onb = 0
            for p in (i, j):
                for s in range(nb[p]):
                    q = pcyc[p, s]
                    if q >= 0 and reci[q, 4] == 2:
                        reci[q, 5] += 1
                        onb = 1
            reci[r, 6] = onb
            reci[r, 7] = 1 if lastbound[i] or lastbound[j] else 0
            # consecutive encounters of each grain
            for p, tau, vb in ((i, recf[r, 7], vib[e]), (j, recf[r, 8], vjb[e])):
                sp = _norm(vb)
                if partner[p] >= 0 and math.isfinite(ptau[p]) and math.isfinite(tau):
                    dot = 0.0
                    for d in range(D):
                        dot += pvhat[p, d] * vb[d]
                    pairs[npair, 0] = te
                    pairs[npair, 1] = ptau[p]
                    pairs[npair, 2] = tau
                    pairs[npair, 3] = pb[p]
                    pairs[npair, 4] = recf[r, 1]
                    pairs[npair, 5] = dot / sp if sp > 0.0 else 0.0
                    npair += 1
                ptau[p] = tau
                pb[p] = recf[r, 1]
                for d in range(D):
                    pvhat[p, d] = vb[d] / sp if sp > 0.0 else 0.0
            partner[i] = j
            partner[j] = i
            if wet:
                reci[r, 4] = 0
                for p, q in ((i, j), (j, i)):
                    if nb[p] >= partners.shape[1]:
                        return nrec, npair, 1
                    partners[p, nb[p]] = q
                    pcyc[p, nb[p]] = r
                    nb[p] += 1
            else:
                reci[r, 4] = 1
                gf = 0.0
                dot = 0.0
                for d in range(D):
                    gd = via[e, d] - vja[e, d]
                    gf += gd * gd
                    dot += gd * g[d]
                gf = math.sqrt(gf)
                recf[r, 11] = gf
                cc = dot / (gf * gn) if gf * gn > 0.0 else 1.0
                recf[r, 9] = math.acos(min(1.0, max(-1.0, cc)))
        elif wet and (k == _REFLECT or k == _RUPTURE):
            s = _find(partners, nb, i, j)
            q = pcyc[i, s] if s >= 0 else -1
            if k == _REFLECT:
                if q >= 0:
                    reci[q, 4] = 2
            else:
                if q >= 0:
                    if reci[q, 4] == 0:
                        reci[q, 4] = 1
                    lastbound[i] = reci[q, 4] == 2
                    lastbound[j] = reci[q, 4] == 2
                    recf[q, 10] = te - recf[q, 0]
                    gf = 0.0
                    dot = 0.0
                    gn = 0.0
                    for d in range(D):
                        gd = via[e, d] - vja[e, d]
                        gf += gd * gd
                        dot += gd * recf[q, _GX + d]
                        gn += recf[q, _GX + d] ** 2
                    gf = math.sqrt(gf)
                    gn = math.sqrt(gn)
                    recf[q, 11] = gf
                    cc = dot / (gf * gn) if gf * gn > 0.0 else 1.0
                    recf[q, 9] = math.acos(min(1.0, max(-1.0, cc)))
                if s >= 0:
                    _drop(partners, pcyc, nb, i, s)
                s2 = _find(partners, nb, j, i)
                if s2 >= 0:
                    _drop(partners, pcyc, nb, j, s2)
        tlast[i] = te
        tlast[j] = te
    return nrec, npair, 0


class EncounterScanner:
    """Streams event-log chunks of one run into encounter records.

    Parameters
    ----------
    n : int
        Number of grains.
    dim : int
        Dimension D (2 or 3).
    wet : bool
        Encounters are captures (True) or core collisions (False).
    bonds : array_like, shape (K, 2), optional
        Bridges open when the log starts (``SimState.bonds``); their cycles have no
        record, but captures on their grains count as captures on bridged grains.

    Notes
    -----
    Grains start with no past (t_last = -inf): encounters before both grains have had a
    velocity change in the log have t_free = inf and are left out of every statistic that
    needs t_free; so are the consecutive-encounter pairs before a grain's second encounter.
    """

    def __init__(self, n: int, dim: int, wet: bool, bonds=None):
        if int(n) < 2:
            raise ParameterError("n", n, "N >= 2")
        if dim not in (2, 3):
            raise ParameterError("dim", dim, "2 or 3")
        self.n, self.dim, self.wet = int(n), int(dim), bool(wet)
        self._tlast = np.full(n, -np.inf)
        self._partner = np.full(n, -1, dtype=np.int64)
        self._ptau = np.full(n, np.nan)
        self._pb = np.zeros(n)
        self._pvhat = np.zeros((n, dim))
        self._partners = np.full((n, _MAXB), -1, dtype=np.int64)
        self._pcyc = np.full((n, _MAXB), -1, dtype=np.int64)
        self._nb = np.zeros(n, dtype=np.int64)
        self._lastbound = np.zeros(n, dtype=np.bool_)
        for a, c in np.asarray(bonds if bonds is not None else np.zeros((0, 2)),
                               dtype=np.int64).reshape(-1, 2):
            for p, q in ((a, c), (c, a)):
                self._partners[p, self._nb[p]] = q
                self._nb[p] += 1
        self._recf = np.zeros((1024, _NF + dim))
        self._reci = np.zeros((1024, _NI), dtype=np.int64)
        self._pairs = np.zeros((2048, len(PAIR_FIELDS)))
        self.nrec = 0
        self.npair = 0
        self.t_first = math.inf
        self.t_last = -math.inf

    def add(self, log: dict) -> None:
        """Scan one event-log chunk (the dict of :meth:`.Simulation.event_log`), in order."""
        kind = kind_codes(log["kind"])
        if kind.size == 0:
            return
        t = np.ascontiguousarray(log["time"], dtype=float)
        if np.any(np.diff(t) < 0) or t[0] < self.t_last:
            raise ParameterError("log.time", "decreasing", "event times in order")
        enc = _CAPTURE if self.wet else _CORE
        m = int(np.sum(kind == enc))
        self._grow(m)
        D = self.dim
        arrs = [np.ascontiguousarray(log[k], dtype=float)[:, :D]
                for k in ("normal", "vi_before", "vj_before", "vi_after", "vj_after")]
        ii = np.ascontiguousarray(log["i"], dtype=np.int64)
        jj = np.ascontiguousarray(log["j"], dtype=np.int64)
        nrec, npair, status = _scan_kernel(
            kind, t, ii, jj, *[np.ascontiguousarray(a) for a in arrs], enc, self.wet,
            self._tlast, self._partner, self._ptau, self._pb, self._pvhat, self._partners,
            self._pcyc, self._nb, self._lastbound, self._recf, self._reci, self.nrec,
            self._pairs, self.npair)
        if status:
            raise ParameterError("bridges per grain", f"> {_MAXB}", "at most 16 bridges")
        self.nrec, self.npair = int(nrec), int(npair)
        self.t_first = min(self.t_first, float(t[0]))
        self.t_last = float(t[-1])

    def _grow(self, m):
        need = self.nrec + m
        if need > self._recf.shape[0]:
            cap = max(need, 2 * self._recf.shape[0])
            self._recf = np.concatenate([self._recf, np.zeros((cap - self._recf.shape[0],
                                                                self._recf.shape[1]))])
            self._reci = np.concatenate([self._reci, np.zeros((cap - self._reci.shape[0],
                                                                _NI), dtype=np.int64)])
        need = self.npair + 2 * m
        if need > self._pairs.shape[0]:
            cap = max(need, 2 * self._pairs.shape[0])
            self._pairs = np.concatenate([self._pairs, np.zeros((cap - self._pairs.shape[0],
                                                                  len(PAIR_FIELDS)))])

    def records(self, start: int = 0) -> dict:
        """The encounter records so far (from record ``start`` on): dict of arrays, keys
        FLOAT_FIELDS + INT_FIELDS.

        ``t_free``, ``tau_i``, ``tau_j`` are inf where a grain had no past in the log;
        ``chi``, ``t_cycle``, ``v_rel_final`` are 0 for cycles still open
        (``outcome`` 0).  ``outcome`` is 1 for every dry encounter.
        """
        r = slice(start, self.nrec)
        out = {name: self._recf[r, k].copy() for k, name in enumerate(FLOAT_FIELDS)}
        out.update({name: self._reci[r, k].copy() for k, name in enumerate(INT_FIELDS)})
        return out

    def consecutive_pairs(self) -> dict:
        """Consecutive encounters of the same grain: dict of arrays, keys PAIR_FIELDS."""
        return {name: self._pairs[:self.npair, k].copy() for k, name in enumerate(PAIR_FIELDS)}


def scan_log(log: dict, n: int, dim: int, wet: bool, bonds=None) -> EncounterScanner:
    """Scan one whole event log (see :class:`EncounterScanner`)."""
    sc = EncounterScanner(n, dim, wet, bonds)
    sc.add(log)
    return sc


# -- statistics ----------------------------------------------------------------------------
def _block_index(times, edges):
    return np.clip(np.searchsorted(edges, times, side="right") - 1, 0, len(edges) - 2)


def jackknife(stat, block_values: list[np.ndarray]):
    """Value and jackknife error of ``stat`` over blocks.

    Parameters
    ----------
    stat : callable
        ``stat(*sums)`` of per-quantity totals (floats) -> float.
    block_values : list of ndarray, shape (B,) each
        Per-block totals of each quantity.

    Returns
    -------
    (value, error) : floats (error NaN with fewer than 2 blocks)
    """
    sums = [np.asarray(v, dtype=float) for v in block_values]
    B = len(sums[0])
    tot = [s.sum() for s in sums]
    value = float(stat(*tot))
    if B < 2:
        return value, math.nan
    loo = np.array([stat(*[T - s[k] for T, s in zip(tot, sums, strict=True)]) for k in range(B)])
    loo = loo[np.isfinite(loo)]
    if len(loo) < 2:
        return value, math.nan
    return value, float(math.sqrt((len(loo) - 1) / len(loo) * np.sum((loo - loo.mean()) ** 2)))


def _corr_stat(n, sx, sy, sxx, syy, sxy):
    cov = sxy / n - sx * sy / n**2
    vx, vy = sxx / n - (sx / n) ** 2, syy / n - (sy / n) ** 2
    return cov / math.sqrt(vx * vy) if vx > 0 and vy > 0 else math.nan


def ensemble_statistics(scanner: EncounterScanner, mean_speed: float, duration: float,
                        block_edges, block_speeds=None) -> dict:
    """Means with block (jackknife) errors of the measured collision ensemble.

    Only encounters inside [block_edges[0], block_edges[-1]] count (the scanner may
    have seen a warm-up before).

    Parameters
    ----------
    scanner : EncounterScanner
        After all chunks of the measurement have been added.
    mean_speed : float
        Time-averaged grain speed <|v|> over the measurement.
    duration : float
        Length of the measurement in time (the encounter rate is counted over it).
    block_edges : array_like, shape (B + 1,)
        Time edges of the B blocks (contiguous, covering the measurement).
    block_speeds : array_like, shape (B,), optional
        <|v|> per block (default: ``mean_speed`` in every block).

    Returns
    -------
    dict
        ``encounters`` (with a finite t_free), ``encounter_rate`` nu (per grain),
        ``mean_free_path`` l = <|v|>/nu, ``mean_xi_over_l``, ``mean_ln_xi_over_l``,
        ``mean_free_time_nu`` (<tau> nu, 1 for a Poisson stream), ``mean_b``, ``mean_v_rel``
        each with ``_error``; ``recollision_fraction`` (+ error, ``direct``),
        ``consecutive_correlations`` and, for the wet gas, ``wet`` (cycle classes, binding
        of free and bridged captures, third-grain hits, and the x_i moments over captures
        of two free grains, ``mean_xi_over_l_free``, ``mean_ln_xi_over_l_free``).
    """
    rec = scanner.records()
    edges = np.asarray(block_edges, dtype=float)
    B = len(edges) - 1
    if B < 1 or np.any(np.diff(edges) <= 0):
        raise ParameterError("block_edges", edges.tolist()[:4], "increasing, >= 2 edges")
    dt_blocks = np.diff(edges)
    spd = (np.full(B, mean_speed) if block_speeds is None
           else np.asarray(block_speeds, dtype=float))
    N = scanner.n
    inside = (rec["time"] >= edges[0]) & (rec["time"] <= edges[-1])
    rec = {k: a[inside] for k, a in rec.items()}
    blk_all = _block_index(rec["time"], edges)
    count_all = np.bincount(blk_all, minlength=B).astype(float)
    ok = np.isfinite(rec["t_free"]) & (rec["t_free"] > 0)
    blk = blk_all[ok]
    x = rec["v_rel"][ok] * rec["t_free"][ok]

    def per_block(values):
        return np.bincount(blk, weights=values, minlength=B).astype(float)

    n_ok = per_block(np.ones(len(x)))
    # l per block: <|v|> / (2 C / (N dt)); combined as sums of C, dt and <|v|> dt
    sv = spd * dt_blocks

    def l_of(C, T, SV):
        return (SV / T) / (2.0 * C / (N * T))

    out = {"encounters": int(ok.sum()), "encounters_total": int(len(ok))}
    nu = 2.0 * count_all.sum() / (N * duration)
    out["encounter_rate"] = float(nu)
    out["mean_free_path"], out["mean_free_path_error"] = jackknife(
        l_of, [count_all, dt_blocks, sv])
    out["mean_xi_over_l"], out["mean_xi_over_l_error"] = jackknife(
        lambda sx, n, C, T, SV: (sx / n) / l_of(C, T, SV),
        [per_block(x), n_ok, count_all, dt_blocks, sv])
    out["mean_ln_xi_over_l"], out["mean_ln_xi_over_l_error"] = jackknife(
        lambda sl, n, C, T, SV: sl / n - math.log(l_of(C, T, SV)),
        [per_block(np.log(x)), n_ok, count_all, dt_blocks, sv])
    if scanner.wet:  # the same over captures of two grains that were both free
        free = (rec["bridged"][ok] == 0).astype(float)
        wet_x = {"free_captures": int(free.sum())}
        wet_x["mean_xi_over_l_free"], wet_x["mean_xi_over_l_free_error"] = jackknife(
            lambda sx, n, C, T, SV: (sx / n) / l_of(C, T, SV),
            [per_block(x * free), per_block(free), count_all, dt_blocks, sv])
        wet_x["mean_ln_xi_over_l_free"], wet_x["mean_ln_xi_over_l_free_error"] = jackknife(
            lambda sl, n, C, T, SV: sl / n - math.log(l_of(C, T, SV)),
            [per_block(np.log(x) * free), per_block(free), count_all, dt_blocks, sv])
    out["mean_t_free_nu"], out["mean_t_free_nu_error"] = jackknife(
        lambda st, n, C, T: (st / n) * 2.0 * C / (N * T),
        [per_block(rec["t_free"][ok]), n_ok, count_all, dt_blocks])
    for key in ("b", "v_rel"):
        out[f"mean_{key}"], out[f"mean_{key}_error"] = jackknife(
            lambda s, n: s / n, [per_block(rec[key][ok]), n_ok])
    rc = rec["recollision"][ok]
    out["recollision_fraction"], out["recollision_fraction_error"] = jackknife(
        lambda s, n: s / n, [per_block((rc > 0).astype(float)), n_ok])
    out["recollision_fraction_direct"] = float(np.mean(rc == 2)) if len(rc) else math.nan
    out["consecutive_correlations"] = _consecutive(scanner, edges, nu)
    if scanner.wet:
        out["wet"] = _wet_statistics(rec, blk_all, B) | wet_x
    return out


def _consecutive(scanner, edges, nu) -> dict:
    pr = scanner.consecutive_pairs()
    inside = (pr["time"] >= edges[0]) & (pr["time"] <= edges[-1])
    pr = {k: a[inside] for k, a in pr.items()}
    B = len(edges) - 1
    blk = _block_index(pr["time"], edges)

    def pb(values):
        return np.bincount(blk, weights=values, minlength=B).astype(float)

    n = pb(np.ones(len(blk)))
    out = {"pairs": int(len(blk))}
    for name, a, c in (("free_time", pr["tau_prev"], pr["tau_next"]),
                       ("impact_parameter", pr["b_prev"], pr["b_next"])):
        out[name], out[name + "_error"] = jackknife(
            _corr_stat, [n, pb(a), pb(c), pb(a * a), pb(c * c), pb(a * c)])
    out["mean_dot_vhat"], out["mean_dot_vhat_error"] = jackknife(
        lambda s, m: s / m, [pb(pr["dot_vhat"]), n])
    return out


def _wet_statistics(rec, blk, B) -> dict:
    closed = rec["outcome"] > 0
    bound = rec["outcome"] == OUTCOME_BOUND
    bridged = rec["bridged"] > 0

    def frac(mask, sel):
        s = np.bincount(blk[sel], weights=mask[sel].astype(float), minlength=B)
        n = np.bincount(blk[sel], minlength=B).astype(float)
        return jackknife(lambda a, c: a / c if c > 0 else math.nan, [s, n])

    out = {"captures": int(len(rec["outcome"])), "closed_cycles": int(closed.sum())}
    out["bound_fraction"], out["bound_fraction_error"] = frac(bound, closed)
    out["bridged_capture_fraction"], out["bridged_capture_fraction_error"] = frac(
        bridged, np.ones_like(closed))
    out["bind_probability_free"], out["bind_probability_free_error"] = frac(
        bound, closed & ~bridged)
    out["bind_probability_bridged"], out["bind_probability_bridged_error"] = frac(
        bound, closed & bridged)
    after = rec["after_bound"] > 0
    out["after_bound_capture_fraction"] = float(np.mean(after)) if len(after) else math.nan
    out["bind_probability_after_bound"], out["bind_probability_after_bound_error"] = frac(
        bound, closed & ~bridged & after)
    nb = max(int((bound & closed).sum()), 1)
    out["bound_cycles_from_bridged_capture"] = float(np.sum(bound & closed & bridged) / nb)
    # a bound outcome is known at the first reflection, its duration and third-grain hits
    # only at the rupture: a cycle still bound when the log ends (t_cycle 0) is left out
    ended = bound & (rec["t_cycle"] > 0)
    ne = int(ended.sum())
    out["third_grain_hits_per_bound_cycle"] = (float(np.mean(rec["third_hits"][ended]))
                                               if ne else math.nan)
    out["bound_cycles_hit_by_third_grain"] = (float(np.mean(rec["third_hits"][ended] > 0))
                                              if ne else math.nan)
    out["captures_on_bound_pairs_fraction"] = float(np.mean(rec["on_bound_pair"] > 0))
    out["mean_bound_time"] = float(np.mean(rec["t_cycle"][ended])) if ne else math.nan
    return out
