"""Numba kernels of the event-driven engine (arrays and scalars only; they trust input).

Algorithm (see :mod:`wetgas.sim.engine` for the public side and the docs):

* One 64-byte record per particle, ``P[i] = (x, y, z, vx, vy, vz, t_i, count_i)``:
  everything needed to extrapolate a neighbour and check its collision counter is one
  cache line.  Lazy streaming: particle i is stored at its local time ``t_i``; anyone
  needing it later extrapolates ``x + v (t - t_i)``.  2-D runs carry z = 0, vz = 0 and
  one cell layer in z, so one compiled code path serves both dimensions.
* Neighbour spheres (Smallenburg-style, symmetric): every particle owns a sphere of
  radius ``delta`` around a point ``x0`` placed, when its list was last built,
  ``SPHERE_AHEAD * delta`` ahead of it along its velocity (so it flies through most of
  the sphere's diameter before it leaves: 40 % fewer rebuilds in a dilute gas); i and j are
  neighbours iff |x0_i - x0_j| < 1 + 2 delta.  Two particles can only touch while both
  are inside their spheres if they are neighbours, so collisions are searched among
  neighbours only, and a particle leaving its sphere is a bookkeeping event (REBUILD)
  that moves its sphere and updates both ends of the changed neighbour pairs.  The
  sphere centres live in a cell list of width >= 1 + 2 delta (changed only on REBUILD,
  so there are no cell-crossing events at all).
* One scheduled event per particle (the earliest of its core collisions, its bridge
  step events and its REBUILD), in an indexed 8-ary min-heap; an event involving a
  partner is invalid if the partner's collision counter changed since scheduling.
* Stable roots: "overlapping and approaching means now"; no jitter.  Bridged pairs
  carry their staircase region, and a boundary event is scheduled only in the
  direction the region allows, so no event can re-trigger itself.
* Bridged pairs (the hysteretic square well / staircase): per-particle bond slots
  (partner, region, first-arrival flag), both ends kept identical.  A bridged pair in
  region s (between radii R[s] and R[s+1], R[0] = 1 the core, R[K] = r_crit) has a
  STEP_OUT event at R[s+1] (crossing costs dE[s] of radial kinetic energy; at R[K] this
  is the rupture) and for s >= 1 a STEP_IN event at R[s] (gains dE[s-1]).

Status codes returned by :func:`run_events` are the module constants ``ST_*``.

Every kernel is compiled with ``_nrt=False``: none allocates an array (scratch space is
passed in), and without numba's runtime no helper call increfs and decrefs its array
arguments with atomic instructions (those were 23 % of the run time, ``perf``).
"""

from __future__ import annotations

import numpy as np

from wetgas._jit import jit, prefetch_row

# event kinds (scheduled)
EV_NONE, EV_CORE, EV_STEP_IN, EV_STEP_OUT, EV_REBUILD = 0, 1, 2, 3, 4
# logged physical event kinds
LOG_CORE, LOG_CAPTURE, LOG_STEP_IN, LOG_STEP_OUT, LOG_RUPTURE, LOG_REFLECT = 1, 2, 3, 4, 5, 6
# status codes
ST_COLLISIONS, ST_TIME, ST_EVENTS, ST_LOG_FULL, ST_NL_FULL, ST_BONDS_FULL = 0, 1, 2, 3, 4, 5
ST_NO_EVENT, ST_CELL_FULL, ST_POOL_FULL, ST_CELL_POOL_FULL, ST_BOND_POOL_FULL = 6, 7, 8, 9, 10

# counter slots (cnt array)
C_EVENTS, C_COLL, C_CAPT, C_RUPT, C_REFL, C_STEPX, C_SCAT, C_BOUND = 0, 1, 2, 3, 4, 5, 6, 7
C_REBUILD, C_INVALID, C_NLOG, C_FREE, C_PAIRFREE = 8, 9, 10, 11, 12
N_CNT = 16
COUNTER_SLOTS = {"events": C_EVENTS, "collisions": C_COLL, "captures": C_CAPT,
                 "ruptures": C_RUPT, "reflections": C_REFL, "step_crossings": C_STEPX,
                 "new_bridges_scattered": C_SCAT, "new_bridges_bound": C_BOUND,
                 "rebuilds": C_REBUILD, "invalidated": C_INVALID}
# accumulator slots (acc array): dissipated energy and streamed free-flight moments
A_DISS, A_FT, A_FT2, A_FP, A_FP2, A_PT, A_PT2, A_XI, A_XI2 = 0, 1, 2, 3, 4, 5, 6, 7, 8
N_ACC = 16
# float parameters (fp array)
P_LX, P_LY, P_LZ, P_DELTA, P_REST, P_AHEAD, P_VEL0 = 0, 1, 2, 3, 4, 5, 6
N_FP = 8
#: Default placement of a new neighbour sphere: its centre lies SPHERE_AHEAD * delta
#: ahead of the particle along its velocity (see ``_centre``).
SPHERE_AHEAD = 0.9
# per-particle observable columns (obs array)
O_TLAST, O_TVC, O_PATH = 0, 1, 2


@jit(_nrt=False)
def _mi(d, L):
    """Minimum image of a coordinate difference with |d| < 1.5 L.

    Every difference the kernels form qualifies: stored positions are wrapped into
    [0, L), and a particle extrapolated lazily has moved less than 2 delta < L / 2 since
    it was stored (it is still inside its neighbour sphere).
    """
    h = 0.5 * L
    if d > h:
        return d - L
    if d < -h:
        return d + L
    return d


@jit(_nrt=False)
def _wrap(x, L):
    """Wrap x into [0, L) for -L <= x < 2 L."""
    if x < 0.0:
        x += L
    if x >= L:  # also catches -tiny + L rounding to L
        x -= L
    return x


@jit(_nrt=False)
def _advance(i, t, P, fp):
    """Bring particle i to time t (lazy streaming)."""
    dt = t - P[i, 6]
    if dt != 0.0:
        P[i, 0] = _wrap(P[i, 0] + P[i, 3] * dt, fp[P_LX])
        P[i, 1] = _wrap(P[i, 1] + P[i, 4] * dt, fp[P_LY])
        P[i, 2] = _wrap(P[i, 2] + P[i, 5] * dt, fp[P_LZ])
        P[i, 6] = t


