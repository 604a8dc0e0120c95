"""Geometry of a tangent subspace against velocity space: the paper's conjecture, measured.

The paper assumes that the unstable subspace E^u (spanned by the Lyapunov vectors of the
positive exponents) coincides with velocity space {dq = 0}, and pictures a velocity
perturbation dp of grain i as having grown its position perturbation dq_i = tau_i dp_i
during the grain's free flight since its last encounter.  For a k-dimensional subspace
given by k vectors in the ``(dq, dp)`` ordering of :mod:`wetgas.tangent.spectrum`
(2 D N entries, particle-id order inside each half) this module gives

* the principal angles theta_1..theta_k between the subspace and velocity space
  (cos theta_j: singular values of the dp block of an orthonormal basis);
* the log volume of its projection on velocity space, sum_j ln cos theta_j (the volume a
  unit cube of the subspace keeps when dq is dropped);
* the best block-diagonal description dq_i = Z_i dp_i (one D x D matrix per grain, least
  squares over the subspace, independent of the basis chosen in it), with the fraction
  of ||dq||^2 it leaves unexplained, and Z_i split into the part along the grain's
  velocity and the mean of the transverse part, to compare with tau_i.

Free flight over a time t maps (dq, dp) -> (dq + t dp, dp): a subspace dq = Z dp becomes
dq = (Z + t) dp, so velocity space itself turns into Z = t I (the tests use that).
Units: sigma = m = 1; Z in units of time (dq = position, dp = momentum = velocity).
"""

from __future__ import annotations

import numpy as np

from wetgas.errors import ParameterError


def _basis(vectors, n: int, dim: int):
    """Orthonormal basis (2 D N, k) of the span of ``vectors`` (k, 2 D N), split (q, p)."""
    Y = np.asarray(vectors, dtype=float)
    m = 2 * dim * n
    if Y.ndim != 2 or Y.shape[1] != m or not 1 <= Y.shape[0] <= m // 2:
        raise ParameterError("vectors", Y.shape, f"shape (k, 2 D N = {m}), 1 <= k <= D N")
    if not np.all(np.isfinite(Y)):
        raise ParameterError("vectors", "non-finite entries", "finite tangent vectors")
    Q, R = np.linalg.qr(Y.T)
    d = np.abs(np.diag(R))
    if d.min() <= 1e-12 * d.max():
        raise ParameterError("vectors", "linearly dependent", "k independent vectors")
    return Q[: m // 2], Q[m // 2:]


def principal_angles(vectors, n: int, dim: int) -> np.ndarray:
    """Principal angles (radians, ascending) between span(vectors) and velocity space.

    Parameters
    ----------
    vectors : array_like, shape (k, 2 D N)
        Tangent vectors, ``(dq, dp)`` order, k <= D N.
    n, dim : int
        Grains N and dimension D.

    Returns
    -------
    ndarray, shape (k,)
        theta_j in [0, pi/2]: 0 for a direction inside velocity space.
    """
    _, Up = _basis(vectors, n, dim)
    s = np.linalg.svd(Up, compute_uv=False)
    return np.sort(np.arccos(np.clip(s, 0.0, 1.0)))


def log_volume_in_velocity_space(vectors, n: int, dim: int) -> float:
    """ln of the k-volume of span(vectors)'s unit cube projected on velocity space.

    Equals sum_j ln cos theta_j (-inf if a direction is orthogonal to velocity space).
    """
    _, Up = _basis(vectors, n, dim)
    sign, logdet = np.linalg.slogdet(Up.T @ Up)
    return 0.5 * logdet if sign > 0 else -np.inf


def block_z(vectors, n: int, dim: int, velocities=None) -> dict:
    """Least-squares dq_i = Z_i dp_i per grain over the subspace spanned by ``vectors``.

    Z_i = (Uq_i Up_i^T)(Up_i Up_i^T)^-1 with Uq_i, Up_i the D rows of grain i of an
    orthonormal basis: the best D x D map from the grain's own dp to its dq, weighted
    uniformly over the subspace.  Needs k >= D (else Up_i Up_i^T is singular).

    Parameters
    ----------
    vectors : array_like, shape (k, 2 D N)
    n, dim : int
    velocities : array_like, shape (N, D), optional
        Grain velocities: gives the parts of Z_i along and across each velocity.

    Returns
    -------
    dict
        ``Z`` (N, D, D); ``z_mean`` (N,) tr(Z_i)/D; ``residual`` the fraction of
        ||dq||^2 over the subspace that no block-diagonal Z explains (0 when
        dq = Z dp holds grain by grain); with velocities also ``z_parallel`` (N,)
        v_hat^T Z_i v_hat and ``z_transverse`` (N,) (tr Z_i - z_parallel)/(D - 1).
    """
    Uq, Up = _basis(vectors, n, dim)
    k = Uq.shape[1]
    if k < dim:
        raise ParameterError("vectors", k, f"k >= D = {dim} vectors for a D x D Z per grain")
    Aq = Uq.reshape(n, dim, k)
    Ap = Up.reshape(n, dim, k)
    G = Ap @ Ap.transpose(0, 2, 1)        # (N, D, D)
    C = Aq @ Ap.transpose(0, 2, 1)
    Z = np.linalg.solve(G.transpose(0, 2, 1), C.transpose(0, 2, 1)).transpose(0, 2, 1)
    res = Aq - Z @ Ap
    tot = float(np.sum(Aq * Aq))
    out = {"Z": Z, "z_mean": np.trace(Z, axis1=1, axis2=2) / dim,
           "residual": float(np.sum(res * res)) / tot if tot > 0 else 0.0}
    if velocities is not None:
        v = np.asarray(velocities, dtype=float).reshape(n, dim)
        vh = v / np.linalg.norm(v, axis=1, keepdims=True)
        zpar = np.einsum("ni,nij,nj->n", vh, Z, vh)
        out["z_parallel"] = zpar
        out["z_transverse"] = (np.trace(Z, axis1=1, axis2=2) - zpar) / (dim - 1)
    return out


def time_since_last_event(log: dict, t_now: float, last=None) -> np.ndarray:
    """Per-grain time since the last velocity change, updated with an event log.

    Parameters
    ----------
    log : dict
        Event log (``time``, ``i``, ``j``) of the segment that ends at ``t_now``.
    t_now : float
        The segment boundary.
    last : ndarray, shape (N,)
        Last event times before this log (-inf: none); updated in place.

    Returns
    -------
    ndarray, shape (N,)
        t_now - last (inf for a grain without any event yet).
    """
    if last is None:
        raise ParameterError("last", None, "an (N,) array of last event times")
    t = np.asarray(log["time"], dtype=float)
    for col in ("i", "j"):
        idx = np.asarray(log[col], dtype=np.int64)
        np.maximum.at(last, idx, t)
    return t_now - last
