"""Numba kernels of the KS entropy split by event class (``h_by_event``; trust input).

Between two QRs the tangent matrix V (2 D N, k) is carried by a product of *local* maps:
a pair event changes only the rows of its two grains, the lazy free flight of one grain
(:func:`wetgas.tangent._kernels.advance`) only that grain's rows.  A local map changes the
Gram matrix G = V^T V by

    G' = G + sum_r (x'_r x'_r^T - x_r x_r^T)

over the rows x_r of V that it changes (in any orthonormal basis of its rows), so the
upper-triangular Cholesky factor R of G (the QR's R, up to column signs) follows by a
rank-one update per new row and a hyperbolic rank-one downdate per old row, O(k^2)
each.  ln R_jj is the log-volume of the leading j vectors minus that of the leading
j - 1, so the change of ln R_jj across one map is that map's exact share of exponent j's
growth; the shares telescope to the QR's ln |R_jj| (docs/tangent.md, "Where h comes from").

Rows changed: a flight changes the D position rows of its grain (the adjoint matrix:
the D velocity rows); a pair event changes the two grains' rows by equal and opposite
amounts (``event_map``, ``event_adjoint``), so in the basis (row_j +- row_i)/sqrt 2 only
the 2 D differences change.
"""

from __future__ import annotations

import numpy as np

from wetgas._jit import jit
from wetgas.tangent import _kernels as TK

#: The event classes, in the order of the kernels' class codes (docs/tangent.md).
CLASSES = ("core_free", "core_bridge_2", "core_bridge_3", "core_bridge_4plus",
           "third_body", "capture", "rupture", "reflection_2", "reflection_3",
           "reflection_4plus", "step", "flight_free", "flight_bridge_2", "flight_bridge_3",
           "flight_bridge_4plus", "kick")
(C_CORE, C_BRIDGE2, C_BRIDGE3, C_BRIDGE4, C_THIRD, C_CAPTURE, C_RUPTURE, C_REFLECT2,
 C_REFLECT3, C_REFLECT4, C_STEP, C_FLIGHT, C_FLIGHT2, C_FLIGHT3, C_FLIGHT4,
 C_KICK) = range(len(CLASSES))


@jit
def _sized(base, size):
    """The class of cluster size ``size`` >= 2 in the run base (2), base + 1 (3),
    base + 2 (>= 4)."""
    return base + min(size, 4) - 2


@jit
def flight_class(size):
    """The class of a grain's flight, by the size of its bridged cluster (1: free)."""
    return C_FLIGHT if size < 2 else _sized(C_FLIGHT2, size)


@jit
def chol_rows(R, Xn, nn, Xo, no):
    """R (k, k) upper triangular with R^T R = G  ->  the factor of
    G + sum_{r < nn} Xn_r Xn_r^T - sum_{r < no} Xo_r Xo_r^T (Xn, Xo overwritten).

    Givens rotations for the rows added, hyperbolic rotations for the rows removed, all
    rows swept together column by column (the same arithmetic as one row after another:
    a row's sweep at column j touches only row j of R).  The additions come first, so
    every intermediate matrix is at least G' (positive definite if G' is).  A downdate
    that fails (round-off on a numerically singular G') leaves NaN on the diagonal.
    """
    k = R.shape[0]
    for j in range(k):
        for r in range(nn + no):
            add = r < nn
            xj = Xn[r, j] if add else Xo[r - nn, j]
            if xj == 0.0:
                continue
            rjj = R[j, j]
            if add:
                rn = np.hypot(rjj, xj)
            else:
                rn = np.sqrt((rjj - xj) * (rjj + xj)) if abs(xj) < rjj else np.nan
            c = rn / rjj
            s = xj / rjj
            R[j, j] = rn
            ic = 1.0 / c
            if add:
                for col in range(j + 1, k):
                    rl = (R[j, col] + s * Xn[r, col]) * ic
                    R[j, col] = rl
                    Xn[r, col] = c * Xn[r, col] - s * rl
            else:
                q = r - nn
                for col in range(j + 1, k):
                    rl = (R[j, col] - s * Xo[q, col]) * ic
                    R[j, col] = rl
                    Xo[q, col] = c * Xo[q, col] - s * rl


@jit
def _book(R, Xn, Xo, nrows, acc, cls, off, sign, old):
    """Update R by the map whose changed rows (the first ``nrows``) were Xo and are Xn;
    add sign * the change of ln R_jj to acc[cls, off + j]."""
    k = R.shape[0]
    for j in range(k):
        old[j] = R[j, j]
    chol_rows(R, Xn, nrows, Xo, nrows)
    for j in range(k):
        acc[cls, off + j] += sign * np.log(R[j, j] / old[j])