# -- indexed 8-ary min-heap over particles ------------------------------------------------
# heap[k]: particle at heap slot k, hkey[k]: its event time (stored beside it so a sift
# reads one cache line of eight children: the engine aligns hkey so that hkey[8 k + 1]
# starts a 64-byte line), hidx[i]: slot of particle i.  Eight children halve the depth of
# a 4-ary heap's sift-down (5 levels at N = 32 000 instead of 7.5), at one line each.
HEAP_SHIFT = 3  # log2 of the arity


@jit(_nrt=False)
def _sift_up(k, t, p, heap, hkey, hidx):
    while k > 0:
        parent = (k - 1) >> HEAP_SHIFT
        if hkey[parent] <= t:
            break
        q = heap[parent]
        heap[k] = q
        hkey[k] = hkey[parent]
        hidx[q] = k
        k = parent
    heap[k] = p
    hkey[k] = t
    hidx[p] = k


@jit(_nrt=False)
def _sift_down(k, t, p, heap, hkey, hidx, n):
    while True:
        c = (k << HEAP_SHIFT) + 1
        if c >= n:
            break
        m = c
        tm = hkey[c]
        e = c + (1 << HEAP_SHIFT)
        if e > n:
            e = n
        # the next level's line is that of one of these eight children's children: ask
        # for all of them, so that its miss overlaps with this level's
        if (c << HEAP_SHIFT) + 1 < n:
            for cc in range(c, e):
                prefetch_row(hkey, np.uint64((cc << HEAP_SHIFT) + 1))
        for cc in range(c + 1, e):
            if hkey[cc] < tm:
                tm = hkey[cc]
                m = cc
        if tm >= t:
            break
        q = heap[m]
        heap[k] = q
        hkey[k] = tm
        hidx[q] = k
        k = m
    heap[k] = p
    hkey[k] = t
    hidx[p] = k


@jit(_nrt=False)
def _heap_fix(i, heap, hkey, hidx, evt):
    """Move particle i to its place after its key changed to evt[i]."""
    k = hidx[i]
    t = evt[i]
    if k > 0 and hkey[(k - 1) >> HEAP_SHIFT] > t:
        _sift_up(k, t, i, heap, hkey, hidx)
    else:
        _sift_down(k, t, i, heap, hkey, hidx, heap.shape[0])


@jit(_nrt=False)
def _next_guess(heap, hkey):
    """Particle at the earliest of the root's children: the next event's, unless the one
    being processed reschedules a particle before it (-1 for a heap of one)."""
    n = heap.shape[0]
    if n < 2:
        return -1
    m = 1
    tm = hkey[1]
    for c in range(2, min(n, 9)):
        if hkey[c] < tm:
            tm = hkey[c]
            m = c
    return heap[m]


@jit(_nrt=False)
def _ask_first(q, P, ev, NL):
    """Prefetch what the next event (of particle q, a guess) reads first."""
    if q >= 0:
        prefetch_row(ev, np.uint64(q))
        prefetch_row(P, np.uint64(q))
        prefetch_row(NL, np.uint64(q))


@jit(_nrt=False)
def _ask_partner(q, P, ev, NL, obs):
    """Prefetch the records of q's scheduled partner (q's event record has arrived) and,
    for a pair event, both particles' observables."""
    if q >= 0 and ev[q, 0] != EV_REBUILD:
        j = ev[q, 1]
        if j >= 0:
            prefetch_row(P, np.uint64(j))
            prefetch_row(NL, np.uint64(j))
            prefetch_row(obs, np.uint64(q))
            prefetch_row(obs, np.uint64(j))


@jit(_nrt=False)
def _heapify(heap, hkey, hidx, evt):
    n = heap.shape[0]
    for k in range(n):
        heap[k] = k
        hkey[k] = evt[k]
        hidx[k] = k
    for k in range((n - 2) >> HEAP_SHIFT, -1, -1):
        _sift_down(k, hkey[k], heap[k], heap, hkey, hidx, n)


# -- event prediction --------------------------------------------------------------------
@jit(_nrt=False)
def _relative(j, t, xi, yi, zi, ux, uy, uz, P, fp):
    """Position (minimum image) and velocity of particle j relative to a particle at
    (xi, yi, zi) with velocity (ux, uy, uz), at time t (j extrapolated lazily)."""
    dtj = t - P[j, 6]
    dx = _mi(P[j, 0] + P[j, 3] * dtj - xi, fp[P_LX])
    dy = _mi(P[j, 1] + P[j, 4] * dtj - yi, fp[P_LY])
    dz = _mi(P[j, 2] + P[j, 5] * dtj - zi, fp[P_LZ])
    return dx, dy, dz, P[j, 3] - ux, P[j, 4] - uy, P[j, 5] - uz


