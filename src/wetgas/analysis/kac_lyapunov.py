"""Lyapunov spectrum of the Kac (molecular-chaos) hard-sphere process.

The paper's B_D rests on two approximations: molecular chaos (uncorrelated collision
partners, Eq. (average)) and the velocity-space picture with independent cycles
(Eq. (DetM)).  This module removes the second and keeps the first exactly.  The Kac/Bird
process of :func:`wetgas.analysis.chaos.kac_event_log` draws collisions without positions
(pair rate S |v_i - v_j| n / N, impact parameter uniform in the cross-section, elastic
rule), so partners are uncorrelated by construction; its event log carries everything the
linearised pair map needs (time, pair, contact normal, velocities before and after), and
:func:`wetgas.tangent._kernels.replay` carries k tangent vectors through it: the free
flights dq += dv t and the exact hard-sphere collision map with its time shift and the
rotation of the normal (docs/tangent.md).  The positions the replay keeps are never
used.  The result is the KS entropy of the Boltzmann gas itself, ``h / (N nu)`` at a
given n sigma^D, with no assumption on the unstable manifold.

Checks (tests/analysis/test_kac_lyapunov.py): at N = 2 the relative motion is the
Boltzmann-Grad random Lorentz gas (scatterer radius sigma, mean free path l = 1 / (n S)
in sigma units for the relative motion; Sinai's curvature argument, van Beijeren and
Dorfman 1995), whose exponents are known in closed form (:func:`lorentz_limit`); the
full spectrum of the symplectic process pairs and has 2 D + 2 zero exponents.

The interval between QR decompositions is chosen from the growth seen in the transient
(a target of half of ``max_spread`` nats per QR, see :mod:`wetgas.tangent.spectrum`) and
guarded: a segment whose spread exceeds ``max_spread`` is replayed in halves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from wetgas.analysis.chaos import _kac_kernel
from wetgas.errors import ParameterError, check_range
from wetgas.tangent import _blas
from wetgas.tangent import _kernels as TK

#: The precision a QR may spend (nats of spread of ln |R_ii|), as in the EDMD driver.
MAX_SPREAD = 30.0
#: The interval aims at this fraction of ``max_spread`` per QR.
TARGET_FRACTION = 0.5
EULER = 0.5772156649015329


@dataclass
class KacLyapunovResult:
    """Result of :func:`kac_lyapunov` (units sigma = m = T = 1).

    Attributes
    ----------
    exponents, exponent_errors : ndarray, shape (k,)
        Lyapunov exponents (1 / time) and standard errors of block means.
    h_per_collision, h_per_collision_error : float
        Sum of the positive exponents over N nu, nu = 2 collisions / (N t) the mean
        collision frequency of a grain; the error from the blocks.
    b_estimate : float
        ``h_per_collision - A_D ln(1 / n sigma^D)`` with A_D = (D - 1) / 2: B_D at this
        density (the process' own O(n sigma^D) terms included).
    dim, n, density, collisions, qr_every, worst_spread, redone, blocks
        The run.
    """

    exponents: np.ndarray
    exponent_errors: np.ndarray
    h_per_collision: float
    h_per_collision_error: float
    b_estimate: float
    dim: int
    n: int
    density: float
    collisions: int
    qr_every: int
    worst_spread: float
    redone: int
    blocks: int


def lorentz_limit(dim: int, density: float) -> float:
    """Sum of the positive exponents per collision of the N = 2 Kac process, n -> 0.

    The relative coordinate of two grains flies with the relative velocity u and reflects
    off a sphere of radius sigma; in the Kac process its flights are exponential with the
    mean free path l = |u| / nu_pair = N / (S n) = 2 / (S n) (S the cross-section, 2 in 2-D,
    pi in 3-D).  Dilute Lorentz gas (Sinai): per collision the wave front grows by
    1 + u tau / rho with rho = sigma cos(phi) / 2 (2-D) and the two radii
    sigma / (2 cos phi), sigma cos(phi) / 2 (3-D); <ln tau> = ln(l / |u|) - C and b uniform
    in the cross-section give

        2-D:  lambda / nu = ln(l / sigma) + 1 - C
        3-D:  (lambda_1 + lambda_2) / nu = 2 [ln(2 l / sigma) - C]

    up to O((sigma / l) ln(l / sigma)).  Returns that sum over nu (per pair collision).
    """
    if dim not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    check_range("density", density, 0.0, lo_open=True)
    S = 2.0 if dim == 2 else math.pi
    ell = 2.0 / (S * density)
    if dim == 2:
        return math.log(ell) + 1.0 - EULER
    return 2.0 * (math.log(2.0 * ell) - EULER)


def _qr(T: np.ndarray):
    """Householder QR by scipy's LAPACK (whose OpenBLAS threads :mod:`_blas` limits)."""
    qr, tau, _, info = lapack.dgeqrf(np.asfortranarray(T), overwrite_a=1)
    diag = np.diagonal(qr).copy()
    q, _, info2 = lapack.dorgqr(qr, tau, overwrite_a=1)
    if info or info2:  # pragma: no cover - LAPACK argument errors are bugs here
        raise RuntimeError(f"LAPACK dgeqrf/dorgqr info = {info}, {info2}")
    with np.errstate(divide="ignore"):
        logr = np.log(np.abs(diag))
    return np.ascontiguousarray(q), logr


def _spread(logr: np.ndarray) -> float:
    return float(np.max(np.maximum.accumulate(logr) - logr))


class _Replay:
    """The tangent matrix carried through one generated stretch of the Kac log."""

    def __init__(self, N, D, k, rng):
        self.N, self.D = N, D
        m = 2 * D * N
        self.T = _qr(rng.normal(size=(m, k)))[0]
        self.x = np.zeros((N, D))
        self.tl = np.zeros(N)
        self.box = np.full(D, 1e300)  # positions are bookkeeping only: never wrap
        self.diag = np.zeros(3)
        self.w = np.empty((3, k))  # the replay kernel's scratch
        self.none = np.empty((m, 0))  # no adjoint vectors

    def _run(self, arrs, v, e0, e1):
        """Carry the vectors through events e0..e1-1 (a subclass adds what acts between
        events: the wet process' thermostat kicks)."""
        TK.replay(*arrs, self.x, v, self.tl, self.box, self.T, self.none, self.diag, e0, e1,
                  self.w)

    def segment(self, arrs, vel0, e0, e1, t_end, max_spread, redone):
        """Replay events e0..e1-1 from velocities ``vel0`` and QR at ``t_end``; a segment
        that spread more than ``max_spread`` is undone and replayed in halves.
        Returns (list of ln|R_ii| arrays, velocities after, redone)."""
        T0, x0, tl0 = self.T.copy(), self.x.copy(), self.tl.copy()
        v = vel0.copy()
        self._run(arrs, v, e0, e1)
        TK.sync_all(t_end, self.x, v, self.tl, self.T, self.none)
        Q, logr = _qr(self.T)
        if _spread(logr) <= max_spread:
            self.T = Q
            return [logr], v, redone
        if e1 - e0 == 1:
            raise ParameterError("max_spread", max_spread,
                                 f"more than the {_spread(logr):.1f} nats one event "
                                 "spread the tangent vectors (a larger max_spread, <= 36)")
        self.T, self.x, self.tl = T0, x0, tl0
        mid = (e0 + e1) // 2
        times = arrs[1]
        first, v_mid, redone = self.segment(arrs, vel0, e0, mid, times[mid - 1], max_spread,
                                            redone + 1)
        second, v, redone = self.segment(arrs, v_mid, mid, e1, t_end, max_spread, redone)
        return first + second, v, redone


def _log_arrays(t, ij, nrm, vb, va):
    c = len(t)
    return (np.full(c, TK.T_CORE, dtype=np.int64), t, ij[:, 0].copy(), ij[:, 1].copy(), nrm,
            np.ascontiguousarray(vb[:, 0]), np.ascontiguousarray(vb[:, 1]),
            np.ascontiguousarray(va[:, 0]), np.ascontiguousarray(va[:, 1]), np.ones(c))


def progress_info(done: int, transient: int, total: int, end: bool = False) -> dict:
    """A progress update of a Kac run after ``done`` of ``total`` collisions (the first
    ``transient`` of them not measured): ``phase`` ('transient', 'measure' or 'done'),
    ``done`` and ``total`` of the phase (measured collisions against the ``collisions``
    the result reports), ``fraction`` of the whole run."""
    meas = end or done > transient or transient == 0
    return {"phase": "done" if end else ("measure" if meas else "transient"),
            "done": done - transient if meas else done,
            "total": total - transient if meas else transient,
            "fraction": done / total}


def run_parameters(D, N, *, k, transient, collisions, blocks, qr_every, max_spread, seed):
    """Validate the run parameters a Kac tangent run shares; returns (k, transient) with
    their defaults: the D N - D - 1 positive exponents, 20 N collisions of transient."""
    check_range("blocks", blocks, 2)
    check_range("collisions", collisions, blocks)
    check_range("max_spread", max_spread, 1.0, 36.0)
    k = D * N - D - 1 if k is None else int(k)
    check_range("k", k, 1, 2 * D * N)
    transient = 20 * N if transient is None else int(transient)
    check_range("transient", transient, 0)
    if qr_every is not None:
        check_range("qr_every", qr_every, 1)
    check_range("seed", seed, 0)
    return k, transient


def kac_lyapunov(dim: int, n: int, density: float, *, collisions: int,
                 transient: int | None = None, k: int | None = None,
                 qr_every: int | None = None, max_spread: float = MAX_SPREAD,
                 blocks: int = 10, seed: int = 0, repeat_pairs: bool = True,
                 progress=None) -> KacLyapunovResult:
    """Lyapunov exponents of the Kac hard-sphere process (module docstring).

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Grains (>= 2).
    density : float
        n sigma^D (sets the mean free path l ~ sigma / (n sigma^D)).
    collisions : int
        Measured collisions (>= blocks).
    transient : int, optional
        Collisions before measuring (default 20 N): the vectors align with the
        Oseledets subspaces.
    k : int, optional
        Tangent vectors (default D N - D - 1, the positive exponents of a gas that
        conserves energy and momentum; 2 D N for the full spectrum).
    qr_every : int, optional
        Collisions between QR decompositions (default: chosen in the transient so that
        one QR sees about ``TARGET_FRACTION * max_spread`` nats of spread).
    max_spread : float
        Precision a QR may lose (nats, 1..36); a segment beyond it is replayed in halves.
    blocks : int
        Time blocks for the error bars.
    seed : int
    repeat_pairs : bool
        True: the plain Kac process, in which the pair that has just collided is drawn
        again at the same rate as any other (with a fresh impact parameter; about 1 /
        (N - 1) of a grain's collisions).  A real gas cannot do that, and it lowers B by
        about 0.7 / N (2-D).  False: such a pair waits until one of its grains has met
        another (docs/assumptions.md §3); the two agree as N -> infinity.
    progress : callable, optional
        Called as ``progress(info)`` at the start, after every re-orthonormalisation
        segment and at the end (phase 'done'), ``info`` as :func:`progress_info` makes it
        (the measured count's total is ``collisions``).

    Returns
    -------
    KacLyapunovResult
    """
    if dim not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    N, D = int(n), int(dim)
    check_range("n", N, 2)
    check_range("density", density, 0.0, lo_open=True)
    k, transient = run_parameters(D, N, k=k, transient=transient, collisions=collisions,
                                  blocks=blocks, qr_every=qr_every, max_spread=max_spread,
                                  seed=seed)
    rng = np.random.default_rng(seed)
    vel = rng.normal(size=(N, D))
    vel -= vel.mean(axis=0)
    S = math.pi ** ((D - 1) / 2) / math.gamma((D + 1) / 2)
    lam = S * density / N
    rep = _Replay(N, D, k, rng)
    last = np.full(N, -1, dtype=np.int64)
    every = 1 if qr_every is None else int(qr_every)
    worst_rate = 0.0
    edges = transient + np.linspace(0, collisions, blocks + 1).astype(np.int64)
    blog = np.zeros((blocks, k))
    btime = np.zeros(blocks)
    bcoll = np.zeros(blocks, dtype=np.int64)
    worst, redone, done, now = 0.0, 0, 0, 0.0
    total = transient + int(collisions)
    if progress is not None:
        progress(progress_info(0, transient, total))
    with _blas.limit(1):  # small QRs: OpenBLAS' busy-waiting threads only cost (_blas)
        while done < total:
            # one stretch of the log: it never crosses the end of the transient or a block edge
            meas = done >= transient
            b = int(np.searchsorted(edges, done, side="right")) - 1
            stop = int(edges[b + 1]) if meas else transient
            c = min(stop - done, 64 * every)
            v = vel.copy()  # the kernel moves vel on to the stretch's end
            t, ij, nrm, vb, va = _kac_kernel(vel, c, lam, rng, D, last, not repeat_pairs)
            t += now
            arrs = _log_arrays(t, ij, nrm, vb, va)
            e0 = 0
            while e0 < c:
                e1 = min(c, e0 + every)
                logrs, v, redone = rep.segment(arrs, v, e0, e1, t[e1 - 1], max_spread, redone)
                spreads = [_spread(lr) for lr in logrs]
                worst = max(worst, *spreads)
                if not meas:
                    worst_rate = max(worst_rate, max(spreads) / (e1 - e0))
                else:
                    blog[b] += np.sum(logrs, axis=0)
                    bcoll[b] += e1 - e0
                e0 = e1
                if progress is not None:
                    progress(progress_info(done + e1, transient, total))
            if meas:
                btime[b] += t[-1] - now
            now = float(t[-1])
            done += c
            if done == transient and qr_every is None and worst_rate > 0.0:
                every = max(1, int(TARGET_FRACTION * max_spread / worst_rate))
    if progress is not None:
        progress(progress_info(total, transient, total, end=True))
    rates = blog / btime[:, None]
    lam_mean = blog.sum(axis=0) / btime.sum()
    lam_err = rates.std(axis=0, ddof=1) / math.sqrt(blocks)
    per = np.array([blog[b][lam_mean > 0].sum() / (2.0 * bcoll[b]) for b in range(blocks)])
    h = float(blog.sum(axis=0)[lam_mean > 0].sum() / (2.0 * bcoll.sum()))
    h_err = float(per.std(ddof=1) / math.sqrt(blocks))
    return KacLyapunovResult(
        exponents=lam_mean, exponent_errors=lam_err, h_per_collision=h,
        h_per_collision_error=h_err, b_estimate=h - 0.5 * (D - 1) * math.log(1.0 / density),
        dim=D, n=N, density=float(density), collisions=int(collisions), qr_every=every,
        worst_spread=worst, redone=redone, blocks=int(blocks))


def b_chain_data(measured: dict | None = None, *, quick: bool = True, seed: int = 1,
                 progress=None) -> dict:
    """Data of :func:`wetgas.figures.assumptions.b_chain` (JSON-able), dry hard disks.

    B(n) = h/(N nu) - (1/2) ln(1/n sigma^2) of the Kac process (no pair colliding twice in
    a row: ``repeat_pairs=False``) at three densities, beside
    the measured one where ``measured`` (the dict of
    :func:`wetgas.runs.experiments.kse_density`, its ``eps = 0`` row) is given, and the
    analytic theory's B_2 in the paper's convention and on the ensemble of real collisions
    (the best estimate).  ``quick``: N = 36 and 20 000 collisions per point (seconds);
    otherwise N = 64 and 1500 N.
    """
    from wetgas.theory.kse import kse_coefficients

    n = 36 if quick else 64
    C = 20_000 if quick else 1500 * n
    kac = []
    for x in (1e-3, 0.0255, 0.0637):
        if progress:
            progress(f"Kac process' spectrum: N = {n}, n sigma^2 = {x:g}")
        r = kac_lyapunov(2, n, x, collisions=C, seed=seed, repeat_pairs=False)
        kac.append({"density": x, "B": r.b_estimate, "B_error": r.h_per_collision_error})
    edmd = []
    if measured is not None and 0.0 in measured["eps"]:
        row = measured["eps"].index(0.0)
        for x, h, e in zip(measured["density"], measured["h"][row], measured["h_err"][row],
                           strict=True):
            edmd.append({"density": x, "B": h - 0.5 * math.log(1.0 / x), "B_error": e})
    theory = {c: float(kse_coefficients(2, 0.0, 1.0, convention=c).B)
              for c in ("paper", "best")}
    return {"kac": kac, "edmd": edmd, "theory": theory,
            "edmd_n": measured["params"]["n"] if edmd else None,
            "edmd_params": measured["params"] if edmd else None,
            "literature": {"B": 0.679, "source": "van Beijeren et al., PRE 56, 5272 (1997)"},
            "params": {"n": n, "collisions": C, "seed": seed, "quick": quick}}
