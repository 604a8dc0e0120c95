"""Covariant Lyapunov vectors (Ginelli et al. 2007) along a tangent run, and their geometry.

The Gram-Schmidt (GS) vectors of :class:`wetgas.tangent.spectrum.LyapunovRun` are an
orthonormal basis Q_n whose first j columns span the j fastest-growing directions, but
the j-th GS vector itself is not invariant: it mixes the j-th Oseledets direction with
the faster ones, so its geometry (its angle to velocity space, say) is that of a mixture.
The covariant Lyapunov vectors (CLVs) v_j are the directions the dynamics carries into
each other, A_n v_j(n-1) = g_j(n) v_j(n), with (1/t) sum ln g_j -> lambda_j.

Ginelli's method.  The forward run gives A_n Q_{n-1} = Q_n R_n at every QR
(R_n upper triangular).  Writing v_j(n) = Q_n c_j(n), with C_n upper triangular because
v_j lies in the span of the first j GS vectors, covariance reads
C_{n-1} = R_n^{-1} C_n D_n^{-1}, D_n = diag(1/g_j(n)): iterating *backward* from any
upper-triangular C with a non-zero diagonal (here the identity) the columns converge
onto the CLVs (backward iteration of R^{-1} favours, within column j, the j-th direction,
the slowest of the span).  Each step is a triangular solve, the columns are renormalised,
and the norms removed give the local growth factors: ln g_j(n) = -ln ||R_n^{-1} c_j(n)||.

Both transients are arguments: ``transient`` collisions forward before anything is stored
(the GS vectors converge), and ``backward`` collisions run after the last sample only to
feed the backward pass, so that C has converged by the time it reaches a sample.

Only the leading ``n_clv`` <= k vectors are needed for the leading CLVs: the leading
n_clv x n_clv block of R_n is self-contained.  With the rescaling thermostat the last
direction is annihilated at every kick (R_kk ~ 0), so ``n_clv`` defaults to k - 1 there.

Geometry per CLV (vectors normalised to 1 in the sigma = m = T = 1 units of ``(dq, dp)``):

* cos^2 of its angle to velocity space {dq = 0}: ||dp||^2;
* the participation ratio over particles, 1 / (N sum_i w_i^2), w_i the fraction of the
  vector's norm^2 on grain i (1: spread evenly, 1/N: on one grain);
* the per-grain fit dq_i,perp = (a tau_i + c) dp_i,perp (perp: the components across the
  grain's velocity, as in :func:`wetgas.tangent.geometry.block_z`'s Z_perp), least squares
  pooled over grains and samples for each unstable CLV, tau_i the grain's time since its
  last velocity change: the paper's picture is a = 1, c = 0;
* the smallest principal angle between E^u (the first D N - D - 1 CLVs, the positive
  exponents of a gas that conserves energy and momentum) and E^s (the last D N - D - 1
  computed CLVs): zero at a tangency, where the dynamics is not hyperbolic.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_triangular

from wetgas.errors import ParameterError, check_range
from wetgas.sim.initial import random_state
from wetgas.sim.observables import packing_fraction
from wetgas.tangent.geometry import time_since_last_event
from wetgas.tangent.spectrum import LyapunovRun


def ginelli_backward(Rs, n_clv: int | None = None, keep=()):
    """Backward pass of Ginelli's method over stored R factors.

    Parameters
    ----------
    Rs : sequence of ndarray, each (k, k) upper triangular
        R_1 .. R_M of the forward QRs, A_n Q_{n-1} = Q_n R_n (Q_n columns: GS vectors).
    n_clv : int, optional
        Number of leading CLVs (default k): only the leading n_clv x n_clv blocks are used.
    keep : iterable of int
        Indices n in 0..M whose coefficient matrices C_n are returned.

    Returns
    -------
    C : dict
        n -> C_n (n_clv, n_clv), upper triangular with unit columns; the CLVs at step n
        are the columns of Q_n[:, :n_clv] C_n.  C_M is the identity (the start); the
        columns have converged only some steps before M (the backward transient).
    log_growth : ndarray, shape (M, n_clv)
        ln g_j(n) for n = 1..M (row n - 1): ln ||A_n v_j(n-1)|| for the unit CLV v_j(n-1).
    """
    M = len(Rs)
    if M == 0:
        raise ParameterError("Rs", "empty", "at least one R factor")
    k = np.asarray(Rs[0]).shape[0]
    kc = k if n_clv is None else int(n_clv)
    if not 1 <= kc <= k:
        raise ParameterError("n_clv", n_clv, f"1 <= n_clv <= k = {k}")
    keep = {int(i) for i in keep}
    bad = [i for i in keep if not 0 <= i <= M]
    if bad:
        raise ParameterError("keep", bad[0], f"step indices in 0..{M}")
    C = np.eye(kc)
    growth = np.empty((M, kc))
    out = {M: C.copy()} if M in keep else {}
    for n in range(M, 0, -1):
        R = np.asarray(Rs[n - 1])[:kc, :kc]
        diag = np.abs(np.diagonal(R))
        X = (solve_triangular(R, C, lower=False, check_finite=False) if np.all(diag > 0)
             else np.full_like(C, np.inf))
        d = np.linalg.norm(X, axis=0)
        if not np.all(np.isfinite(d)) or np.any(d == 0):
            raise ParameterError("Rs", f"singular R at step {n}",
                                 "invertible leading n_clv x n_clv blocks (a thermostat "
                                 "annihilates directions: lower n_clv)")
        growth[n - 1] = -np.log(d)
        C = X / d
        if n - 1 in keep:
            out[n - 1] = C.copy()
    return out, growth


class _Recorder:
    """``on_qr`` hook: stores every R once started, and the latest Q (for samples)."""

    def __init__(self):
        self.active = False
        self.R, self.time = [], []
        self.q = None

    def __call__(self, run, Q, R, time):
        if self.active:
            self.R.append(np.array(R, dtype=float))
            self.time.append(float(time))
            self.q = np.array(Q, dtype=float)


class CovariantRun:
    """CLVs at regularly spaced samples of a tangent run.

    Attributes
    ----------
    n, dim, k, n_clv : int
    samples : list of dict
        One per sample (every ``sample_every`` collisions after the forward transient):
        ``time``; ``index`` (QR step n); ``clv`` (n_clv, 2 D N) unit CLVs (rows,
        ``(dq, dp)`` order); ``cos2_gs`` and ``participation_gs`` (n_clv,) of the GS
        vectors (:func:`clv_geometry`; the vectors ``gs`` (k, 2 D N) themselves only with
        ``keep_logs``); ``half_backward_misalignment`` (n_clv,) 1 - |cos| between each CLV
        and the one a backward pass started halfway through the backward transient gives,
        and ``half_backward_es_angle`` (radians, the largest principal angle between the
        two passes' E^s), their convergence; ``vel`` (N, D) velocities; ``tau`` (N,) time
        since each grain's last velocity change (inf: none yet); ``bound`` (K, 2) the
        bridged pairs past their first arrival at r_crit (bound pairs; wet only);
        ``t_next`` the time of the next event (all samples but the last); with
        ``keep_logs`` also ``state`` (the engine state) and ``logs`` (the event logs of
        the engine pieces up to the *next* sample; one piece unless a kick splits them).
    step_time : ndarray, shape (M + 1,)
        Absolute time of each QR step (step 0: the first sample).
    log_growth : ndarray, shape (M, n_clv)
        Local ln g_j of the CLVs per step (:func:`ginelli_backward`).
    log_r : ndarray, shape (M, k)
        ln |R_jj| per step (the GS exponents' increments).
    K0 : float
        The run's initial kinetic energy (the rescaling kick's target).
    result : LyapunovResult
        The forward run's (transient excluded, backward part included).
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def covariant_vectors(state, *, transient: int, collisions: int, backward: int,
                      sample_every: int, k: int | None = None, n_clv: int | None = None,
                      keep_logs: bool = False, **kwargs) -> CovariantRun:
    """Run a tangent run with Ginelli's backward pass; CLVs at the samples.

    Parameters
    ----------
    state : SimState
    transient : int
        Core collisions before the first sample (the GS vectors converge).
    collisions : int
        Core collisions sampled (samples every ``sample_every``, the first at the end of
        the transient).
    backward : int
        Core collisions run after the last sample for the backward pass to converge
        before it reaches a sample (a few inverse gaps between the exponents of interest).
    sample_every : int
        Core collisions between samples; also the engine's piece length (``chunk``), so
        every sample is a piece boundary with a QR.
    k : int, optional
        Tangent vectors (default 2 D N, the full spectrum).
    n_clv : int, optional
        Leading CLVs computed (default k, or k - 1 with the rescaling thermostat).
    keep_logs : bool
        Keep every sample's engine state and the next piece's event log (tests).
    **kwargs
        Further :class:`LyapunovRun` arguments (model, eloss, rcrit, thermostat, seed,
        reortho_every, blocks, ...).

    Returns
    -------
    CovariantRun
    """
    every = int(check_range("sample_every", sample_every, 1))
    for name, val, lo in (("transient", transient, 0), ("collisions", collisions, every),
                          ("backward", backward, every)):
        check_range(name, val, lo)
    if "chunk" in kwargs or "on_qr" in kwargs:
        raise ParameterError("chunk" if "chunk" in kwargs else "on_qr", "given",
                             "set by covariant_vectors (chunk = sample_every)")
    N, D = state.n, state.dim
    k = 2 * D * N if k is None else int(k)
    if n_clv is None:
        n_clv = k - 1 if kwargs.get("thermostat") == "rescale" and k == 2 * D * N else k
    if not 1 <= n_clv <= k:
        raise ParameterError("n_clv", n_clv, f"1 <= n_clv <= k = {k}")
    rec = _Recorder()
    blocks = kwargs.pop("blocks", 10)
    run = LyapunovRun(state, collisions=int(collisions) + int(backward), k=k,
                      transient=int(transient), chunk=every, on_qr=rec, blocks=blocks,
                      **kwargs)
    last = np.full(N, -np.inf)

    def advance_to(target):
        """Piece by piece (kicks end pieces too); the pieces' event logs."""
        logs = []
        while run.collisions_done < target:
            run.advance(1)
            time_since_last_event(run.last_log, run.state.time, last)
            logs.append(run.last_log)
        return logs

    advance_to(transient)
    rec.active = True
    t_first = run.state.time
    rec.time.append(t_first)
    samples = []

    def sample(q):
        s = run.state
        g = clv_geometry(q[:n_clv], N, D, 1)   # the GS vectors' own, kept (not q) for memory
        bound = s.bonds[~s.bond_pending] if len(s.bonds) else s.bonds
        samples.append({"time": s.time, "index": len(rec.R), "gs": q, "bound": bound.copy(),
                        "cos2_gs": g["cos2"], "participation_gs": g["participation"],
                        "vel": s.vel.copy(), "tau": s.time - last.copy()})
        if keep_logs:
            samples[-1]["state"] = s

    sample(np.array(run.vectors))
    end = transient + collisions
    while run.collisions_done < end:
        logs = advance_to(min(run.collisions_done + every, end))
        samples[-1]["t_next"] = float(logs[0]["time"][0])   # the next event: free flight
        if keep_logs:
            samples[-1]["logs"] = logs
        sample(rec.q)
    run.advance()
    keep = [s["index"] for s in samples]
    C, growth = ginelli_backward(rec.R, n_clv, keep=keep)
    # the same pass started half the backward transient earlier: how far it converged
    half = (len(rec.R) + keep[-1]) // 2
    C2, _ = ginelli_backward(rec.R[:half], n_clv, keep=keep)
    nu = D * N - D - 1
    for s in samples:
        c, c2 = C.pop(s["index"]), C2.pop(s["index"])
        s["clv"] = c.T @ s["gs"][:n_clv]
        s["half_backward_misalignment"] = 1.0 - np.abs(np.sum(c * c2, axis=0))
        if 2 * nu <= n_clv:   # largest principal angle between the two passes' E^s
            a, b = np.linalg.qr(c[:, -nu:])[0], np.linalg.qr(c2[:, -nu:])[0]
            s["half_backward_es_angle"] = float(np.arccos(min(1.0, np.linalg.svd(
                a.T @ b, compute_uv=False).min())))
        if not keep_logs:
            del s["gs"]
    logr = np.log(np.abs(np.array([np.diagonal(R) for R in rec.R])))
    return CovariantRun(n=N, dim=D, k=k, n_clv=n_clv, samples=samples, K0=run.K0,
                        step_time=np.array(rec.time), log_growth=growth, log_r=logr,
                        result=run.result())


def symplectic_products(V: np.ndarray, n: int, dim: int) -> np.ndarray:
    """omega(v_i, v_j) = dq_i . dp_j - dp_i . dq_j for the rows of V (k, 2 D N).

    For covariant vectors of a symplectic flow omega(v_i, v_j) = 0 unless
    lambda_i + lambda_j = 0: omega is invariant, and |A^t v_i| |A^t v_j| grows as
    exp((lambda_i + lambda_j) t) while omega of unit vectors stays <= 1.
    """
    m = n * dim
    return V[:, :m] @ V[:, m:].T - V[:, m:] @ V[:, :m].T


def eus_angle(V: np.ndarray, n: int, dim: int, n_unstable: int,
              q_scale: float = 1.0) -> float:
    """Smallest principal angle (radians) between E^u (the first ``n_unstable`` rows of V)
    and E^s (the last ``n_unstable``), with dq multiplied by ``q_scale`` first.

    Angles depend on the relative units of dq and dp (a tangency, angle 0, does not):
    ``q_scale`` = 1 / t_mf measures positions in mean free paths of a unit-speed grain.
    """
    return _eus(V, n, dim, n_unstable, q_scale)[0]


def _eus(V, n, dim, n_unstable, q_scale):
    """(:func:`eus_angle`, the unit vector of E^u closest to E^s, in scaled coordinates)."""
    W = np.array(V, dtype=float)
    W[:, :n * dim] *= q_scale
    qu = np.linalg.qr(W[:n_unstable].T)[0]
    qs = np.linalg.qr(W[W.shape[0] - n_unstable:].T)[0]
    u, s, _ = np.linalg.svd(qu.T @ qs)
    return float(np.arccos(min(1.0, s[0]))), qu @ u[:, 0]


def clv_geometry(V: np.ndarray, n: int, dim: int, n_unstable: int, vel=None,
                 tau=None) -> dict:
    """Geometry of one sample's CLVs (module docstring).

    Parameters
    ----------
    V : ndarray, shape (n_clv, 2 D N)
        Unit CLVs (rows), fastest first.
    n, dim : int
    n_unstable : int
        Dimension of E^u (and of E^s, taken as the last n_unstable rows of V).
    vel, tau : ndarray, optional
        Velocities (N, D) and times since the last velocity change (N,) for the Z fit.

    Returns
    -------
    dict
        ``cos2`` (n_clv,) ||dp||^2; ``participation`` (n_clv,); ``min_angle_us`` the
        smallest principal angle (radians) between E^u and E^s; with ``vel`` and ``tau``
        ``normal`` (n_unstable, 3, 3): per unstable CLV the sums of x x^T over grains with
        x = (tau dp_perp, dp_perp, dq_perp) per transverse component (the fit's normal
        equations; grains with tau = inf left out).
    """
    kc = V.shape[0]
    m = n * dim
    if V.ndim != 2 or V.shape[1] != 2 * m or not 1 <= n_unstable <= kc // 2:
        raise ParameterError("V", V.shape, f"(n_clv, {2 * m}) with n_unstable <= n_clv/2")
    dq, dp = V[:, :m].reshape(kc, n, dim), V[:, m:].reshape(kc, n, dim)
    w = np.sum(dq * dq + dp * dp, axis=2)
    w /= w.sum(axis=1, keepdims=True)
    out = {"cos2": np.sum(dp * dp, axis=(1, 2)),
           "participation": 1.0 / (n * np.sum(w * w, axis=1))}
    out["min_angle_us"] = eus_angle(V, n, dim, n_unstable)
    if vel is not None and tau is not None:
        vh = np.asarray(vel, float) / np.linalg.norm(vel, axis=1, keepdims=True)
        ok = np.isfinite(tau)
        qu_, pu = dq[:n_unstable][:, ok], dp[:n_unstable][:, ok]   # (nu, n_ok, D)
        v = vh[ok]
        qperp = qu_ - np.sum(qu_ * v, axis=2, keepdims=True) * v
        pperp = pu - np.sum(pu * v, axis=2, keepdims=True) * v
        t = np.asarray(tau, float)[ok][None, :, None]
        X = np.stack([t * pperp, pperp, qperp], axis=-1).reshape(n_unstable, -1, 3)
        out["normal"] = np.einsum("kia,kib->kab", X, X)
    return out


def _block_stats(blk, values, B):
    """Mean over samples and standard error of the block means; values (S, ...)."""
    means = np.array([values[blk == b].mean(axis=0) for b in range(B)])
    return values.mean(axis=0), means.std(axis=0, ddof=1) / math.sqrt(B)


def _fit_normal(S):
    """(a, c, R^2) of y = a x1 + c x2 from normal sums S (..., 3, 3) of (x1, x2, y)."""
    A, b = S[..., :2, :2], S[..., :2, 2]
    coef = np.linalg.solve(A, b[..., None])[..., 0]
    res = S[..., 2, 2] - np.sum(coef * b, axis=-1)
    return coef[..., 0], coef[..., 1], 1.0 - res / S[..., 2, 2]


def analyse(cr: CovariantRun, blocks: int = 10) -> dict:
    """Per-index geometry of a :class:`CovariantRun`, means and block errors.

    Returns
    -------
    dict
        Per index j (arrays): ``lambda_clv`` / ``lambda_gs`` (mean local growth of the CLV
        / ln|R_jj| per time over the sampled window, with ``*_error``), ``cos2_clv`` /
        ``cos2_gs``, ``cos2_clv_mid`` (the CLVs halfway between the sample and the next
        event, carried by the free flight: a time-reversal-symmetric instant),
        ``participation_clv`` / ``participation_gs``; per unstable CLV the fit
        ``z_slope``, ``z_offset`` (in mean free times), ``z_r2`` (jackknife errors over
        blocks); E^u-E^s angle: ``min_angle_mean``, quantiles ``min_angle_q`` (0, 0.01,
        0.05, 0.5); the same with dq in mean free paths (:func:`eus_angle`, q_scale = 1/t_mf)
        ``min_angle_mfp_mean``, ``min_angle_mfp_q``, its ``fraction_below``
        {0.05, 0.1, 0.2 rad} and ``log10_angle_mfp_hist``; ``by_bound_pairs``: per number
        of bound pairs at the sample, the median angle, the fraction below 0.05 rad, the
        mean weight (norm^2) of the E^u direction nearest to E^s on the bound grains and
        the mean share of grains that are bound;
        ``half_backward_misalignment_max`` per index and ``half_backward_es_angle_max``
        (radians) over the samples: the convergence of the backward pass.
    """
    N, D, kc = cr.n, cr.dim, cr.n_clv
    nu = D * N - D - 1
    smp = cr.samples
    t = np.array([s["time"] for s in smp])
    edges = np.linspace(t[0], t[-1] + 1e-12, blocks + 1)
    blk = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, blocks - 1)
    geo = [clv_geometry(s["clv"], N, D, nu, s["vel"], s["tau"]) for s in smp]
    out = {"n": N, "dim": D, "k": cr.k, "n_clv": kc, "n_unstable": nu, "samples": len(smp)}
    for key in ("cos2", "participation"):
        for name, vals in ((key + "_clv", [g[key] for g in geo]),
                           (key + "_gs", [s[key + "_gs"] for s in smp])):
            out[name], out[name + "_error"] = _block_stats(blk, np.array(vals), blocks)
    # halfway to the next event every grain is in free flight, dq -> dq + s dp (the CLVs
    # are covariant, so this is the CLV there): a time-reversal-symmetric instant
    mid = [i for i, s in enumerate(smp) if "t_next" in s]
    cmid = []
    for i in mid:
        V = np.array(smp[i]["clv"])
        m = N * D
        V[:, :m] += 0.5 * (smp[i]["t_next"] - smp[i]["time"]) * V[:, m:]
        cmid.append(np.sum(V[:, m:] ** 2, axis=1) / np.sum(V * V, axis=1))
    if mid:
        out["cos2_clv_mid"], out["cos2_clv_mid_error"] = _block_stats(
            blk[mid], np.array(cmid), blocks)
    # exponents over the sampled window, steps binned by the blocks of their end time
    i0, i1 = smp[0]["index"], smp[-1]["index"]
    st = cr.step_time
    sblk = np.clip(np.searchsorted(edges, st[i0 + 1:i1 + 1], side="right") - 1, 0,
                   blocks - 1)
    dt = np.diff(st)[i0:i1]
    T = np.bincount(sblk, dt, blocks)
    for key, g in (("lambda_clv", cr.log_growth[i0:i1]), ("lambda_gs", cr.log_r[i0:i1, :kc])):
        sums = np.array([g[sblk == b].sum(axis=0) for b in range(blocks)])
        out[key] = sums.sum(axis=0) / T.sum()
        out[key + "_error"] = (sums / T[:, None]).std(axis=0, ddof=1) / math.sqrt(blocks)
    tmf = 1.0 / cr.result.collision_frequency
    out["mean_free_time"] = tmf
    S = np.array([g["normal"] for g in geo])                # (S, nu, 3, 3)
    Sb = np.array([S[blk == b].sum(axis=0) for b in range(blocks)])
    a, c, r2 = _fit_normal(S.sum(axis=0))
    loo = [_fit_normal(S.sum(axis=0) - Sb[b]) for b in range(blocks)]
    f = math.sqrt((blocks - 1) / blocks)
    for name, val, idx in (("z_slope", a, 0), ("z_offset", c / tmf, 1), ("z_r2", r2, 2)):
        arr = np.array([x[idx] for x in loo]) / (tmf if idx == 1 else 1.0)
        out[name] = val
        out[name + "_error"] = f * np.sqrt(np.sum((arr - arr.mean(axis=0)) ** 2, axis=0))
    mis = np.array([s["half_backward_misalignment"] for s in smp])
    out["half_backward_misalignment_max"] = mis.max(axis=0)
    ang = np.array([g["min_angle_us"] for g in geo])
    out["min_angle_mean"], out["min_angle_mean_error"] = _block_stats(blk, ang, blocks)
    out["min_angle_q"] = np.quantile(ang, [0.0, 0.01, 0.05, 0.5])
    # positions in mean free paths (unit speed): comparable across densities
    near = [_eus(s["clv"], N, D, nu, 1.0 / tmf) for s in smp]
    ang_l = np.array([a for a, _ in near])
    # where the direction of E^u nearest to E^s lives: its weight on bound grains
    nb = np.array([len(s["bound"]) for s in smp])
    wb, fb = np.zeros(len(smp)), np.zeros(len(smp))
    for i, (s, (_, u)) in enumerate(zip(smp, near, strict=True)):
        if nb[i]:
            g = np.unique(s["bound"])   # a grain may be in several bonds (clusters)
            fb[i] = g.size / N
            wb[i] = (np.sum(u[:N * D].reshape(N, D)[g] ** 2)
                     + np.sum(u[N * D:].reshape(N, D)[g] ** 2))
    out["by_bound_pairs"] = {
        str(c): {"samples": int(np.sum(sel)), "median_angle_mfp": float(np.median(ang_l[sel])),
                 "fraction_below_0.05": float(np.mean(ang_l[sel] < 0.05)),
                 "weight_on_bound_grains": float(np.mean(wb[sel])),
                 "bound_grain_fraction": float(np.mean(fb[sel]))}
        for c in range(int(nb.max()) + 1) for sel in [nb == c] if sel.sum()}
    out["min_angle_mfp_mean"], out["min_angle_mfp_mean_error"] = _block_stats(blk, ang_l,
                                                                              blocks)
    out["min_angle_mfp_q"] = np.quantile(ang_l, [0.0, 0.01, 0.05, 0.5])
    out["fraction_below"] = {str(x): float(np.mean(ang_l < x)) for x in (0.05, 0.1, 0.2)}
    # angles below 1e-3 (an exact tangency gives 0) counted in the first bin
    h, e = np.histogram(np.log10(np.maximum(ang_l, 1e-3)), bins=10, range=(-3.0, 0.2))
    out["log10_angle_mfp_hist"] = {"edges": e, "counts": h}
    if "half_backward_es_angle" in smp[0]:
        out["half_backward_es_angle_max"] = max(s["half_backward_es_angle"] for s in smp)
    return out