@jit(_nrt=False)
def _predict(i, t, P, x0, evt, ev, NL, OV, nb, brow, bp, bs, bpo, bso, fp, R):
    """Earliest event of particle i (up to date at t); writes evt[i], ev[i]."""
    Lx, Ly, Lz = fp[P_LX], fp[P_LY], fp[P_LZ]
    xi, yi, zi = P[i, 0], P[i, 1], P[i, 2]
    ux, uy, uz = P[i, 3], P[i, 4], P[i, 5]
    best = np.inf
    kind = EV_NONE
    partner = -1
    slot = -1
    if bp.shape[1] > 0:  # wet: the bond rows are read after the neighbours; ask now
        prefetch_row(bp, np.uint64(i))
        prefetch_row(bs, np.uint64(i))
    # leaving the neighbour sphere: larger root of |p + u s| = delta
    u2 = ux * ux + uy * uy + uz * uz
    if u2 > 0.0:
        px = _mi(xi - x0[i, 0], Lx)
        py = _mi(yi - x0[i, 1], Ly)
        pz = _mi(zi - x0[i, 2], Lz)
        delta = fp[P_DELTA]
        c = px * px + py * py + pz * pz - delta * delta
        pu = px * ux + py * uy + pz * uz
        if c >= 0.0:
            s = 0.0
        else:
            disc = pu * pu - u2 * c
            if pu > 0.0:
                s = -c / (pu + np.sqrt(disc))
            else:
                s = (-pu + np.sqrt(disc)) / u2
        best = t + s
        kind = EV_REBUILD
    # core collisions with neighbours (bridged or not: the core is the same)
    for k in range(NL[i, 0]):
        j = _nl_at(i, k, NL, OV)
        dx, dy, dz, dvx, dvy, dvz = _relative(j, t, xi, yi, zi, ux, uy, uz, P, fp)
        # branch-free up to the (rarely taken) final test, so that the loads of the
        # next neighbours' records are not thrown away by mispredicted branches
        b = dx * dvx + dy * dvy + dz * dvz
        c = dx * dx + dy * dy + dz * dz - 1.0
        dv2 = dvx * dvx + dvy * dvy + dvz * dvz
        disc = b * b - dv2 * c
        s = c / (-b + np.sqrt(max(disc, 0.0)))
        s = s if c > 0.0 else 0.0  # overlapping and approaching means now
        hit = (b < 0.0) & (disc >= 0.0)
        if hit & (t + s < best):
            best = t + s
            kind = EV_CORE
            partner = j
            slot = -1
    # bridge boundaries
    for k in range(nb[i]):
        j = _tier(i, k, bp, bpo, brow)
        st = _tier(i, k, bs, bso, brow)
        dx, dy, dz, dvx, dvy, dvz = _relative(j, t, xi, yi, zi, ux, uy, uz, P, fp)
        b = dx * dvx + dy * dvy + dz * dvz
        r2 = dx * dx + dy * dy + dz * dz
        dv2 = dvx * dvx + dvy * dvy + dvz * dvz
        if dv2 == 0.0:
            continue
        # outward boundary R[st + 1]
        ro = R[st + 1]
        c = r2 - ro * ro
        if b > 0.0:
            if c >= 0.0:
                s = 0.0
            else:
                s = -c / (b + np.sqrt(b * b - dv2 * c))
        else:
            disc = b * b - dv2 * c
            if disc < 0.0:
                disc = 0.0  # grazing outside (round-off only): act at closest approach
            s = (-b + np.sqrt(disc)) / dv2
        if t + s < best:
            best = t + s
            kind = EV_STEP_OUT
            partner = j
            slot = k
        # inward boundary R[st] (a step, not the core)
        if st >= 1 and b < 0.0:
            ri = R[st]
            c = r2 - ri * ri
            if c <= 0.0:
                s = 0.0
            else:
                disc = b * b - dv2 * c
                if disc < 0.0:
                    continue
                s = c / (-b + np.sqrt(disc))
            if t + s < best:
                best = t + s
                kind = EV_STEP_IN
                partner = j
                slot = k
    evt[i] = best
    ev[i, 0] = kind
    ev[i, 1] = partner
    ev[i, 2] = P[partner, 7] if partner >= 0 else 0
    ev[i, 3] = slot


# -- cells and neighbour spheres ---------------------------------------------------------
@jit(_nrt=False)
def _centre(i, P, fp):
    """Centre of a new neighbour sphere for particle i: ahead of it along its velocity.

    The centre is ``x + a delta v/|v|`` (a = fp[P_AHEAD] < 1, wrapped into the box), so a
    particle flying straight crosses (1 + a) delta of its sphere before it leaves it,
    instead of delta for a sphere centred on it.  Correctness needs only that a particle
    is inside its own sphere (|x - x0| <= delta) whenever it can collide; where the
    centre sits does not matter.  A resting particle gets a centred sphere.
    """
    x, y, z = P[i, 0], P[i, 1], P[i, 2]
    ux, uy, uz = P[i, 3], P[i, 4], P[i, 5]
    u2 = ux * ux + uy * uy + uz * uz
    if u2 > 0.0:
        f = fp[P_AHEAD] * fp[P_DELTA] / np.sqrt(u2)
        x = _wrap(x + f * ux, fp[P_LX])
        y = _wrap(y + f * uy, fp[P_LY])
        z = _wrap(z + f * uz, fp[P_LZ])
    return x, y, z



# Cells: one flat float32 table cf[c * S + k, :] of S slots per cell (S = ncell[3], one
# cache line for a typical cell), read as int32 through ci (same memory).  Slot 0 of
# cell c holds its count in ci[c * S, 0] and its overflow row in ci[c * S, 1]; an entry
# is a float32 sphere centre cf[., 0:3] and an id ci[., 3].  Entries 0 .. S - 2 sit in
# slots 1 .. S - 1, the rest in the cell's overflow row: slots r * S2 .. of the table
# co / coi (S2 = ncell[4]), taken from the free rows cof[1 .. cof[0]] when the cell
# outgrows its line and returned when it shrinks back.  Particle i is an entry of the
# cell of its sphere centre x0[i] (:func:`_cell_of`, recomputed: x0 changes only when the
# sphere moves), found by scanning that cell (:func:`_cell_find`: the line it reads is
# the line it writes); the entries' order does not depend on which overflow row a cell
# holds.
@jit(_nrt=False)
def _cell_of(x, y, z, ncell, fp):
    cx = int(x / fp[P_LX] * ncell[0])
    cy = int(y / fp[P_LY] * ncell[1])
    cz = int(z / fp[P_LZ] * ncell[2])
    if cx >= ncell[0]:
        cx = ncell[0] - 1
    if cy >= ncell[1]:
        cy = ncell[1] - 1
    if cz >= ncell[2]:
        cz = ncell[2] - 1
    return (cz * ncell[1] + cy) * ncell[0] + cx


@jit(_nrt=False)
def _cell_full(c, ci, cof, ncell):
    """ST_CELL_FULL if cell c cannot take one more entry, ST_CELL_POOL_FULL if it would
    need an overflow row and none is free, else 0."""
    k = ci[c * ncell[3], 0]
    if k >= ncell[3] - 1 + ncell[4]:
        return ST_CELL_FULL
    if k == ncell[3] - 1 and cof[0] == 0:
        return ST_CELL_POOL_FULL
    return 0


@jit(_nrt=False)
def _cell_put(c, k, x, y, z, j, cf, ci, co, coi, ncell):
    """Write entry k of cell c (k < count, or k = count with its row taken)."""
    b = c * ncell[3]
    p = ncell[3] - 1
    if k < p:
        e = b + 1 + k
        cf[e, 0], cf[e, 1], cf[e, 2] = x, y, z
        ci[e, 3] = j
    else:
        e = ci[b, 1] * ncell[4] + k - p
        co[e, 0], co[e, 1], co[e, 2] = x, y, z
        coi[e, 3] = j


@jit(_nrt=False)
def _cell_get(c, k, cf, ci, co, coi, ncell):
    """Entry k of cell c: its centre and id."""
    b = c * ncell[3]
    p = ncell[3] - 1
    if k < p:
        e = b + 1 + k
        return cf[e, 0], cf[e, 1], cf[e, 2], ci[e, 3]
    e = ci[b, 1] * ncell[4] + k - p
    return co[e, 0], co[e, 1], co[e, 2], coi[e, 3]


