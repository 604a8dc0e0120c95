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
def advance(i, t, x, v, tl, T):
    """Bring particle i (and its rows of the tangent matrix) to time t by free flight."""
    dt = t - tl[i]
    if dt != 0.0:
        D = x.shape[1]
        k = T.shape[1]
        r = 2 * D * i
        for d in range(D):
            x[i, d] += v[i, d] * dt
            for a in range(k):
                T[r + d, a] += T[r + D + d, a] * dt
        tl[i] = t


@jit
def sync_all(t, x, v, tl, T):
    """Bring every particle to time t."""
    for i in range(x.shape[0]):
        advance(i, t, x, v, tl, T)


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
def replay(kind, times, ii, jj, normal, vib, vjb, via, vja, radius, x, v, tl, box,
           T, diag, e0, e1, w):
    """Replay logged events e0 .. e1 - 1 in order, carrying positions and the tangent
    matrix along.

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
    diag : float array (3,)
        Running maxima of |v_replay - v_logged|, |n_replay - n_logged| and
        | |r_replay| - radius | (the replay check).
    e0, e1 : int
        The range of events to replay.
    w : scratch, shape (2, k).
    """
    D = x.shape[1]
    n = np.empty(D)
    u = np.empty(D)
    for e in range(e0, e1):
        i = ii[e]
        j = jj[e]
        t = times[e]
        advance(i, t, x, v, tl, T)
        advance(j, t, x, v, tl, T)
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
        changed = vr2 != vr
        if changed and vr != 0.0 and vr2 != 0.0:
            k = kind[e]
            if k == T_CORE or k == T_CAPTURE:
                fprime = vr2 / vr
            else:
                fprime = vr / vr2
            event_map(i, j, radius[e], n, u, vr, vr2, fprime, T, w)
        for d in range(D):
            v[i, d] = via[e, d]
            v[j, d] = vja[e, d]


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