def measure_covariant(dim: int, n: int, density: float, *, model: str = "dry",
                      eloss: float = 0.0, rcrit: float = 1.0, thermostat=False,
                      temperature: float = 1.0, transient: int | None = None,
                      collisions: int = 5000, backward: int | None = None,
                      sample_every: int | None = None, seed: int = 1, blocks: int = 10,
                      reortho_every: int | None = None) -> dict:
    """CLV geometry of one run from a random state (n sigma^D = ``density``).

    Defaults: transient 100 N, backward 50 N, samples every N collisions, full spectrum.
    Returns :func:`analyse`'s dict plus the run's ``h_per_collision`` and its arguments.
    """
    if model == "dry" and eloss:
        raise ParameterError("eloss", eloss, "0 for the dry gas")
    check_range("density", density, 0.0, lo_open=True)
    N, D = int(n), int(dim)
    st = random_state(D, N, packing_fraction(D, density), temperature, seed=seed,
                      rcrit=rcrit if model != "dry" else 1.0)
    cr = covariant_vectors(
        st, transient=100 * N if transient is None else transient, collisions=collisions,
        backward=50 * N if backward is None else backward,
        sample_every=N if sample_every is None else sample_every, model=model, eloss=eloss,
        rcrit=rcrit, thermostat=thermostat, seed=seed, reortho_every=reortho_every)
    out = analyse(cr, blocks)
    res = cr.result
    out.update(density=float(density), model=model, eloss=eloss, rcrit=rcrit,
               thermostat=thermostat or "none", seed=seed, collisions=collisions,
               h_per_collision=res.h_per_collision, h_per_encounter=res.h_per_encounter,
               max_spread=res.max_spread, exponents_run=res.exponents)
    return out