@jit(_nrt=False)
def _cell_insert(i, c, x0, cf, ci, co, coi, cof, ncell):
    """Append i to cell c (the caller checked :func:`_cell_full`)."""
    b = c * ncell[3]
    k = ci[b, 0]
    if k == ncell[3] - 1:  # the line is full: continue in an overflow row
        f = cof[0]
        ci[b, 1] = cof[f]
        cof[0] = f - 1
    _cell_put(c, k, x0[i, 0], x0[i, 1], x0[i, 2], i, cf, ci, co, coi, ncell)
    ci[b, 0] = k + 1


@jit(_nrt=False)
def _cell_find(c, i, ci, coi, ncell):
    """Entry of particle i in cell c (it is there)."""
    b = c * ncell[3]
    p = ncell[3] - 1
    n = ci[b, 0]
    for k in range(min(n, p)):
        if ci[b + 1 + k, 3] == i:
            return k
    r = ci[b, 1] * ncell[4]
    for k in range(n - p):
        if coi[r + k, 3] == i:
            return p + k
    return -1


@jit(_nrt=False)
def _cell_remove(i, c, cf, ci, co, coi, cof, ncell):
    """Remove i from its cell c; the cell's last entry takes its slot."""
    k = _cell_find(c, i, ci, coi, ncell)
    b = c * ncell[3]
    last = ci[b, 0] - 1
    if k != last:
        x, y, z, j = _cell_get(c, last, cf, ci, co, coi, ncell)
        _cell_put(c, k, x, y, z, j, cf, ci, co, coi, ncell)
    if last == ncell[3] - 1:  # the line holds the cell again: return its overflow row
        f = cof[0] + 1
        cof[f] = ci[b, 1]
        cof[0] = f
    ci[b, 0] = last


@jit(_nrt=False)
def _axis_gaps(f, w, n):
    """Squared gaps from a point at f in [0, w) of its cell to the cells -1 and +1.

    inf marks a cell not to scan: with fewer than 3 cells along the axis the -1 cell is
    the +1 cell (n = 2) or the point's own (n = 1); those have gap 0 (no trimming).
    """
    if n >= 3:
        return f * f, (w - f) * (w - f)
    if n == 2:
        return np.inf, 0.0
    return np.inf, np.inf


@jit(_nrt=False)
def _axis_step(a, k0, n, gm, gp):
    """Offset a - 1 (a = 0, 1, 2) from cell k0 of n along one axis: (squared gap, cell),
    the cell wrapped without integer division."""
    if a == 0:
        return gm, (k0 - 1 if k0 > 0 else n - 1)
    if a == 1:
        return 0.0, k0
    return gp, (k0 + 1 if k0 + 1 < n else 0)


@jit(_nrt=False)
def _stencil(x, y, z, c, ci, ncell, fp, lim, sc):
    """Cells around c that come closer than sqrt(lim) to (x, y, z): writes the indices
    of their count slots to sc (z, y, x order) and returns how many.

    Of the 27 surrounding cells only those whose box comes that close are kept (about
    21 of 27 on average: the Steiner volume of a cube dilated by a ball of radius = cell
    width).  Each kept cell's first cache line is prefetched, so that the scattered
    misses of the scan that follows overlap instead of queueing (20 % of the dilute
    gas's run time, docs/performance.md).
    """
    nx, ny, nz, S = ncell[0], ncell[1], ncell[2], ncell[3]
    kz0 = c // (nx * ny)
    r = c - kz0 * (nx * ny)
    ky0 = r // nx
    kx0 = r - ky0 * nx
    wx, wy, wz = fp[P_LX] / nx, fp[P_LY] / ny, fp[P_LZ] / nz
    gxm, gxp = _axis_gaps(x - kx0 * wx, wx, nx)
    gym, gyp = _axis_gaps(y - ky0 * wy, wy, ny)
    gzm, gzp = _axis_gaps(z - kz0 * wz, wz, nz)
    n = 0
    for a in range(3):
        gz2, kz = _axis_step(a, kz0, nz, gzm, gzp)
        if gz2 >= lim:
            continue
        for bb in range(3):
            gy2, ky = _axis_step(bb, ky0, ny, gym, gyp)
            gy2 += gz2
            if gy2 >= lim:
                continue
            row = (kz * ny + ky) * nx
            for cc in range(3):
                gx2, kx = _axis_step(cc, kx0, nx, gxm, gxp)
                if gy2 + gx2 >= lim:
                    continue
                q = (row + kx) * S
                prefetch_row(ci, np.uint64(q))
                sc[n] = q
                n += 1
    return n


@jit(_nrt=False)
def _scan(i, x, y, z, cf, ci, e0, n, rn2, fp, buf, m):
    """Append the ids j != i of the n entries from slot e0 whose centres lie within
    sqrt(rn2) of (x, y, z) to buf[m:] (see :func:`_gather`); returns the new count."""
    Lx, Ly, Lz = fp[P_LX], fp[P_LY], fp[P_LZ]
    cap = buf.shape[0] - 1
    for k in range(n):
        e = e0 + np.uint64(k)
        dx = _mi(cf[e, 0] - x, Lx)
        dy = _mi(cf[e, 1] - y, Ly)
        dz = _mi(cf[e, 2] - z, Lz)
        j = ci[e, 3]
        # branch-free append: write always, advance only for a neighbour
        buf[m if m < cap else cap] = j
        m += (dx * dx + dy * dy + dz * dz < rn2) & (j != i)
    return m


@jit(_nrt=False)
def _gather(i, x, y, z, c, cf, ci, co, coi, ncell, fp, buf, sc):
    """Particles j != i with sphere centre within 1 + 2 delta of (x, y, z), into buf.

    c is the cell of (x, y, z); sc is scratch for the 27 cells (see :func:`_stencil`).
    Returns the count (it may exceed buf's length - 1: then only the count is
    meaningful; the last slot of buf is scratch).
    """
    Lx, Ly, Lz = fp[P_LX], fp[P_LY], fp[P_LZ]
    # the cells store float32 centres: each coordinate is off by at most half a float32
    # ulp, 6e-8 L, so the distance by at most 1.04e-7 L; the test is widened by twice
    # that, which keeps the lists a superset of the exact ones (extra pairs are harmless)
    rn = 1.0 + 2.0 * fp[P_DELTA] + 2.1e-7 * max(Lx, Ly, Lz)
    rn2 = rn * rn
    lim = (rn + 1e-9) * (rn + 1e-9)  # cells are skipped conservatively (round-off)
    ncells = _stencil(x, y, z, c, ci, ncell, fp, lim, sc)
    p = ncell[3] - 1
    m = 0
    for a in range(ncells):
        # unsigned slot index: numba then emits no negative-index wraparound
        b = np.uint64(sc[a])
        n = ci[b, 0]
        m = _scan(i, x, y, z, cf, ci, b + np.uint64(1), min(n, p), rn2, fp, buf, m)
        if n > p:
            m = _scan(i, x, y, z, co, coi, np.uint64(ci[b, 1] * ncell[4]), n - p, rn2,
                      fp, buf, m)
    return m


