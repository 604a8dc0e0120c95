"""Numba kernels of the tangent-space dynamics (arrays and scalars only; they trust input).

Conventions (equal masses m = 1, so a tangent vector's momentum part is dv):

* ``x (N, D)``, ``v (N, D)``: replayed positions and velocities, particle i stored at its
  local time ``tl[i]`` (lazy streaming, as in the engine).
* ``T (2 D N, k)``: k tangent vectors as the *columns* of one C-ordered matrix whose rows
  are particle-major: row ``2 D i + d`` is dq_{i,d}, row ``2 D i + D + d`` is dv_{i,d}.
  An event of i and j reads and writes the 4 D rows of the two particles, each a
  contiguous run of k numbers, so the loops over the k vectors are unit-stride (and
  vectorise); the vectors are stored at the particles' local times, free flight is
  dq += dv (t - tl).
* A pair event of i and j at separation s with unit normal n (i -> j), relative velocity
  u = v_j - v_i and radial speed v_r = u . n changes v_r into F(v_r); linearised

      dtau  = -(dr . n) / v_r                        dr = dq_j - dq_i, du = dv_j - dv_i
      dn    = (dr + u dtau) / s
      dv_r  = du . n + u . dn ;      dv_r' = F'(v_r) dv_r
      d(Du) = (dv_r' - dv_r) n + (v_r' - v_r) dn
      dv_i -= d(Du)/2,  dv_j += d(Du)/2
      dq_i -= Dv_i dtau, dq_j -= Dv_j dtau           Dv_j = -Dv_i = (v_r' - v_r) n / 2

  F'(v_r) = v_r'/v_r for a core (F = -e v_r) and v_r/v_r' for every rule that changes
  the radial kinetic energy by a fixed amount (F^2 = v_r^2 + c: rupture, step crossings,
  reflection c = 0), both read off the logged velocities.
"""

from __future__ import annotations

import numpy as np

from wetgas._jit import jit

# kernel event codes (the engine's LOG_* codes, see wetgas.sim._kernels)
T_CORE, T_CAPTURE, T_STEP_IN, T_STEP_OUT, T_RUPTURE, T_REFLECT = 1, 2, 3, 4, 5, 6
# diagnostics slots
G_VEL, G_NORMAL, G_RADIUS = 0, 1, 2


@jit
def _mi(d, L):
    """Minimum image of a coordinate difference."""
    return d - L * np.round(d / L)


@jit
def advance(i, t, x, v, tl, T, B):
    """Bring particle i (and its rows of T and of the adjoint matrix B) to time t by
    free flight: dq += dv dt in T, dv -= dq dt in B (the inverse transpose)."""
    dt = t - tl[i]
    if dt != 0.0:
        D = x.shape[1]
        k = T.shape[1]
        kb = B.shape[1]
        r = 2 * D * i
        for d in range(D):
            x[i, d] += v[i, d] * dt
            for a in range(k):
                T[r + d, a] += T[r + D + d, a] * dt
            for a in range(kb):
                B[r + D + d, a] -= B[r + d, a] * dt
        tl[i] = t


@jit
def sync_all(t, x, v, tl, T, B):
    """Bring every particle to time t."""
    for i in range(x.shape[0]):
        advance(i, t, x, v, tl, T, B)


@jit
def event_map(i, j, s, n, u, vr, vr2, fprime, T, w):
    """Apply the linearised pair map to all k columns (see the module docstring).

    ``w`` is scratch of shape (2, k): dtau and d(v_r) of each vector.
    """
    D = n.shape[0]
    k = T.shape[1]
    ri = 2 * D * i
    rj = 2 * D * j
    jump = vr2 - vr
    dtau = w[0]
    dvr = w[1]
    for a in range(k):
        dtau[a] = 0.0
        dvr[a] = 0.0
    for d in range(D):  # dtau = -(dr . n) / v_r, and du . n
        nd = n[d]
        for a in range(k):
            dtau[a] -= (T[rj + d, a] - T[ri + d, a]) * nd
            dvr[a] += (T[rj + D + d, a] - T[ri + D + d, a]) * nd
    inv_vr = 1.0 / vr
    for a in range(k):
        dtau[a] *= inv_vr
    inv_s = 1.0 / s
    for d in range(D):  # + u . dn,  dn = (dr + u dtau) / s
        ud = u[d]
        for a in range(k):
            dvr[a] += ud * (T[rj + d, a] - T[ri + d, a] + ud * dtau[a]) * inv_s
    c = fprime - 1.0
    for d in range(D):
        nd = n[d]
        ud = u[d]
        for a in range(k):
            dnd = (T[rj + d, a] - T[ri + d, a] + ud * dtau[a]) * inv_s
            half = 0.5 * (c * dvr[a] * nd + jump * dnd)
            shift = 0.5 * jump * nd * dtau[a]
            T[ri + D + d, a] -= half
            T[rj + D + d, a] += half
            T[ri + d, a] += shift
            T[rj + d, a] -= shift