@jit
def _flight(i, t, x, v, tl, T, B, RT, RB, acc, XT, XB, old, c):
    """:func:`advance` of grain i to t, booked as class c."""
    dt = t - tl[i]
    if dt == 0.0:
        return
    D = x.shape[1]
    k = T.shape[1]
    kb = B.shape[1]
    r = 2 * D * i
    for d in range(D):
        for a in range(k):
            XT[1, d, a] = T[r + d, a]
        for a in range(kb):
            XB[1, d, a] = B[r + D + d, a]
    TK.advance(i, t, x, v, tl, T, B)
    for d in range(D):
        for a in range(k):
            XT[0, d, a] = T[r + d, a]
        for a in range(kb):
            XB[0, d, a] = B[r + D + d, a]
    _book(RT, XT[0], XT[1], D, acc, c, 0, 1.0, old)
    if kb:
        _book(RB, XB[0], XB[1], D, acc, c, k, -1.0, old)


@jit
def _differences(M, ri, rj, X):
    """X[c] = (M[rj + c] - M[ri + c]) / sqrt 2 for c < 2 D (the rows a pair map changes)."""
    h = np.sqrt(0.5)
    for c in range(X.shape[0]):
        for a in range(M.shape[1]):
            X[c, a] = (M[rj + c, a] - M[ri + c, a]) * h


@jit
def replay_book(kind, times, ii, jj, normal, vib, vjb, via, vja, radius, cls, x, v, tl,
                box, T, B, diag, e0, e1, w, RT, RB, acc, XT, XB, old, fsize):
    """:func:`wetgas.tangent._kernels.replay` with every local map booked.

    ``cls`` (M,) is the class code of each event (:func:`classify`); RT (k, k) and RB
    (kb, kb) the Cholesky factors of T^T T and B^T B (updated in place); ``acc`` (classes,
    k + kb) receives the change of ln R_jj of every map, the adjoint's with the sign of
    its exponents (minus); XT (2, 2 D, k) and XB (2, 2 D, kb) scratch for the new and
    old rows, ``old`` (max(k, kb),); ``fsize`` (M, 2) the cluster sizes of i and j
    just before each event (:func:`classify`), which label the two grains' flights
    booked there (:func:`flight_class`).
    """
    D = x.shape[1]
    k = T.shape[1]
    kb = B.shape[1]
    m = 2 * D
    n = np.empty(D)
    u = np.empty(D)
    for e in range(e0, e1):
        i = ii[e]
        j = jj[e]
        _flight(i, times[e], x, v, tl, T, B, RT, RB, acc, XT, XB, old,
                flight_class(fsize[e, 0]))
        _flight(j, times[e], x, v, tl, T, B, RT, RB, acc, XT, XB, old,
                flight_class(fsize[e, 1]))
        fprime, vr, vr2 = TK.event_geometry(e, i, j, kind, normal, vib, vjb, via, vja,
                                            radius, x, v, box, diag, n, u)
        if fprime != 0.0:
            ri, rj = 2 * D * i, 2 * D * j
            _differences(T, ri, rj, XT[1])
            TK.event_map(i, j, radius[e], n, u, vr, vr2, fprime, T, w)
            _differences(T, ri, rj, XT[0])
            _book(RT, XT[0], XT[1], m, acc, cls[e], 0, 1.0, old)
            if kb:
                _differences(B, ri, rj, XB[1])
                TK.event_adjoint(i, j, radius[e], n, u, vr, vr2, fprime, B, w)
                _differences(B, ri, rj, XB[0])
                _book(RB, XB[0], XB[1], m, acc, cls[e], k, -1.0, old)
        for d in range(D):
            v[i, d] = via[e, d]
            v[j, d] = vja[e, d]


@jit
def sync_book(t, x, v, tl, T, B, RT, RB, acc, XT, XB, old, size):
    """:func:`wetgas.tangent._kernels.sync_all`, every grain's flight booked by the size
    of its cluster then (``size`` (N,), :func:`cluster_sizes`)."""
    for i in range(x.shape[0]):
        _flight(i, t, x, v, tl, T, B, RT, RB, acc, XT, XB, old, flight_class(size[i]))


@jit
def _cluster_size(a, nbr, deg, seen, stamp, stack):
    """Size of the connected component of grain a in the bridge graph."""
    seen[a] = stamp
    stack[0] = a
    top, size = 1, 1
    while top:
        top -= 1
        g = stack[top]
        for q in range(deg[g]):
            h = nbr[g, q]
            if seen[h] != stamp:
                seen[h] = stamp
                stack[top] = h
                top += 1
                size += 1
    return size