# Neighbour lists: row NL[i] = (count, overflow row, entries 0 .. W - 3), whole cache
# lines sized for a typical list; a list longer than its row continues in row NL[i, 1]
# of the overflow table OV, taken from the pool of free rows ovf[1 .. ovf[0]] when the
# list outgrows NL[i] and returned when it shrinks back.  The entries' logical order
# (what a prediction scans) does not depend on which overflow row a list holds.
@jit(_nrt=False)
def _nl_at(i, k, NL, OV):
    """Entry k of i's neighbour list."""
    p = NL.shape[1] - 2
    if k < p:
        return NL[i, 2 + k]
    return OV[NL[i, 1], k - p]


@jit(_nrt=False)
def _nl_put(i, k, j, NL, OV):
    """Write j into entry k of i's list (k < count, or k = count with its row taken)."""
    p = NL.shape[1] - 2
    if k < p:
        NL[i, 2 + k] = j
    else:
        OV[NL[i, 1], k - p] = j


@jit(_nrt=False)
def _nl_append(i, j, NL, OV, ovf):
    """Append j to i's list (the caller checked the capacity and the free rows)."""
    m = NL[i, 0]
    if m == NL.shape[1] - 2:  # the row is full: continue in an overflow row
        f = ovf[0]
        NL[i, 1] = ovf[f]
        ovf[0] = f - 1
    _nl_put(i, m, j, NL, OV)
    NL[i, 0] = m + 1


@jit(_nrt=False)
def _nl_truncate(i, m, NL, ovf):
    """Shorten i's list to m entries, returning its overflow row if it needs none."""
    if NL[i, 0] > NL.shape[1] - 2 >= m:
        f = ovf[0] + 1
        ovf[f] = NL[i, 1]
        ovf[0] = f
    NL[i, 0] = m


@jit(_nrt=False)
def _nl_remove(j, i, NL, OV, ovf):
    """Remove i from j's list (swap with the last entry)."""
    m = NL[j, 0]
    for k in range(m):
        if _nl_at(j, k, NL, OV) == i:
            _nl_put(j, k, _nl_at(j, m - 1, NL, OV), NL, OV)
            _nl_truncate(j, m - 1, NL, ovf)
            return


@jit(_nrt=False)
def _nl_has(j, i, NL, OV):
    for k in range(NL[j, 0]):
        if _nl_at(j, k, NL, OV) == i:
            return True
    return False


@jit(_nrt=False)
def _rebuild_one(i, P, x0, cf, ci, co, coi, cof, ncell, NL, OV, ovf, fp, buf, sc):
    """Move i's sphere to its current position (see :func:`_centre`) and update both
    ends of its pairs.

    Returns 0, or ST_NL_FULL / ST_POOL_FULL / ST_CELL_FULL / ST_CELL_POOL_FULL with the
    state untouched.
    """
    x, y, z = _centre(i, P, fp)
    oc = _cell_of(x0[i, 0], x0[i, 1], x0[i, 2], ncell, fp)
    nc = _cell_of(x, y, z, ncell, fp)
    if nc != oc:
        code = _cell_full(nc, ci, cof, ncell)
        if code != 0:
            return code
    cap = NL.shape[1] - 2 + OV.shape[1]
    # the rows of the old neighbours' lists are edited below: ask for them now
    for k in range(NL[i, 0]):
        prefetch_row(NL, np.uint64(_nl_at(i, k, NL, OV)))
    m = _gather(i, x, y, z, nc, cf, ci, co, coi, ncell, fp, buf, sc)
    if m > cap or m >= buf.shape[0]:  # (buf holds m entries + scratch)
        return ST_NL_FULL
    for k in range(m):  # the new neighbours' lists and records (read by the prediction)
        prefetch_row(NL, np.uint64(buf[k]))
        prefetch_row(P, np.uint64(buf[k]))
    for k in range(m):
        j = buf[k]
        if NL[j, 0] >= cap and not _nl_has(j, i, NL, OV):
            return ST_NL_FULL
    if ovf[0] <= m:  # i's list and each of the m others may need an overflow row
        return ST_POOL_FULL
    x0[i, 0], x0[i, 1], x0[i, 2] = x, y, z
    if nc != oc:
        _cell_remove(i, oc, cf, ci, co, coi, cof, ncell)
        _cell_insert(i, nc, x0, cf, ci, co, coi, cof, ncell)
    else:
        _cell_put(oc, _cell_find(oc, i, ci, coi, ncell), x0[i, 0], x0[i, 1], x0[i, 2], i,
                  cf, ci, co, coi, ncell)
    for k in range(NL[i, 0]):
        _nl_remove(_nl_at(i, k, NL, OV), i, NL, OV, ovf)
    _nl_truncate(i, 0, NL, ovf)
    for k in range(m):
        j = buf[k]
        _nl_append(i, j, NL, OV, ovf)
        _nl_append(j, i, NL, OV, ovf)
    return 0