@jit
def event_adjoint(i, j, s, n, u, vr, vr2, fprime, B, w):
    """Apply the inverse transpose of the linearised pair map to all columns of B.

    In relative coordinates (dr, du) the pair map is M = [[A, 0], [C, E]] with
    A = I + (jump / v_r) n n^T, E = I + (F' - 1) n n^T and
    C = ((F' - 1) n u^T + jump I) (I - u n^T / v_r) / s; the centre-of-mass
    coordinates are untouched.  On a dual vector with relative part
    (rho, mu) = ((b_qj - b_qi) / 2, (b_vj - b_vi) / 2), M^-T gives
    mu' = E^-1 mu and rho' = A^-1 (rho - C^T mu'), and the pair's rows change by
    -+(rho' - rho), -+(mu' - mu) (docs/tangent.md, "The adjoint maps").  With
    w = (F' - 1) u (n . mu') + jump mu' (so C^T mu' = (w - n (u . w) / v_r) / s) and
    u . n = v_r, every column needs only n . mu, u . mu and n . rho: ``w`` is scratch of
    shape (3, >= kb) for them, and the loops over the columns are innermost (unit-stride).
    """
    D = n.shape[0]
    kb = B.shape[1]
    ri = 2 * D * i
    rj = 2 * D * j
    jump = vr2 - vr
    c = fprime - 1.0
    cf = c / fprime           # E^-1 = I - cf n n^T
    ja = jump / vr2           # A^-1 = I - ja n n^T  (1 + jump / v_r = v_r' / v_r)
    inv_s = 1.0 / s
    inv_vr = 1.0 / vr
    uu = 0.0
    for d in range(D):
        uu += u[d] * u[d]
    nmu = w[0]
    umu = w[1]
    nrho = w[2]
    for a in range(kb):
        nmu[a] = 0.0
        umu[a] = 0.0
        nrho[a] = 0.0
    for d in range(D):
        nd = 0.5 * n[d]
        ud = 0.5 * u[d]
        for a in range(kb):
            mu = B[rj + D + d, a] - B[ri + D + d, a]
            nmu[a] += nd * mu
            umu[a] += ud * mu
            nrho[a] += nd * (B[rj + d, a] - B[ri + d, a])
    for a in range(kb):
        nmu2 = nmu[a] / fprime                                        # n . mu'
        uw = c * uu * nmu2 + jump * (umu[a] - cf * vr * nmu[a])       # u . w
        nw = nmu2 * (c * vr + jump)                                   # n . w
        umu[a] = uw * inv_vr                                          # now (u . w) / v_r
        nrho[a] -= (nw - uw * inv_vr) * inv_s                         # now n . y
    for d in range(D):
        nd = n[d]
        ud = u[d]
        for a in range(kb):
            mu2 = 0.5 * (B[rj + D + d, a] - B[ri + D + d, a]) - cf * nd * nmu[a]
            wd = c * ud * nmu[a] / fprime + jump * mu2
            drho = -(wd - nd * umu[a]) * inv_s - ja * nd * nrho[a]
            dmu = -cf * nd * nmu[a]
            B[ri + d, a] -= drho
            B[rj + d, a] += drho
            B[ri + D + d, a] -= dmu
            B[rj + D + d, a] += dmu