@jit
def _bonded(i, j, nbr, deg):
    for q in range(deg[i]):
        if nbr[i, q] == j:
            return True
    return False


@jit
def _unlink(i, j, nbr, deg):
    for q in range(deg[i]):
        if nbr[i, q] == j:
            deg[i] -= 1
            nbr[i, q] = nbr[i, deg[i]]
            return


@jit
def _link(i, j, nbr, deg):
    """Add the bridge i-j (growing the neighbour table when full); returns the table."""
    if max(deg[i], deg[j]) == nbr.shape[1]:
        grown = np.empty((nbr.shape[0], 2 * nbr.shape[1]), dtype=np.int64)
        grown[:, :nbr.shape[1]] = nbr
        nbr = grown
    nbr[i, deg[i]] = j
    deg[i] += 1
    nbr[j, deg[j]] = i
    deg[j] += 1
    return nbr


@jit
def classify(kind, ii, jj, n, bonds, out, fsize):
    """The class code of every logged event, from the bridge graph at its time.

    The graph starts from ``bonds`` (K, 2), the bridges of the state the log starts
    from, and follows the log: a capture adds its pair, a rupture removes it.  A contact
    (core or capture) of a bridged pair is ``core_bridge_s`` with s the size of the
    bridged cluster holding it (2, 3, >= 4), a reflection likewise ``reflection_s``; a
    contact of a pair not bridged to each other where either grain is bridged to a
    third is ``third_body``; other contacts are ``capture`` or ``core_free`` by their
    kind.  ``fsize`` (M, 2) receives the cluster sizes of i and j just before each event
    (1: a free grain).  Returns the final bridges as (nbr, deg).
    """
    nbr = np.empty((n, 4), dtype=np.int64)
    deg = np.zeros(n, dtype=np.int64)
    seen = np.zeros(n, dtype=np.int64)
    stack = np.empty(n, dtype=np.int64)
    for b in range(bonds.shape[0]):
        nbr = _link(bonds[b, 0], bonds[b, 1], nbr, deg)
    for e in range(kind.shape[0]):
        i, j, kd = ii[e], jj[e], kind[e]
        si = _cluster_size(i, nbr, deg, seen, 2 * e + 1, stack) if deg[i] else 1
        sj = _cluster_size(j, nbr, deg, seen, 2 * e + 2, stack) if deg[j] else 1
        fsize[e, 0] = si
        fsize[e, 1] = sj
        bonded = _bonded(i, j, nbr, deg)
        if kd == TK.T_CORE or kd == TK.T_CAPTURE:
            if bonded:
                c = _sized(C_BRIDGE2, si)
            elif deg[i] > 0 or deg[j] > 0:
                c = C_THIRD
            else:
                c = C_CAPTURE if kd == TK.T_CAPTURE else C_CORE
            if kd == TK.T_CAPTURE and not bonded:
                nbr = _link(i, j, nbr, deg)
        elif kd == TK.T_RUPTURE:
            c = C_RUPTURE
            _unlink(i, j, nbr, deg)
            _unlink(j, i, nbr, deg)
        elif kd == TK.T_REFLECT:
            c = _sized(C_REFLECT2, si)
        else:
            c = C_STEP
        out[e] = c
    return nbr, deg


@jit
def cluster_sizes(kind, ii, jj, n, bonds, e1, size):
    """``size`` (N,): every grain's bridged-cluster size (1: free) after events
    0 .. e1 - 1 of the log, the graph followed as in :func:`classify`."""
    nbr = np.empty((n, 4), dtype=np.int64)
    deg = np.zeros(n, dtype=np.int64)
    for b in range(bonds.shape[0]):
        nbr = _link(bonds[b, 0], bonds[b, 1], nbr, deg)
    for e in range(e1):
        i, j = ii[e], jj[e]
        if kind[e] == TK.T_CAPTURE and not _bonded(i, j, nbr, deg):
            nbr = _link(i, j, nbr, deg)
        elif kind[e] == TK.T_RUPTURE:
            _unlink(i, j, nbr, deg)
            _unlink(j, i, nbr, deg)
    seen = np.zeros(n, dtype=np.int64)
    stack = np.empty(n, dtype=np.int64)
    for g in range(n):
        size[g] = _cluster_size(g, nbr, deg, seen, g + 1, stack) if deg[g] else 1