@jit(_nrt=False)
def build_all(P, x0, evt, ev, heap, hkey, hidx, NL, OV, ovf, cf, ci, co, coi, cof, ncell,
              nb, brow, bp, bs, bpo, bso, fp, R, buf, sc):
    """Rebuild cells, neighbour lists, every event and the heap from synced positions.

    All particles must be at the same local time.  Returns ST_NL_FULL / ST_POOL_FULL /
    ST_CELL_FULL / ST_CELL_POOL_FULL if an array is too small (the caller enlarges it
    and calls again), else 0.
    """
    N = P.shape[0]
    S = ncell[3]
    for e in range(0, cf.shape[0], S):
        ci[e, 0] = 0
    M = cof.shape[0] - 1  # every overflow row free, taken in a fixed order
    for q in range(M):
        cof[1 + q] = M - 1 - q
    cof[0] = M
    for i in range(N):
        x0[i, 0], x0[i, 1], x0[i, 2] = _centre(i, P, fp)
        c = _cell_of(x0[i, 0], x0[i, 1], x0[i, 2], ncell, fp)
        code = _cell_full(c, ci, cof, ncell)
        if code != 0:
            return code
        _cell_insert(i, c, x0, cf, ci, co, coi, cof, ncell)
    cap = NL.shape[1] - 2 + OV.shape[1]
    for i in range(N):
        NL[i, 0] = 0
    M = ovf.shape[0] - 1  # every overflow row free, taken in a fixed order
    for q in range(M):
        ovf[1 + q] = M - 1 - q
    ovf[0] = M
    for i in range(N):
        c = _cell_of(x0[i, 0], x0[i, 1], x0[i, 2], ncell, fp)
        m = _gather(i, x0[i, 0], x0[i, 1], x0[i, 2], c, cf, ci, co, coi, ncell, fp, buf, sc)
        if m > cap or m >= buf.shape[0]:  # (buf holds m entries + scratch)
            return ST_NL_FULL
        for k in range(m):
            j = buf[k]
            if j > i:
                if NL[i, 0] >= cap or NL[j, 0] >= cap:
                    return ST_NL_FULL
                if ovf[0] < 2:
                    return ST_POOL_FULL
                _nl_append(i, j, NL, OV, ovf)
                _nl_append(j, i, NL, OV, ovf)
    for i in range(N):
        _predict(i, P[i, 6], P, x0, evt, ev, NL, OV, nb, brow, bp, bs, bpo, bso, fp, R)
    _heapify(heap, hkey, hidx, evt)
    return 0


# -- bonds -------------------------------------------------------------------------------
# Bridges: grain i holds nb[i] of them, entry k its partner bp, staircase region bs and
# first-arrival flag bf; entries 0 .. p - 1 (p = bp.shape[1], a quarter cache line with
# the count and the row) in the grain's own rows, the rest in row brow[i] of the
# overflow tables bpo, bso, bfo, taken from the free rows bof[1 .. bof[0]] when a grain
# binds its (p + 1)-th partner and returned when it is back to p.  Both ends of a bridge
# are kept identical; the entries' order does not depend on which row a grain holds.
@jit(_nrt=False)
def _tier(i, k, a, ao, brow):
    """Entry k of grain i in a bridge table (a: its own rows, ao: the overflow rows)."""
    p = a.shape[1]
    if k < p:
        return a[i, k]
    return ao[brow[i], k - p]


@jit(_nrt=False)
def _tier_set(i, k, v, a, ao, brow):
    p = a.shape[1]
    if k < p:
        a[i, k] = v
    else:
        ao[brow[i], k - p] = v


@jit(_nrt=False)
def _bond_slot(i, j, nb, brow, bp, bpo):
    for k in range(nb[i]):
        if _tier(i, k, bp, bpo, brow) == j:
            return k
    return -1


@jit(_nrt=False)
def _bond_add(i, j, s, f, nb, brow, bp, bs, bf, bpo, bso, bfo, bof):
    """Append partner j in region s with flag f (the caller checked the capacity and,
    for a grain whose own rows are full, a free overflow row)."""
    k = nb[i]
    if k == bp.shape[1]:
        q = bof[0]
        brow[i] = bof[q]
        bof[0] = q - 1
    _tier_set(i, k, j, bp, bpo, brow)
    _tier_set(i, k, s, bs, bso, brow)
    _tier_set(i, k, f, bf, bfo, brow)
    nb[i] = k + 1


@jit(_nrt=False)
def _bond_del(i, k, nb, brow, bp, bs, bf, bpo, bso, bfo, bof):
    m = nb[i] - 1
    _tier_set(i, k, _tier(i, m, bp, bpo, brow), bp, bpo, brow)
    _tier_set(i, k, _tier(i, m, bs, bso, brow), bs, bso, brow)
    _tier_set(i, k, _tier(i, m, bf, bfo, brow), bf, bfo, brow)
    if m == bp.shape[1]:  # the own rows hold the grain again: return its overflow row
        q = bof[0] + 1
        bof[q] = brow[i]
        bof[0] = q
    nb[i] = m


@jit(_nrt=False)
def load_bonds(pairs, steps, pending, nb, brow, bp, bs, bf, bpo, bso, bfo, bof):
    """Enter bridges (i, j) with their regions and flags at both ends (the caller sized
    the capacity and the overflow rows)."""
    for q in range(pairs.shape[0]):
        i, j = pairs[q, 0], pairs[q, 1]
        _bond_add(i, j, steps[q], pending[q], nb, brow, bp, bs, bf, bpo, bso, bfo, bof)
        _bond_add(j, i, steps[q], pending[q], nb, brow, bp, bs, bf, bpo, bso, bfo, bof)


@jit(_nrt=False)
def bond_entries(nb, brow, bp, bs, bf, bpo, bso, bfo, ii, jj, ss, ff):
    """Every bridge entry, grain by grain in slot order: owner, partner, region, flag."""
    q = 0
    for i in range(nb.shape[0]):
        for k in range(nb[i]):
            ii[q] = i
            jj[q] = _tier(i, k, bp, bpo, brow)
            ss[q] = _tier(i, k, bs, bso, brow)
            ff[q] = _tier(i, k, bf, bfo, brow)
            q += 1


@jit(_nrt=False)
def rename_partners(nb, brow, bp, bpo, inv):
    """Partner j becomes inv[j] in every bridge entry (after a re-sort of the grains)."""
    for i in range(nb.shape[0]):
        for k in range(nb[i]):
            _tier_set(i, k, inv[_tier(i, k, bp, bpo, brow)], bp, bpo, brow)


# -- the event loop ----------------------------------------------------------------------
@jit(_nrt=False)
def _impulse(i, j, nx, ny, nz, dvr, P):
    """Change the radial relative velocity (v_j - v_i) . n by dvr, equal masses."""
    h = 0.5 * dvr
    P[i, 3] -= h * nx
    P[i, 4] -= h * ny
    P[i, 5] -= h * nz
    P[j, 3] += h * nx
    P[j, 4] += h * ny
    P[j, 5] += h * nz


@jit(_nrt=False)
def _speed(i, P):
    return np.sqrt(P[i, 3] ** 2 + P[i, 4] ** 2 + P[i, 5] ** 2)


@jit(_nrt=False)
def _path(i, t, P, obs):
    """Add the flight since the last velocity change to i's path (before a kick)."""
    obs[i, O_PATH] += _speed(i, P) * (t - obs[i, O_TVC])
    obs[i, O_TVC] = t


