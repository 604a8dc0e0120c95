"""The ensemble of real collisions under molecular chaos: prediction and Monte Carlo.

Derivation (docs/assumptions.md, section 1, states every assumption).  In a dilute gas
with molecular chaos a grain flying with velocity v meets partners as a Poisson stream of
rate nu(v) = n S g(|v|), g(s) = <|v - v_3|> over the Maxwell partner v_3
(:func:`wetgas.theory.kse.mean_relative_speed`), S the collision cross-section.  Every
free flight ends in exactly one collision, so at a collision the grain's free flight
(of constant velocity) has lasted tau ~ Exp(nu(v)), independent of its partner's.  The
pair collides with the flux weight |v_1 - v_2| f(v_1) f(v_2).  Hence

    t_free = min(tau_1, tau_2) ~ Exp(nu(v_1) + nu(v_2)),   x_i = v_i t_free,
    x_i / l | v_1, v_2 ~ Exp(mean = sqrt(2) v_i / (g(v_1) + g(v_2))),

with l = <|v|>/nu_bar and nu_bar = n S sqrt(2) <|v|>.  The paper's Eq. (average) is the
same formula with g(s) replaced by sqrt(2) s (a tracer among fixed scatterers: rate
|v|/l) and the Maxwell measure in place of the flux.

:func:`free_distance_prediction` evaluates <x_i/l> and <ln x_i/l> for any of the four
combinations by tensor Gauss quadrature in (|v|, |V|, angle), v = v_1 - v_2,
V = (v_1 + v_2)/2 independent Gaussians.  :func:`kac_event_log` is an independent
check: a stochastic (Kac/Bird) hard-sphere collision process without positions, which
has molecular chaos built in, written as an engine-style event log that the
:mod:`~wetgas.analysis.ensemble` scanner reads like a simulation's.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import digamma, gammaln, roots_genlaguerre, roots_legendre

from wetgas._jit import jit
from wetgas.errors import ParameterError, check_range
from wetgas.theory.kse import mean_relative_speed
from wetgas.theory.pair import check_measure

RATES = ("kinetic", "tracer")


def _rule(D: int, a_v: float, n: int):
    """Nodes (y_v, V, cos psi) and normalised weights for |v| = 2 sqrt(y_v), T = m = 1.

    y_v = v^2/4 has the Gamma(a_v + 1) density y^a_v e^-y; |V| (V ~ N(0, 1/2) per
    component, density V^(D-1) exp(-V^2)) enters through y = V^2; psi is the angle
    between V and v (uniform on [0, pi] in 2-D, cos psi uniform in 3-D).
    """
    yv, wv = roots_genlaguerre(n, a_v)
    yV, wV = roots_genlaguerre(n, D / 2 - 1)
    x, wx = roots_legendre(n)
    c = np.cos((x + 1) * np.pi / 2) if D == 2 else x
    W = wv[:, None, None] * wV[None, :, None] * wx[None, None, :]
    return (2.0 * np.sqrt(yv)[:, None, None], np.sqrt(yV)[None, :, None], c[None, None, :],
            W / W.sum())


def _a_v(D: int, measure: str) -> float:
    """Laguerre exponent of y = v^2/4: v^(D-1) e^(-v^2/4) ('paper'), v^D e^(-v^2/4) ('flux')."""
    return (D - 2) / 2 if measure == "paper" else (D - 1) / 2


def _rate_sum(D, rate, v, V, c):
    """A = (rate of grain 1 + rate of grain 2) / nu_bar-normalised: x/l ~ Exp(v / A)."""
    s1 = np.sqrt(np.maximum(V * V + 0.25 * v * v + V * v * c, 0.0))
    s2 = np.sqrt(np.maximum(V * V + 0.25 * v * v - V * v * c, 0.0))
    if rate == "tracer":
        return s1 + s2
    return (np.asarray(mean_relative_speed(D, s1))
            + np.asarray(mean_relative_speed(D, s2))) / math.sqrt(2.0)


def _check(dim, measure, rate):
    if dim not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3 (g(s) is known in closed form there)")
    check_measure(measure)
    if rate not in RATES:
        raise ParameterError("rate", rate, "one of " + ", ".join(RATES))


def free_distance_prediction(dim: int, measure: str = "flux", rate: str = "kinetic",
                             n_nodes: int = 48) -> dict:
    """<x_i/l> and <ln x_i/l> of colliding pairs under molecular chaos, by quadrature.

    Parameters
    ----------
    dim : {2, 3}
    measure : {'flux', 'paper'}
        Weight of the velocity pair: collisions ('flux') or the paper's Maxwell pairs.
    rate : {'kinetic', 'tracer'}
        Collision rate of a grain of speed s: n S g(s) ('kinetic', the gas) or s / l
        (the paper's tracer picture).  ``measure='paper', rate='tracer'`` is the paper's
        Eq. (average) (:func:`wetgas.theory.pair.free_distance_stats`).
    n_nodes : int
        Gauss nodes per variable (48: ~1e-6).

    Returns
    -------
    dict
        ``mean_xi_over_l``, ``mean_ln_xi_over_l`` (dimensionless), ``measure``, ``rate``.
    """
    _check(dim, measure, rate)
    check_range("n_nodes", n_nodes, 8)
    a = _a_v(dim, measure)
    n = int(n_nodes)
    # <v / A>: the factor v = 2 sqrt(y) goes into the Laguerre weight (exponent a + 1/2)
    v, V, c, W = _rule(dim, a + 0.5, n)
    mean = 2.0 * math.exp(gammaln(a + 1.5) - gammaln(a + 1.0)) * float(
        np.sum(W / _rate_sum(dim, rate, v, V, c)))
    # <ln(v / A)> = <ln v> - <ln A>, <ln v> = ln 2 + psi(a + 1)/2 exactly
    v, V, c, W = _rule(dim, a, n)
    log_ratio = math.log(2.0) + 0.5 * float(digamma(a + 1.0)) - float(
        np.sum(W * np.log(_rate_sum(dim, rate, v, V, c))))
    return {"mean_xi_over_l": mean, "mean_ln_xi_over_l": log_ratio - float(np.euler_gamma),
            "measure": measure, "rate": rate}


def free_distance_pdf_prediction(y, dim: int, measure: str = "flux", rate: str = "kinetic",
                                 n_nodes: int = 32):
    """Density of y = x_i / l, p(y) = <h exp(-h y)> (h as in :func:`free_distance_prediction`).

    Parameters
    ----------
    y : array_like
        x_i / l >= 0.

    Returns
    -------
    ndarray
        p(y) in units of 1/l, same shape as ``y``.
    """
    _check(dim, measure, rate)
    check_range("y", y, 0.0)
    v, V, c, W = _rule(dim, _a_v(dim, measure), int(n_nodes))
    h = (_rate_sum(dim, rate, v, V, c) / v).ravel()
    w = W.ravel()
    y = np.asarray(y, dtype=float)
    out = np.sum(w * h * np.exp(-y[..., None] * h), axis=-1)
    return out if out.ndim else float(out)


@jit
def draw_pair(vel, rng, g):
    """A uniformly random pair i != j of the N grains, its relative velocity g = v_i - v_j
    (written into ``g``) and |g|: the candidate of a Kac process' thinning step."""
    N, D = vel.shape
    i = rng.integers(0, N)
    j = rng.integers(0, N - 1)
    if j >= i:
        j += 1
    gn = 0.0
    for d in range(D):
        g[d] = vel[i, d] - vel[j, d]
        gn += g[d] * g[d]
    return i, j, math.sqrt(gn)


@jit
def contact_normal(g, gn, rng, e, n):
    """The unit normal n (from i to j, (v_i - v_j) . n > 0) of a Kac contact whose relative
    velocity is g = v_i - v_j, |g| = gn: impact parameter uniform in the cross-section,
    b = U^(1/(D-1)) sigma, about g in a uniformly random direction.  ``e`` is scratch (D,).
    """
    D = g.shape[0]
    b = rng.random() ** (1.0 / (D - 1))
    while True:  # a random unit vector perpendicular to g
        en = 0.0
        dot = 0.0
        for d in range(D):
            e[d] = rng.normal()
            dot += e[d] * g[d]
        for d in range(D):
            e[d] -= dot * g[d] / (gn * gn)
            en += e[d] * e[d]
        en = math.sqrt(en)
        if en > 1e-12:
            break
    ca = math.sqrt(1.0 - b * b)
    for d in range(D):
        n[d] = ca * g[d] / gn + b * e[d] / en


@jit
def _kac_kernel(vel, n_coll, lam, rng, D, last, no_repeat):
    """``n_coll`` Kac collisions from ``vel`` (moved on in place).  ``last[p]``: p's last
    partner (updated); with ``no_repeat`` a pair whose two grains last met each other is
    not drawn again until one of them has met another grain."""
    N = vel.shape[0]
    M = n_coll
    t = np.empty(M)
    ij = np.empty((M, 2), dtype=np.int64)
    nrm = np.zeros((M, D))
    vb = np.zeros((M, 2, D))
    va = np.zeros((M, 2, D))
    vmax = 0.0
    for p in range(N):
        s = 0.0
        for d in range(D):
            s += vel[p, d] ** 2
        vmax = max(vmax, math.sqrt(s))
    npairs = 0.5 * N * (N - 1)
    now = 0.0
    g = np.empty(D)
    e = np.empty(D)
    k = 0
    while k < M:
        gmax = 2.0 * vmax  # |v_i - v_j| <= 2 max |v|: a strict majorant of every pair rate
        now += rng.exponential(1.0 / (npairs * lam * gmax))
        i, j, gn = draw_pair(vel, rng, g)
        if rng.random() * gmax >= gn:
            continue
        if no_repeat and last[i] == j and last[j] == i:
            continue
        contact_normal(g, gn, rng, e, nrm[k])
        vn = 0.0
        for d in range(D):
            vn += g[d] * nrm[k, d]
        last[i] = j
        last[j] = i
        t[k] = now
        ij[k, 0] = i
        ij[k, 1] = j
        for d in range(D):
            vb[k, 0, d] = vel[i, d]
            vb[k, 1, d] = vel[j, d]
            vel[i, d] -= vn * nrm[k, d]
            vel[j, d] += vn * nrm[k, d]
            va[k, 0, d] = vel[i, d]
            va[k, 1, d] = vel[j, d]
        for p in (i, j):
            s = 0.0
            for d in range(D):
                s += vel[p, d] ** 2
            vmax = max(vmax, math.sqrt(s))
        k += 1
    return t, ij, nrm, vb, va


def kac_event_log(dim: int, n: int, collisions: int, density: float = 0.01,
                  temperature: float = 1.0, seed: int = 0) -> tuple[dict, np.ndarray]:
    """Event log of a Kac/Bird stochastic hard-sphere gas (molecular chaos, no positions).

    Every pair collides at the rate S |v_i - v_j| n / N (as in a gas of density n), with
    the impact parameter uniform in the cross-section and the elastic hard-sphere rule;
    no memory of past partners enters, so consecutive collisions are exactly as
    uncorrelated as the Boltzmann equation assumes (up to O(1/N) from the finite pool).

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Grains (>= 2).
    collisions : int
        Collisions to generate.
    density : float
        n sigma^D: sets the time unit only.
    temperature : float
        Initial (and conserved) T; velocities start Maxwellian with zero momentum.
    seed : int

    Returns
    -------
    log : dict
        The keys of :meth:`wetgas.sim.engine.Simulation.event_log` (all events 'core').
    velocities : ndarray, shape (n, dim)
        Final velocities.
    """
    if dim not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    check_range("n", n, 2)
    check_range("collisions", collisions, 1)
    check_range("density", density, 0.0, lo_open=True)
    check_range("temperature", temperature, 0.0, lo_open=True)
    rng = np.random.default_rng(seed)
    vel = rng.normal(0.0, math.sqrt(temperature), size=(int(n), dim))
    vel -= vel.mean(axis=0)
    S = math.pi ** ((dim - 1) / 2) / math.gamma((dim + 1) / 2)
    lam = S * density / n  # pair rate S |g| / V with V = N / n
    last = np.full(int(n), -1, dtype=np.int64)
    t, ij, nrm, vb, va = _kac_kernel(vel, int(collisions), lam, rng, dim, last, False)
    m = len(t)
    log = {"kind": np.array(["core"] * m, dtype=object), "time": t, "i": ij[:, 0],
           "j": ij[:, 1], "step": np.full(m, -1, dtype=np.int64), "normal": nrm,
           "vi_before": vb[:, 0], "vj_before": vb[:, 1], "vi_after": va[:, 0],
           "vj_after": va[:, 1]}
    return log, vel


@jit
def _speed_integral(t, ii, jj, via, vja, speed, since, t_end):
    acc = 0.0
    for e in range(t.shape[0]):
        for p, v in ((ii[e], via[e]), (jj[e], vja[e])):
            acc += speed[p] * (t[e] - since[p])
            since[p] = t[e]
            s = 0.0
            for d in range(v.shape[0]):
                s += v[d] * v[d]
            speed[p] = math.sqrt(s)
    for p in range(speed.shape[0]):
        acc += speed[p] * (t_end - since[p])
    return acc


def time_mean_speed(log: dict, velocities_start, t_start: float, t_end: float) -> float:
    """Exact time average of the grains' speeds over [t_start, t_end] from an event log.

    Speeds are constant between a grain's logged events (no thermostat kicks inside).

    Parameters
    ----------
    log : dict
        Event log covering [t_start, t_end] (events outside it are not allowed).
    velocities_start : ndarray, shape (N, D)
        Velocities at t_start.

    Returns
    -------
    float
        (1/N) sum_p (1/(t_end - t_start)) int |v_p(t)| dt.
    """
    v = np.asarray(velocities_start, dtype=float)
    t = np.ascontiguousarray(log["time"], dtype=float)
    if t.size and (t[0] < t_start or t[-1] > t_end):
        raise ParameterError("log.time", [float(t[0]), float(t[-1])],
                             f"events inside [{t_start}, {t_end}]")
    acc = _speed_integral(t, np.ascontiguousarray(log["i"], dtype=np.int64),
                          np.ascontiguousarray(log["j"], dtype=np.int64),
                          np.ascontiguousarray(log["vi_after"], dtype=float),
                          np.ascontiguousarray(log["vj_after"], dtype=float),
                          np.linalg.norm(v, axis=1), np.full(v.shape[0], float(t_start)),
                          float(t_end))
    return acc / (v.shape[0] * (t_end - t_start))