@jit
def replay(kind, times, ii, jj, normal, vib, vjb, via, vja, radius, x, v, tl, box,
           T, B, diag, e0, e1, w):
    """Replay logged events e0 .. e1 - 1 in order, carrying positions, the tangent
    matrix and the adjoint matrix along.

    Parameters
    ----------
    kind, ii, jj : int64 arrays (M,)
        Event codes ``T_*`` and the pair (i, j), normal pointing i -> j.
    times : float array (M,)
        Event times, on the same clock as ``tl``.
    normal, vib, vjb, via, vja : float arrays (M, D)
        Logged unit normal and the velocities of i and j before and after.
    radius : float array (M,)
        Nominal event radius in sigma (1 for cores, R_k for steps, r_crit for ruptures).
    x, v, tl : replay state (updated in place); ``box`` (D,) the periodic box.
    T : (2 D N, k) tangent matrix (module docstring; updated in place).
    B : (2 D N, kb) adjoint matrix, carried by the inverse-transpose maps (same row
        layout; kb = 0 for none).
    diag : float array (3,)
        Running maxima of |v_replay - v_logged|, |n_replay - n_logged| and
        | |r_replay| - radius | (the replay check).
    e0, e1 : int
        The range of events to replay.
    w : scratch, shape (3, max(k, kb)).
    """
    D = x.shape[1]
    n = np.empty(D)
    u = np.empty(D)
    for e in range(e0, e1):
        i = ii[e]
        j = jj[e]
        advance(i, times[e], x, v, tl, T, B)
        advance(j, times[e], x, v, tl, T, B)
        fprime, vr, vr2 = event_geometry(e, i, j, kind, normal, vib, vjb, via, vja, radius,
                                         x, v, box, diag, n, u)
        if fprime != 0.0:
            event_map(i, j, radius[e], n, u, vr, vr2, fprime, T, w)
            if B.shape[1]:
                event_adjoint(i, j, radius[e], n, u, vr, vr2, fprime, B, w)
        for d in range(D):
            v[i, d] = via[e, d]
            v[j, d] = vja[e, d]


@jit
def event_geometry(e, i, j, kind, normal, vib, vjb, via, vja, radius, x, v, box, diag,
                   n, u):
    """The replay check of event e (i and j brought to its time) and its map's data.

    Updates the running maxima ``diag``, writes the logged unit normal into ``n`` and the
    relative velocity before into ``u``, and returns (F'(v_r), v_r, v_r') (module
    docstring), F' = 0.0 where the event leaves the radial speed unchanged (no map).
    """
    D = x.shape[1]
    r2 = 0.0
    for d in range(D):
        diag[G_VEL] = max(diag[G_VEL], abs(v[i, d] - vib[e, d]),
                          abs(v[j, d] - vjb[e, d]))
        rd = _mi(x[j, d] - x[i, d], box[d])
        n[d] = rd
        r2 += rd * rd
    s = np.sqrt(r2)
    diag[G_RADIUS] = max(diag[G_RADIUS], abs(s - radius[e]))
    vr = 0.0
    vr2 = 0.0
    for d in range(D):
        n[d] /= s
        diag[G_NORMAL] = max(diag[G_NORMAL], abs(n[d] - normal[e, d]))
        n[d] = normal[e, d]
        u[d] = vjb[e, d] - vib[e, d]
        vr += u[d] * n[d]
        vr2 += (vja[e, d] - via[e, d]) * n[d]
    if vr2 == vr or vr == 0.0 or vr2 == 0.0:
        return 0.0, vr, vr2
    k = kind[e]
    if k == T_CORE or k == T_CAPTURE:
        return vr2 / vr, vr, vr2
    return vr / vr2, vr, vr2


@jit
def to_matrix(Y, N, D, T):
    """Public vectors Y (k, 2 D N), (dq, dp) blocks in particle order -> T (2 D N, k)."""
    k = Y.shape[0]
    ND = N * D
    for i in range(N):
        for s in range(2):
            for d in range(D):
                r = 2 * D * i + s * D + d
                c = s * ND + i * D + d
                for a in range(k):
                    T[r, a] = Y[a, c]


@jit
def from_matrix(T, N, D, Y):
    """The inverse of :func:`to_matrix` (an exact permutation)."""
    k = Y.shape[0]
    ND = N * D
    for i in range(N):
        for s in range(2):
            for d in range(D):
                r = 2 * D * i + s * D + d
                c = s * ND + i * D + d
                for a in range(k):
                    Y[a, c] = T[r, a]