@jit(_nrt=False)
def run_events(P, x0, evt, ev, heap, hkey, hidx, NL, OV, ovf, cf, ci, co, coi, cof, ncell,
               nb, brow, bp, bs, bf, bpo, bso, bfo, bof, fp, R, dE, wet, obs, cnt, acc, clock,
               max_coll, t_stop, max_events, logi, logf, log_on, buf, sc):
    """Process events in time order until a limit or a capacity is reached.

    Stops *before* the next event if the collision counter has reached ``max_coll``,
    the next event is later than ``t_stop``, or ``max_events`` events were processed in
    this call; also before an event that would overflow the log, a neighbour list or a
    bond table, or the overflow rows of the lists or the bridges (state untouched; the
    caller grows the array and calls again).
    ``clock[0]`` holds the time of the last processed event.

    Returns
    -------
    int
        One of the ``ST_*`` codes.
    """
    K = dE.shape[0]
    rest = fp[P_REST]
    maxb = bp.shape[1] + bpo.shape[1]
    nproc = 0
    while True:
        i = heap[0]
        t = hkey[0]
        if cnt[C_COLL] >= max_coll:
            return ST_COLLISIONS
        if t > t_stop:
            return ST_TIME
        if nproc >= max_events:
            return ST_EVENTS
        if t == np.inf:
            return ST_NO_EVENT
        # the next event's chain of misses (its record, then its partner's) overlaps
        # with this one's work: ask for its first lines now, its partner's later
        nq = _next_guess(heap, hkey)
        _ask_first(nq, P, ev, NL)
        kind = ev[i, 0]
        j = ev[i, 1]
        if kind != EV_REBUILD and P[j, 7] != ev[i, 2]:
            # partner changed since scheduling: recompute i's event
            _advance(i, t, P, fp)
            _ask_partner(nq, P, ev, NL, obs)
            _predict(i, t, P, x0, evt, ev, NL, OV, nb, brow, bp, bs, bpo, bso, fp, R)
            _heap_fix(i, heap, hkey, hidx, evt)
            cnt[C_INVALID] += 1
            continue
        if kind == EV_REBUILD:
            _advance(i, t, P, fp)
            code = _rebuild_one(i, P, x0, cf, ci, co, coi, cof, ncell, NL, OV, ovf, fp, buf,
                                sc)
            if code != 0:
                return code
            clock[0] = t
            _ask_partner(nq, P, ev, NL, obs)
            _predict(i, t, P, x0, evt, ev, NL, OV, nb, brow, bp, bs, bpo, bso, fp, R)
            _heap_fix(i, heap, hkey, hidx, evt)
            cnt[C_REBUILD] += 1
            cnt[C_EVENTS] += 1
            nproc += 1
            continue
        # a pair event: both particles are predicted again at its end; ask for their
        # neighbours' records now, so those misses overlap with the event's work
        for k in range(NL[i, 0]):
            prefetch_row(P, np.uint64(_nl_at(i, k, NL, OV)))
        for k in range(NL[j, 0]):
            prefetch_row(P, np.uint64(_nl_at(j, k, NL, OV)))
        prefetch_row(hidx, np.uint64(j))  # j's heap slot, for its heap fix
        # check capacities before touching anything
        capture = False
        sj = -1
        si = -1
        if kind == EV_CORE:
            if wet:
                si = _bond_slot(i, j, nb, brow, bp, bpo)
                if si < 0:
                    capture = True
                    if nb[i] >= maxb or nb[j] >= maxb:
                        return ST_BONDS_FULL
                    p = bp.shape[1]
                    if (nb[i] == p) + (nb[j] == p) > bof[0]:
                        return ST_BOND_POOL_FULL
        if log_on and cnt[C_NLOG] >= logi.shape[0]:
            return ST_LOG_FULL
        _advance(i, t, P, fp)
        _advance(j, t, P, fp)
        clock[0] = t
        dx = _mi(P[j, 0] - P[i, 0], fp[P_LX])
        dy = _mi(P[j, 1] - P[i, 1], fp[P_LY])
        dz = _mi(P[j, 2] - P[i, 2], fp[P_LZ])
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        nx, ny, nz = dx / r, dy / r, dz / r
        vr = ((P[j, 3] - P[i, 3]) * nx + (P[j, 4] - P[i, 4]) * ny
              + (P[j, 5] - P[i, 5]) * nz)
        if log_on:
            q = cnt[C_NLOG]
            logf[q, 0] = t
            logf[q, 1], logf[q, 2], logf[q, 3] = nx, ny, nz
            for d in range(3):
                logf[q, 4 + d] = P[i, 3 + d]
                logf[q, 7 + d] = P[j, 3 + d]
        _path(i, t, P, obs)
        _path(j, t, P, obs)
        lk = 0
        if kind == EV_CORE:
            if vr < 0.0:
                # impacts slower than fp[P_VEL0] bounce elastically (no inelastic collapse)
                vnew = -rest * vr if -vr >= fp[P_VEL0] else -vr
                acc[A_DISS] += 0.25 * (vr * vr - vnew * vnew)
                _impulse(i, j, nx, ny, nz, vnew - vr, P)
            # free times and paths of the colliding pair (the paper's x_i)
            ti, tj = obs[i, O_TLAST], obs[j, O_TLAST]
            if ti > -np.inf:
                fti = t - ti
                acc[A_FT] += fti
                acc[A_FT2] += fti * fti
                acc[A_FP] += obs[i, O_PATH]
                acc[A_FP2] += obs[i, O_PATH] ** 2
                cnt[C_FREE] += 1
            if tj > -np.inf:
                ftj = t - tj
                acc[A_FT] += ftj
                acc[A_FT2] += ftj * ftj
                acc[A_FP] += obs[j, O_PATH]
                acc[A_FP2] += obs[j, O_PATH] ** 2
                cnt[C_FREE] += 1
            if ti > -np.inf and tj > -np.inf:
                tf = t - max(ti, tj)
                xi_ = abs(vr) * tf
                acc[A_PT] += tf
                acc[A_PT2] += tf * tf
                acc[A_XI] += xi_
                acc[A_XI2] += xi_ * xi_
                cnt[C_PAIRFREE] += 1
            obs[i, O_TLAST] = t
            obs[j, O_TLAST] = t
            obs[i, O_PATH] = 0.0
            obs[j, O_PATH] = 0.0
            cnt[C_COLL] += 1
            lk = LOG_CORE
            if capture:
                _bond_add(i, j, 0, 1, nb, brow, bp, bs, bf, bpo, bso, bfo, bof)
                _bond_add(j, i, 0, 1, nb, brow, bp, bs, bf, bpo, bso, bfo, bof)
                cnt[C_CAPT] += 1
                lk = LOG_CAPTURE
        else:
            si = ev[i, 3]
            sj = _bond_slot(j, i, nb, brow, bp, bpo)
            st = _tier(i, si, bs, bso, brow)
            if kind == EV_STEP_IN:
                # inward across R[st]: gain dE[st - 1]
                vnew = -np.sqrt(vr * vr + 4.0 * dE[st - 1])
                _impulse(i, j, nx, ny, nz, vnew - vr, P)
                _tier_set(i, si, st - 1, bs, bso, brow)
                _tier_set(j, sj, st - 1, bs, bso, brow)
                cnt[C_STEPX] += 1
                lk = LOG_STEP_IN
            else:
                cost = dE[st]
                if vr > 0.0 and vr * vr > 4.0 * cost:
                    vnew = np.sqrt(vr * vr - 4.0 * cost)
                    _impulse(i, j, nx, ny, nz, vnew - vr, P)
                    if st + 1 == K:  # rupture: the bridge's whole energy is dissipated
                        acc[A_DISS] += cost
                        for s2 in range(st):
                            acc[A_DISS] += dE[s2]
                        if _tier(i, si, bf, bfo, brow):
                            cnt[C_SCAT] += 1
                        _bond_del(i, si, nb, brow, bp, bs, bf, bpo, bso, bfo, bof)
                        _bond_del(j, sj, nb, brow, bp, bs, bf, bpo, bso, bfo, bof)
                        cnt[C_RUPT] += 1
                        lk = LOG_RUPTURE
                    else:
                        _tier_set(i, si, st + 1, bs, bso, brow)
                        _tier_set(j, sj, st + 1, bs, bso, brow)
                        cnt[C_STEPX] += 1
                        lk = LOG_STEP_OUT
                else:
                    vnew = -abs(vr)
                    c = r * r - R[st + 1] * R[st + 1]
                    if c > 0.0:  # numerically outside: make sure the pair heads back in
                        dv2 = ((P[j, 3] - P[i, 3]) ** 2 + (P[j, 4] - P[i, 4]) ** 2
                               + (P[j, 5] - P[i, 5]) ** 2)
                        vmin = np.sqrt(2.0 * c * dv2) / r
                        if -vnew < vmin:
                            vnew = -vmin
                    acc[A_DISS] -= 0.25 * (vnew * vnew - vr * vr)
                    _impulse(i, j, nx, ny, nz, vnew - vr, P)
                    if _tier(i, si, bf, bfo, brow):
                        cnt[C_BOUND] += 1
                        _tier_set(i, si, 0, bf, bfo, brow)
                        _tier_set(j, sj, 0, bf, bfo, brow)
                    cnt[C_REFL] += 1
                    lk = LOG_REFLECT
        P[i, 7] += 1
        P[j, 7] += 1
        cnt[C_EVENTS] += 1
        nproc += 1
        if log_on:
            q = cnt[C_NLOG]
            logi[q, 0] = lk
            logi[q, 1] = i
            logi[q, 2] = j
            sl = _bond_slot(i, j, nb, brow, bp, bpo)
            logi[q, 3] = _tier(i, sl, bs, bso, brow) if sl >= 0 else -1
            for d in range(3):
                logf[q, 10 + d] = P[i, 3 + d]
                logf[q, 13 + d] = P[j, 3 + d]
            cnt[C_NLOG] = q + 1
        _ask_partner(nq, P, ev, NL, obs)
        # j's heap fix compares its key with its parent's or its children's: ask now
        kj = hidx[j]
        prefetch_row(hkey, np.uint64(max(kj - 1, 0) >> HEAP_SHIFT))
        prefetch_row(hkey, np.uint64((kj << HEAP_SHIFT) + 1))
        _predict(i, t, P, x0, evt, ev, NL, OV, nb, brow, bp, bs, bpo, bso, fp, R)
        _heap_fix(i, heap, hkey, hidx, evt)
        _predict(j, t, P, x0, evt, ev, NL, OV, nb, brow, bp, bs, bpo, bso, fp, R)
        _heap_fix(j, heap, hkey, hidx, evt)


@jit(_nrt=False)
def permute_rows(a, order, seen, tmp):
    """Reorder the rows of a in place, row k becoming the old row order[k].

    Cycle by cycle, with one row of scratch (tmp) and a byte per row (seen): no copy of
    the array, whose size is the engine's peak memory at a synchronisation point.
    """
    n, w = a.shape[0], a.shape[1]
    for k in range(n):
        seen[k] = 0
    for s in range(n):
        if seen[s] or order[s] == s:
            continue
        for c in range(w):
            tmp[c] = a[s, c]
        k = s
        while True:
            seen[k] = 1
            src = order[k]
            if src == s:
                for c in range(w):
                    a[k, c] = tmp[c]
                break
            for c in range(w):
                a[k, c] = a[src, c]
            k = src


@jit(_nrt=False)
def sync_all(t, P, fp, obs):
    """Bring every particle to time t (positions and streamed path lengths)."""
    for i in range(P.shape[0]):
        _advance(i, t, P, fp)
        _path(i, t, P, obs)


@jit(_nrt=False)
def scale_velocities(f, t, P, fp, obs, evt, hkey):
    """Remove the mean velocity and multiply every velocity by f at time t, keeping the
    event queue valid.

    Positions are brought to t first; a trajectory with velocity f v reaches any event
    surface after (t_e - t) / f, so every pending time maps to t + (t_e - t) / f, which
    is monotone and keeps the heap order.  The mean velocity is zero up to round-off
    (collisions conserve momentum); it is removed because the kicks of a dissipating gas
    (f > 1) would otherwise amplify it geometrically until the centre of mass carries
    the kinetic energy.  A uniform shift leaves every pair event unchanged and moves a
    sphere exit by round-off, far inside the neighbour lists' widening.
    """
    N = P.shape[0]
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(N):
        _advance(i, t, P, fp)
        _path(i, t, P, obs)
        mx += P[i, 3]
        my += P[i, 4]
        mz += P[i, 5]
    mx /= N
    my /= N
    mz /= N
    for i in range(N):
        P[i, 3] = (P[i, 3] - mx) * f
        P[i, 4] = (P[i, 4] - my) * f
        P[i, 5] = (P[i, 5] - mz) * f
    g = 1.0 / f
    for i in range(evt.shape[0]):
        evt[i] = t + (evt[i] - t) * g
    for k in range(hkey.shape[0]):
        hkey[k] = t + (hkey[k] - t) * g
