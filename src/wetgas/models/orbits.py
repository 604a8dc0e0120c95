"""Closed-form and quadrature two-body orbits of the Capillary Model (reduced units).

Reduced units: lengths in sigma, relative speeds w = v / v_loss, energies in E_loss, times
in sigma / v_loss (E_loss = m v_loss^2 / 4).  After the first contact the relative motion has
energy w^2 - 1 in the effective potential w^2 b^2 / r^2 - g(r) (g: the model's depth
profile, :meth:`~wetgas.models.bridge.BridgeModel.depth`), so the squared radial speed is

    Q(r) = w^2 - 1 + g(r) - b^2 w^2 / r^2 = w^2 q(r),
    q(r) = 1 - b^2 / r^2 - (1 - g(r)) / w^2,

and the polar angle and time swept between radii are  int (b w / r^2) dr / sqrt(Q)  and
int dr / sqrt(Q).  Everything here is written with q, which stays finite in the dry limit
w = inf (there q = 1 - b^2 / r^2).

Scattering angle (derivation)
-----------------------------
The pair comes in on a straight line of impact parameter b; the polar angle of the
relative position turns by arcsin b up to the contact r = 1, where the hard core reverses
the radial velocity.  Inside the bridge it turns by the bridge angle
Phi = int_1^{r_c} (b w / r^2) dr / sqrt(Q) (monotone outward motion: Q > 0 on the whole
bridge for a scattering orbit).  After the rupture the speed is sqrt(w^2 - 1) = eps w with
the same angular momentum b w, i.e. a straight line of impact parameter b / eps, which
turns the polar angle by a further arcsin(b / (eps r_c)) out to infinity.  The deflection
of the relative velocity (the paper's theta, measured from e_x towards e_y) is pi minus the
total turn:

    theta = pi - arcsin b - arcsin(b / (eps r_c)) - Phi,   eps = sqrt(1 - 1 / w^2),

the paper's formula.  The square well's free flight inside the bridge and its radial
impulse at r_c give the same formula with Phi = arcsin b - arcsin(b / r_c).

Quadrature
----------
The integrands are 1 / sqrt(q) (or 1 / q^(3/2) for the derivatives) with near-singular
points where q is small: the contact r = 1 when b -> 1, the minimum of q near the critical
line (interior tangency: Extended model; end point r_c: Minimal model) and the turning
point r_max of a bound orbit (an inverse-square-root end point, close to a double root near
the critical line).  The interval is cut at the minimum of q and at the middle of each
piece; each half is mapped from its end point ("anchor" r0) by

    r = r0 +- mu sinh^2(t),

with mu the distance to the nearest root of the local quadratic model
q0 + c x + a x^2 of q (capped at the half's length).  This map is exact for an inverse
square root at the anchor (the integrand becomes a constant for a quadratic q with a root
at r0) and resolves a near-double root or a small q0 at any distance to the critical line,
so a fixed-order Gauss-Legendre rule in t is accurate to ~1e-13 everywhere.  q near the
anchor is evaluated as q0 + (r - r0) D(r, r0) with D the exact divided difference, so no
cancellation spoils it where q is tiny.

Kernels
-------
All of the above runs in numba kernels (:func:`wetgas._jit.jit`) that loop over the
points: one pass per point finds the minimum of q and evaluates the integrands of the
bridge angle, of d theta/db and of d theta/dw at ONE shared set of mapped nodes
(:func:`scattering_quantities`).  A model enters the kernels as its kind code, r_crit and
(for ``custom``) the arrays of its force table, so g(r), f(r) and f'(r) are evaluated
pointwise, exactly as :class:`~wetgas.models.bridge.BridgeModel` does.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from wetgas._jit import jit
from wetgas.errors import ParameterError, check_range
from wetgas.models.bridge import BridgeModel

__all__ = [
    "ScatteringQuantities",
    "bound_orbit",
    "bridge_angle",
    "critical_divergence",
    "dtheta_db",
    "dtheta_dw",
    "is_bound",
    "scattering_angle",
    "scattering_quantities",
    "theta_bound",
]

_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)
_NGL = 48  # Gauss-Legendre nodes per half interval
_KIND = {"minimal": 0, "extended": 1, "squarewell": 2, "custom": 3}
_EMPTY = np.zeros(1)
# slots of the integral accumulator
_ANG, _DB, _DW, _TIME = 0, 1, 2, 3


@lru_cache(maxsize=8)
def _gauss(n: int):
    """Gauss-Legendre nodes and weights on [0, 1] (read-only)."""
    x, wt = np.polynomial.legendre.leggauss(n)
    t, w = 0.5 * (x + 1.0), 0.5 * wt
    t.setflags(write=False)
    w.setflags(write=False)
    return t, w


def _params(model: BridgeModel):
    """(kind code, r_crit, grid, g table, f table) of a model, as the kernels take them."""
    if model.zero_range:  # all kinds coincide: a step of depth 1 at r_c = 1
        return _KIND["squarewell"], model.r_crit, _EMPTY, _EMPTY, _EMPTY
    if model.kind == "custom":
        grid, gv, fv = model._table
        return _KIND["custom"], model.r_crit, grid, gv, fv
    return _KIND[model.kind], model.r_crit, _EMPTY, _EMPTY, _EMPTY


# -- scalar kernels: the depth profile and the reduced radial function q ------------------
@jit
def _table_index(grid, r):
    n = grid.size
    h = (grid[n - 1] - grid[0]) / (n - 1)
    k = int((r - grid[0]) / h)
    return min(max(k, 0), n - 2)


@jit
def _depth_k(kind, rc, grid, gv, fv, r):
    """g(r) of BridgeModel.depth (continuous kinds and the custom table)."""
    if kind == 3:
        rr = min(max(r, 1.0), rc)
        k = _table_index(grid, rr)
        x = rr - grid[k]
        slope = (fv[k + 1] - fv[k]) / (grid[k + 1] - grid[k])
        return gv[k] - (fv[k] * x + 0.5 * slope * x * x)
    if kind == 2:
        return 1.0 if r < rc else 0.0
    x = min(max((rc - r) / (rc - 1.0), 0.0), 1.0)
    return x if kind == 0 else x * x


@jit
def _force_k(kind, rc, grid, gv, fv, r):
    """f(r) of BridgeModel.force_reduced (0 outside [1, r_c] and for the square well)."""
    if r < 1.0 or r > rc or kind == 2:
        return 0.0
    if kind == 0:
        return 1.0 / (rc - 1.0)
    if kind == 1:
        return 2.0 * (rc - r) / (rc - 1.0) ** 2
    k = _table_index(grid, r)
    x = (r - grid[k]) / (grid[k + 1] - grid[k])
    return fv[k] + x * (fv[k + 1] - fv[k])


@jit
def _fprime_k(kind, rc, grid, gv, fv, r):
    """df/dr: exact for the built-in kinds, a central difference of the table for custom."""
    if kind == 0 or kind == 2:
        return 0.0
    if kind == 1:
        return -2.0 / (rc - 1.0) ** 2
    h = 1e-5 * (rc - 1.0)
    lo = min(max(r - h, 1.0), rc)
    hi = min(max(r + h, 1.0), rc)
    return (_force_k(kind, rc, grid, gv, fv, hi) - _force_k(kind, rc, grid, gv, fv, lo)) / (
        hi - lo)


@jit
def _gdiv_k(kind, rc, grid, gv, fv, r, r0):
    """(g(r) - g(r0)) / (r - r0) without cancellation (3-point mean of -f when close)."""
    if kind == 0:
        return -1.0 / (rc - 1.0)
    if kind == 1:
        return -(2.0 * rc - r - r0) / (rc - 1.0) ** 2
    d = r - r0
    if abs(d) >= 1e-3 * (rc - 1.0):
        return (_depth_k(kind, rc, grid, gv, fv, r) - _depth_k(kind, rc, grid, gv, fv, r0)) / d
    s = math.sqrt(0.15)
    mean_f = (5.0 / 18.0 * _force_k(kind, rc, grid, gv, fv, r0 + (0.5 - s) * d)
              + 8.0 / 18.0 * _force_k(kind, rc, grid, gv, fv, r0 + 0.5 * d)
              + 5.0 / 18.0 * _force_k(kind, rc, grid, gv, fv, r0 + (0.5 + s) * d))
    return -mean_f


@jit
def _q_k(kind, rc, grid, gv, fv, r, b2, iw2):
    """q(r) = 1 - b^2/r^2 - (1 - g(r)) / w^2."""
    return (1.0 - b2 / (r * r)) - (1.0 - _depth_k(kind, rc, grid, gv, fv, r)) * iw2


@jit
def _dq_k(kind, rc, grid, gv, fv, r, b2, iw2):
    """dq/dr = 2 b^2 / r^3 - f(r) / w^2."""
    return 2.0 * b2 / r**3 - iw2 * _force_k(kind, rc, grid, gv, fv, r)


@jit
def _d2q_k(kind, rc, grid, gv, fv, r, b2, iw2):
    """d^2q/dr^2 = -6 b^2 / r^4 - f'(r) / w^2."""
    return -6.0 * b2 / r**4 - iw2 * _fprime_k(kind, rc, grid, gv, fv, r)


@jit
def _scale_k(q0, c, a, length):
    """Distance mu from the anchor to the nearest root of q0 + c x + a x^2, in (0, length]."""
    if q0 > 0.0:
        disc = c * c - 4.0 * a * q0
        if disc < 0.0:
            mu = math.sqrt(abs(q0 / a))
        else:
            mu = 2.0 * q0 / (abs(c) + math.sqrt(abs(disc)))
    else:
        mu = abs(c / a)
    if not np.isfinite(mu):
        mu = length
    return min(max(mu, 1e-30 * length + 1e-300), max(length, 1e-300))


@jit
def _half_k(kind, rc, grid, gv, fv, b2, iw2, r0, q0, sign, length, tn, tw, acc):
    """Add int over r = r0 + sign x, x in [0, length], of the four integrands to acc.

    acc[0] += int b / (r^2 sqrt q) dr (angle), acc[1] += int (q + b^2/r^2) / (r^2 q^1.5) dr
    (d/db), acc[2] += int (1 - g) / (r^2 q^1.5) dr (d/dw; 0 in the dry limit),
    acc[3] += int dr / sqrt q (time).  q0 = q(r0) >= 0; the map x = mu sinh^2 t.
    """
    if not length > 0.0:
        return
    c = sign * _dq_k(kind, rc, grid, gv, fv, r0, b2, iw2)
    a = 0.5 * _d2q_k(kind, rc, grid, gv, fv, r0, b2, iw2)
    mu = _scale_k(q0, c, a, length)
    tmax = math.asinh(math.sqrt(length / mu))
    b = math.sqrt(b2)
    s_ang = 0.0
    s_db = 0.0
    s_dw = 0.0
    s_t = 0.0
    for i in range(tn.size):
        t = tmax * tn[i]
        sh = math.sinh(t)
        x = mu * sh * sh
        jw = mu * math.sinh(2.0 * t) * tw[i]
        r = r0 + sign * x
        q = q0 + x * sign * (b2 * (r + r0) / (r * r * r0 * r0)
                             + iw2 * _gdiv_k(kind, rc, grid, gv, fv, r, r0))
        q = max(q, 0.0)
        sq = math.sqrt(q)
        ir2 = 1.0 / (r * r)
        s_ang += b * ir2 / sq * jw
        s_db += (q + b2 * ir2) * ir2 / (q * sq) * jw
        if iw2 > 0.0:
            s_dw += (1.0 - b2 * ir2 - q) / iw2 * ir2 / (q * sq) * jw
        s_t += jw / sq
    acc[0] += s_ang * tmax
    acc[1] += s_db * tmax
    acc[2] += s_dw * tmax
    acc[3] += s_t * tmax


@jit
def _q_min_k(kind, rc, grid, gv, fv, b2, iw2, ngrid, iters):
    """(r_m, q_m): minimum of q over [1, r_c]; the contact is excluded for a grazing orbit
    (b = 1) that leaves it (q rises), so that q_m > 0 still means "scatters"."""
    graze = b2 >= 1.0 and _dq_k(kind, rc, grid, gv, fv, 1.0, b2, iw2) > 0.0
    rm = 0.5 * (1.0 + rc)
    qm = np.inf
    if kind != 0:  # the Minimal model's q is concave: its minimum is an end point
        step = (rc - 1.0) / (ngrid - 1)
        k = 0
        best = np.inf
        for i in range(ngrid):
            r = rc if i == ngrid - 1 else 1.0 + i * step
            v = _q_k(kind, rc, grid, gv, fv, r, b2, iw2)
            if i == 0 and graze:
                v = np.inf
            if v < best:
                best = v
                k = i
        lo = min(max(1.0 + (k - 1) * step, 1.0), rc)
        hi = min(max(1.0 + (k + 1) * step, 1.0), rc)
        x1 = hi - _GOLDEN * (hi - lo)
        x2 = lo + _GOLDEN * (hi - lo)
        f1 = _q_k(kind, rc, grid, gv, fv, x1, b2, iw2)
        f2 = _q_k(kind, rc, grid, gv, fv, x2, b2, iw2)
        for _ in range(iters):  # golden section, one new evaluation per step
            if f1 < f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - _GOLDEN * (hi - lo)
                f1 = _q_k(kind, rc, grid, gv, fv, x1, b2, iw2)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + _GOLDEN * (hi - lo)
                f2 = _q_k(kind, rc, grid, gv, fv, x2, b2, iw2)
        rm = 0.5 * (lo + hi)
        qm = _q_k(kind, rc, grid, gv, fv, rm, b2, iw2)
    q_rc = (1.0 - b2 / (rc * rc)) - iw2
    if q_rc <= qm:
        rm, qm = rc, q_rc
    q_1 = np.inf if graze else 1.0 - b2
    if q_1 <= qm:
        rm, qm = 1.0, q_1
    return rm, qm


@jit
def _bridge_k(kind, rc, grid, gv, fv, b2, iw2, rm, qm, tn, tw, acc):
    """acc[:] = int_1^{r_c} of the integrands over four mapped halves (cut at r_m, middles)."""
    acc[:] = 0.0
    q1 = math.sqrt(1.0 - b2) ** 2  # 1 - b^2 (b <= 1)
    qrc = (1.0 - b2 / (rc * rc)) - iw2
    l1 = 0.5 * (rm - 1.0)
    l2 = 0.5 * (rc - rm)
    _half_k(kind, rc, grid, gv, fv, b2, iw2, 1.0, q1, 1.0, l1, tn, tw, acc)
    _half_k(kind, rc, grid, gv, fv, b2, iw2, rm, qm, -1.0, l1, tn, tw, acc)
    _half_k(kind, rc, grid, gv, fv, b2, iw2, rm, qm, 1.0, l2, tn, tw, acc)
    _half_k(kind, rc, grid, gv, fv, b2, iw2, rc, qrc, -1.0, l2, tn, tw, acc)


# -- vectorised kernels ----------------------------------------------------------------------
@jit
def _q_min_many(kind, rc, grid, gv, fv, b2, iw2):
    rm = np.empty(b2.size)
    qm = np.empty(b2.size)
    for i in range(b2.size):
        rm[i], qm[i] = _q_min_k(kind, rc, grid, gv, fv, b2[i], iw2[i], 65, 64)
    return rm, qm


@jit
def _scatter_many(kind, rc, grid, gv, fv, b2, iw2, tn, tw):
    """Per point: scattering flag and, where it scatters, the bridge integrals
    (angle Phi, d/db, d/dw parts); the min of q and all integrands in one pass."""
    n = b2.size
    scat = np.zeros(n, dtype=np.bool_)
    out = np.full((3, n), np.nan)
    acc = np.zeros(4)
    for i in range(n):
        rm, qm = _q_min_k(kind, rc, grid, gv, fv, b2[i], iw2[i], 65, 64)
        if qm > 0.0:
            scat[i] = True
            _bridge_k(kind, rc, grid, gv, fv, b2[i], iw2[i], rm, qm, tn, tw, acc)
            out[0, i] = acc[0]
            out[1, i] = acc[1]
            out[2, i] = acc[2]
    return scat, out


@jit
def _halves_many(kind, rc, grid, gv, fv, b2, iw2, r0, q0, sign, length, tn, tw):
    """(4, n) integrals of _half_k for arrays of (b2, iw2, anchor, q0, sign, length)."""
    n = b2.size
    out = np.zeros((4, n))
    acc = np.zeros(4)
    for i in range(n):
        acc[:] = 0.0
        _half_k(kind, rc, grid, gv, fv, b2[i], iw2[i], r0[i], q0[i], sign[i], length[i], tn,
                tw, acc)
        out[:, i] = acc
    return out


@jit
def _q_many(kind, rc, grid, gv, fv, r, b2, iw2):
    out = np.empty(r.size)
    for i in range(r.size):
        out[i] = _q_k(kind, rc, grid, gv, fv, r[i], b2[i], iw2[i])
    return out


@jit
def _d2q_many(kind, rc, grid, gv, fv, r, b2, iw2):
    out = np.empty(r.size)
    for i in range(r.size):
        out[i] = _d2q_k(kind, rc, grid, gv, fv, r[i], b2[i], iw2[i])
    return out


@jit
def _turning_many(kind, rc, grid, gv, fv, b2, iw2, rm, ngrid, iters):
    """Smallest root r_max > 1 of q on bound orbits (q(r_m) < 0): grid bracket, bisection."""
    n = b2.size
    out = np.empty(n)
    step = (rc - 1.0) / (ngrid - 1)
    for i in range(n):
        k = -1
        for j in range(1, ngrid):  # q(1) = 1 - b^2 >= 0: the orbit starts at the contact
            r = rc if j == ngrid - 1 else 1.0 + j * step
            if _q_k(kind, rc, grid, gv, fv, r, b2[i], iw2[i]) < 0.0:
                k = j
                break
        rk = rc if k == ngrid - 1 else 1.0 + k * step
        if k >= 0 and rk <= rm[i]:
            hi = rk
            j = k - 1
        else:
            # all grid points before the first negative one have q >= 0
            hi = rm[i]
            j = int(math.floor((rm[i] - 1.0) / step))
        j = min(max(j, 0), ngrid - 1)
        rj = rc if j == ngrid - 1 else 1.0 + j * step
        lo = min(rj, hi)
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            if _q_k(kind, rc, grid, gv, fv, mid, b2[i], iw2[i]) >= 0.0:
                lo = mid
            else:
                hi = mid
        out[i] = 0.5 * (lo + hi)
    return out


@jit
def _h_k(kind, rc, grid, gv, fv, r, b2, lim):
    """h_b(r) = (1 - g(r)) / (1 - b^2/r^2) of :mod:`wetgas.models.critical` (lim at den <= 0)."""
    den = 1.0 - b2 / (r * r)
    if den <= 0.0:
        return lim
    return (1.0 - _depth_k(kind, rc, grid, gv, fv, r)) / den


@jit
def _w_crit2_many(kind, rc, grid, gv, fv, b2, ngrid, iters):
    """w_crit(b)^2 = max over [1, r_c] of h_b: the algorithm of critical._max_h (grid
    bracket, golden section, end points), one point at a time (and one evaluation per
    golden step where _max_h makes two: the same bracket up to rounding)."""
    lim = 0.5 * _force_k(kind, rc, grid, gv, fv, 1.0)
    out = np.empty(b2.size)
    step = (rc - 1.0) / (ngrid - 1)
    for i in range(b2.size):
        k = 0
        vmax = -np.inf
        for j in range(ngrid):
            r = rc if j == ngrid - 1 else 1.0 + j * step
            v = _h_k(kind, rc, grid, gv, fv, r, b2[i], lim)
            if v > vmax:
                vmax = v
                k = j
        lo = min(max(1.0 + (k - 1) * step, 1.0), rc)
        hi = min(max(1.0 + (k + 1) * step, 1.0), rc)
        x1 = hi - _GOLDEN * (hi - lo)
        x2 = lo + _GOLDEN * (hi - lo)
        f1 = _h_k(kind, rc, grid, gv, fv, x1, b2[i], lim)
        f2 = _h_k(kind, rc, grid, gv, fv, x2, b2[i], lim)
        for _ in range(iters):  # golden section, one new evaluation per step
            if f1 > f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - _GOLDEN * (hi - lo)
                f1 = _h_k(kind, rc, grid, gv, fv, x1, b2[i], lim)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + _GOLDEN * (hi - lo)
                f2 = _h_k(kind, rc, grid, gv, fv, x2, b2[i], lim)
        best = max(_h_k(kind, rc, grid, gv, fv, 0.5 * (lo + hi), b2[i], lim), vmax)
        ends = max(_h_k(kind, rc, grid, gv, fv, rc, b2[i], lim),
                   _h_k(kind, rc, grid, gv, fv, 1.0, b2[i], lim))
        out[i] = max(best, ends)
    return out


def _w_crit(model, b):
    """w_crit(b) = v_crit / v_loss of :func:`wetgas.models.critical.v_crit` (its closed form
    where that is exact, else its maximisation of h_b run in a kernel: same algorithm, same
    value to 1e-14, to 1e-11 within 1e-3 of b = 1 where h_b carries rounding noise next to
    the contact).  ``b``: array in [0, 1] (not validated)."""
    from wetgas.models.critical import v_crit

    b = np.asarray(b, dtype=float)
    if not _continuous(model) or model.kind == "minimal":
        return np.asarray(v_crit(model, b), dtype=float)
    flat = np.ascontiguousarray((b * b).ravel())
    return np.sqrt(_w_crit2_many(*_params(model), flat, 129, 60)).reshape(b.shape)


# -- numpy-level helpers ------------------------------------------------------------------------
def _flat(*arrays):
    """Broadcast, then flat contiguous writeable float copies (numba wants owned arrays)."""
    arrs = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in arrays))
    return arrs[0].shape, [np.array(a, dtype=float).ravel() for a in arrs]


def _q(model, r, b2, iw2):
    """q(r) for broadcast arrays (r, b^2, 1/w^2)."""
    shape, flat = _flat(r, b2, iw2)
    return _q_many(*_params(model), *flat).reshape(shape)


def _dq(model, r, b2, iw2):
    """dq/dr = 2 b^2 / r^3 - f(r) / w^2 (numpy)."""
    return 2.0 * b2 / r**3 - iw2 * model.force_reduced(r)


def _d2q(model, r, b2, iw2):
    """d^2q/dr^2 for broadcast arrays (r, b^2, 1/w^2)."""
    shape, flat = _flat(r, b2, iw2)
    return _d2q_many(*_params(model), *flat).reshape(shape)


def _q_min(model, b2, iw2):
    """Location r_m and value q_m of the minimum of q over [1, r_c] (flat arrays)."""
    _, flat = _flat(b2, iw2)
    return _q_min_many(*_params(model), *flat)


def _halves(model, b2, iw2, r0, q0, sign, length, n=_NGL):
    """(4, n) integrals (angle, d/db, d/dw, time) of mapped halves (see _half_k)."""
    _, flat = _flat(b2, iw2, r0, q0, sign, length)
    tn, tw = _gauss(n)
    return _halves_many(*_params(model), *flat, tn, tw)


def _inputs(model, b, w):
    if not isinstance(model, BridgeModel):
        raise ParameterError("model", model, "a wetgas.models.bridge.BridgeModel")
    check_range("b", b, 0.0, 1.0)
    check_range("w", w, 0.0, allow_inf=True)
    b, w = np.broadcast_arrays(np.asarray(b, dtype=float), np.asarray(w, dtype=float))
    shape = b.shape
    b, w = b.ravel(), w.ravel()
    with np.errstate(divide="ignore"):
        iw2 = 1.0 / (w * w)
    return shape, b, w, b * b, iw2


def _continuous(model):
    return not (model.zero_range or model.kind == "squarewell")


def _scatters(model, b, b2, iw2):
    """Boolean mask of scattering (b, w) and the minimum (r_m, q_m) of q."""
    if not _continuous(model):
        qrc = (1.0 - b2 / model.r_crit**2) - iw2
        return qrc > 0.0, None, None
    rm, qm = _q_min(model, b2, iw2)
    return qm > 0.0, rm, qm


def is_bound(model: BridgeModel, b, w):
    """True where the pair (b, w) forms a bound state (the complement of scattering).

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1.
    w : array_like
        Relative speed in v_loss, w >= 0 (inf: dry limit, never bound).

    Returns
    -------
    ndarray of bool, the broadcast shape of b and w.
    """
    shape, b, w, b2, iw2 = _inputs(model, b, w)
    scat, _, _ = _scatters(model, b, b2, iw2)
    return (~scat).reshape(shape)


# -- scattering orbits ----------------------------------------------------------------------
class ScatteringQuantities(NamedTuple):
    """Result of :func:`scattering_quantities` (arrays of the broadcast shape of b, w).

    Attributes
    ----------
    theta : ndarray
        Scattering angle, radians.
    dtheta_db : ndarray
        d theta / d b at fixed w, radians per sigma (-inf at b = 1).
    dtheta_dw : ndarray
        d theta / d w at fixed b, radians per v_loss (0 at w = inf).
    phi : ndarray
        Bridge angle Phi (:func:`bridge_angle`), radians.

    All NaN where (b, w) is bound.
    """

    theta: np.ndarray
    dtheta_db: np.ndarray
    dtheta_dw: np.ndarray
    phi: np.ndarray


def _eps(iw2):
    return np.sqrt(np.clip(1.0 - iw2, 0.0, 1.0))


def _scattering_flat(model, b, w, b2, iw2, n=_NGL):
    """(scat, theta, theta_b, theta_w, phi) on flat arrays: one kernel pass per point."""
    rc = model.r_crit
    eps = _eps(iw2)
    if _continuous(model):
        tn, tw = _gauss(n)
        scat, integ = _scatter_many(*_params(model), b2, iw2, tn, tw)
        phi, inner_b, inner_w = integ
    else:
        scat = (1.0 - b2 / rc**2) - iw2 > 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            if model.zero_range:
                phi = inner_b = inner_w = np.zeros_like(b)
            else:  # square well: free flight in the bridge, radial impulse at r_c
                phi = np.arcsin(b) - np.arcsin(b / rc)
                inner_b = 1.0 / np.sqrt(1.0 - b2) - 1.0 / np.sqrt(rc * rc - b2)
                inner_w = np.zeros_like(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(scat, b / (eps * rc), 0.0)
        theta = np.pi - np.arcsin(b) - np.arcsin(np.clip(u, 0.0, 1.0)) - phi
        root = np.sqrt((eps * rc) ** 2 - b2)
        th_b = -1.0 / np.sqrt(1.0 - b2) - 1.0 / root - inner_b
        th_w = b * iw2 * np.sqrt(iw2) * (1.0 / (eps * eps * root) + inner_w)
    th_b = np.where(b >= 1.0, -np.inf, th_b)
    th_w = np.where(np.isinf(w), 0.0, th_w)
    nan = np.nan
    return (scat, np.where(scat, theta, nan), np.where(scat, th_b, nan),
            np.where(scat, th_w, nan), np.where(scat, phi, nan))


def scattering_quantities(model: BridgeModel, b, w, *, nodes: int = _NGL
                          ) -> ScatteringQuantities:
    """theta, d theta/db, d theta/dw and the bridge angle of scattering orbits, in one pass.

    The minimum of q and the integrands of all three bridge integrals are evaluated at one
    shared set of mapped Gauss-Legendre nodes per point, so this costs about as much as
    any one of :func:`scattering_angle`, :func:`dtheta_db`, :func:`dtheta_dw` alone.

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1.
    w : array_like
        Relative speed v / v_loss, broadcast against ``b``; inf allowed (dry limit).
    nodes : int
        Gauss-Legendre nodes per mapped half interval, 4 to 256.  The default 48 (used by
        every other function here) gives ~1e-13; fewer trade accuracy for speed: 16 (the
        FAST averages of :mod:`wetgas.theory.kse`) gives ~1e-9 for b < 0.999 b_crit(w),
        degrading towards the critical line (~1e-3 on d theta/db at tau = 1 - 2^-15 in
        the kse variable tau = (w_crit / w)^2).

    Returns
    -------
    ScatteringQuantities
        (theta [rad], dtheta_db [rad / sigma], dtheta_dw [rad / v_loss], phi [rad]), each
        of the broadcast shape, NaN where (b, w) is bound.  The formulas are those of
        :func:`scattering_angle`, :func:`dtheta_db`, :func:`dtheta_dw`, :func:`bridge_angle`.
    """
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)):
        raise ParameterError("nodes", nodes, "an integer from 4 to 256")
    check_range("nodes", nodes, 4, 256)
    shape, b, w, b2, iw2 = _inputs(model, b, w)
    _, th, thb, thw, phi = _scattering_flat(model, b, w, b2, iw2, int(nodes))
    return ScatteringQuantities(th.reshape(shape), thb.reshape(shape), thw.reshape(shape),
                                phi.reshape(shape))


def bridge_angle(model: BridgeModel, b, w):
    """Polar angle swept inside the bridge (r = 1 out to r_crit) on a scattering orbit.

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1.
    w : array_like
        Relative speed in v_loss (inf: dry limit); broadcast against ``b``.

    Returns
    -------
    ndarray
        Phi = int_1^{r_c} (b w / r^2) dr / sqrt(w^2 - 1 + g - b^2 w^2 / r^2) in radians;
        NaN where (b, w) is bound.  Closed forms: square well (free flight)
        arcsin b - arcsin(b / r_c); zero range (r_c = 1) 0.
    """
    return scattering_quantities(model, b, w).phi


def scattering_angle(model: BridgeModel, b, w):
    """Scattering angle theta(b, w) of the relative velocity, radians.

    theta = pi - arcsin b - arcsin(b / (eps r_c)) - Phi(b, w), eps = sqrt(1 - 1/w^2),
    Phi = :func:`bridge_angle`.  Dry limit (w = inf): pi - 2 arcsin b.

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1.
    w : array_like
        Relative speed v / v_loss, broadcast against ``b``; inf allowed.

    Returns
    -------
    ndarray
        theta in radians (angle from the incoming relative velocity e_x towards e_y);
        NaN for bound (b, w).
    """
    return scattering_quantities(model, b, w).theta


def dtheta_db(model: BridgeModel, b, w):
    """Derivative d theta / d b of :func:`scattering_angle` at fixed w, radians per sigma.

    Differentiated under the integral (valid where the radial speed stays positive, i.e.
    on every scattering orbit with b < 1):

        d theta/db = -1/sqrt(1 - b^2) - 1/sqrt(eps^2 r_c^2 - b^2)
                     - int_1^{r_c} (1 - (1 - g)/w^2) / (r^2 q^(3/2)) dr.

    Dry limit -2 / sqrt(1 - b^2); -inf at b = 1; NaN for bound (b, w).
    """
    return scattering_quantities(model, b, w).dtheta_db


def dtheta_dw(model: BridgeModel, b, w):
    """Derivative d theta / d w of :func:`scattering_angle` at fixed b, radians per v_loss.

        d theta/dw = (b / w^3) [ 1 / (eps^2 sqrt(eps^2 r_c^2 - b^2))
                                 + int_1^{r_c} (1 - g) / (r^2 q^(3/2)) dr ].

    0 in the dry limit w = inf; NaN for bound (b, w).
    """
    return scattering_quantities(model, b, w).dtheta_dw


# -- bound orbits --------------------------------------------------------------------------
def _turning_point(model, b2, iw2, rm, ngrid=65, iters=62):
    """Smallest root r_max > 1 of q on a bound orbit (q(r_m) < 0), by bracketed bisection."""
    _, flat = _flat(b2, iw2, rm)
    return _turning_many(*_params(model), *flat, ngrid, iters)


def _bound_flat(model, b, w, b2, iw2, n=_NGL):
    rc = model.r_crit
    scat, rm, qm = _scatters(model, b, b2, iw2)
    bound = ~scat
    rmax = np.full_like(b, np.nan)
    phi = np.full_like(b, np.nan)
    tarc = np.full_like(b, np.nan)
    if model.zero_range:
        rmax[bound], phi[bound], tarc[bound] = 1.0, 0.0, 0.0
        return rmax, phi, tarc
    if model.kind == "squarewell":  # free flight out to r_c and back (reflection at r_c)
        bb, ww = b[bound], w[bound]
        rmax[bound] = rc
        phi[bound] = 2.0 * (np.arcsin(bb) - np.arcsin(bb / rc))
        tarc[bound] = 2.0 * (np.sqrt(rc * rc - bb * bb) - np.sqrt(1.0 - bb * bb)) / ww
        return rmax, phi, tarc
    # grazing with the attraction stronger than the centrifugal force: stuck at contact
    stuck = bound & (b2 >= 1.0) & (_dq(model, np.ones_like(b), b2, iw2) <= 0.0)
    rmax[stuck], phi[stuck], tarc[stuck] = 1.0, 0.0, 0.0
    s = bound & ~stuck
    if np.any(s):
        bs2, iws2 = b2[s], iw2[s]
        rmx = _turning_point(model, bs2, iws2, rm[s])
        half = 0.5 * (rmx - 1.0)
        out = (_halves(model, bs2, iws2, 1.0, 1.0 - bs2, 1.0, half, n)
               + _halves(model, bs2, iws2, rmx, 0.0, -1.0, half, n))
        rmax[s], phi[s], tarc[s] = rmx, 2.0 * out[_ANG], 2.0 * out[_TIME] * np.sqrt(iws2)
    return rmax, phi, tarc


def bound_orbit(model: BridgeModel, b, w):
    """Turning point, arc angle and arc time of a bound orbit.

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1.
    w : array_like
        Relative speed v / v_loss, w > 0; broadcast against ``b``.

    Returns
    -------
    r_max : ndarray
        Turning point in sigma: the smallest root > 1 of w^2 - 1 + g(r) - b^2 w^2 / r^2
        (r_max < r_crit); r_crit for the square well, whose bound orbits reflect there.
    phi_arc : ndarray
        Polar angle swept between two contacts, 2 int_1^{r_max} dphi, radians.
    t_arc : ndarray
        Time between two contacts, 2 int_1^{r_max} dr / r_dot, in sigma / v_loss.

    All three are NaN where (b, w) scatters.  Zero range (r_c = 1), and a grazing pair
    (b = 1) whose attraction at contact exceeds the centrifugal force, stay in contact:
    r_max = 1, phi_arc = t_arc = 0 (the pair rolls with angular velocity b w).
    """
    if not isinstance(model, BridgeModel):
        raise ParameterError("model", model, "a wetgas.models.bridge.BridgeModel")
    check_range("w", w, 0.0, lo_open=True, allow_inf=True)
    shape, b, w, b2, iw2 = _inputs(model, b, w)
    out = _bound_flat(model, b, w, b2, iw2)
    return tuple(x.reshape(shape) for x in out)


def critical_divergence(model: BridgeModel, b):
    """Asymptotic law of phi_arc and t_arc at the critical line, approached from the bound side.

    Where the critical orbit is tangent to the asymptotic energy at an interior point r*
    (an unstable circular orbit: Q(r*) = Q'(r*) = 0, Q''(r*) > 0; Extended model), the
    radial motion near r* is delta r'' = lambda^2 delta r with lambda = sqrt(Q''(r*) / 2)
    (times in sigma / v_loss), so that

        t_arc   = kappa_t   ln(1 / Delta) + O(1),   kappa_t = 1 / lambda,
        phi_arc = kappa_phi ln(1 / Delta) + O(1),   kappa_phi = b w_c / (r*^2 lambda),

    for any measure Delta of the distance to the critical line that is linear in it (e.g.
    w_crit(b) - w or b - b_crit(w)): the orbit spirals along the circular orbit r*.  Where
    the tangency is the rupture point itself (Minimal model; dQ/dr < 0 there) both stay
    finite: kappa_t = kappa_phi = 0.

    Parameters
    ----------
    model : BridgeModel
        A continuous model ('minimal', 'extended', 'custom' with r_crit > 1).
    b : array_like
        Impact parameter in sigma, 0 < b <= 1.

    Returns
    -------
    r_star, w_c, kappa_t, kappa_phi : ndarray
        Tangency radius (sigma), critical speed (v_loss), and the two coefficients
        (sigma / v_loss and radians per e-fold of Delta).
    """
    from wetgas.models.critical import v_crit

    if not isinstance(model, BridgeModel):
        raise ParameterError("model", model, "a wetgas.models.bridge.BridgeModel")
    if model.zero_range or model.kind == "squarewell":
        raise ParameterError("model", model.kind, "a continuous model with r_crit > 1")
    check_range("b", b, 0.0, 1.0, lo_open=True)
    b = np.atleast_1d(np.asarray(b, dtype=float)).ravel()
    wc = np.atleast_1d(v_crit(model, b, method="numeric")).ravel()
    b2, iw2 = b * b, 1.0 / (wc * wc)
    rm, _ = _q_min(model, b2, iw2)
    interior = rm < model.r_crit * (1.0 - 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.sqrt(0.5 * wc * wc * _d2q(model, rm, b2, iw2))
        kt = np.where(interior, 1.0 / lam, 0.0)
    kphi = b * wc / rm**2 * kt
    return rm, wc, kt, kphi


def _partial_out(model, b2, iw2, rmx, r, n=_NGL):
    """(time, angle) swept from the contact out to r <= r_max on a bound orbit (reduced q)."""
    mid = 0.5 * (1.0 + rmx)
    first = r <= mid
    a = _halves(model, b2, iw2, 1.0, 1.0 - b2, 1.0, np.where(first, r - 1.0, mid - 1.0), n)
    bb = _halves(model, b2, iw2, rmx, 0.0, -1.0, np.where(first, 0.0, rmx - mid), n)
    c = _halves(model, b2, iw2, rmx, 0.0, -1.0, np.where(first, 0.0, rmx - r), n)
    tot = a + bb - c
    return tot[_TIME] * np.sqrt(iw2), tot[_ANG]


def _swept(model, b, w, b2, iw2, t3, iters=55):
    """Polar angle swept after the first contact, time t3 (bound orbit), and r, r_dot then."""
    rmx, phi_arc, t_arc = _bound_flat(model, b, w, b2, iw2)
    rolling = t_arc == 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(rolling, 0.0, np.floor(t3 / t_arc))
        tau = np.where(rolling, 0.0, t3 - k * t_arc)
    back = tau > 0.5 * t_arc
    tau_out = np.where(back, t_arc - tau, tau)
    if model.kind == "squarewell":  # straight line at distance b from the contact outward
        s = np.sqrt(1.0 - b2) + w * tau_out
        r = np.hypot(s, b)
        part = np.arctan2(s, b) - np.arctan2(np.sqrt(1.0 - b2), b)
    else:
        lo, hi = np.ones_like(b), np.where(rolling, 1.0, rmx)
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            tm, _ = _partial_out(model, b2, iw2, rmx, mid)
            early = tm < tau_out
            lo = np.where(early, mid, lo)
            hi = np.where(early, hi, mid)
        r = 0.5 * (lo + hi)
        _, part = _partial_out(model, b2, iw2, rmx, r)
    part = np.where(back, phi_arc - part, part)
    swept = np.where(rolling, b * w * t3, k * phi_arc + part)
    rdot = w * np.sqrt(np.maximum(_q(model, r, b2, iw2), 0.0)) * np.where(back, -1.0, 1.0)
    rdot = np.where(rolling, 0.0, rdot)
    return swept, np.where(rolling, 1.0, r), rdot, phi_arc, t_arc


def theta_bound(model: BridgeModel, b, w, t3, *, direction: str = "tangent"):
    """The paper's bound-state angle theta_bound(t3) for a pair bound at its first contact.

    theta_bound = pi/2 - arcsin b - Delta phi(t3), with Delta phi(t3) the polar angle swept
    since the first contact:  Delta phi = t3 phi_arc / t_arc + phi_osc(t3), phi_osc periodic
    with period t_arc (zero at each contact).  This is the direction of the azimuthal unit
    vector (the paper's formula, which at t3 = 0 gives pi/2 - arcsin b); ``direction=
    'velocity'`` returns the direction of the relative velocity instead, which differs by
    the bounded angle atan2(r_dot, b w / r) (pi/2 - arcsin b at the contact, where the
    velocity leaves at the dry angle pi - 2 arcsin b).

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1.
    w : array_like
        Relative speed v / v_loss, w > 0, with (b, w) bound.
    t3 : array_like
        Time since the first contact, t3 >= 0, in sigma / v_loss.
    direction : {'tangent', 'velocity'}

    Returns
    -------
    ndarray
        The angle in radians (not reduced mod 2 pi; it decreases without bound); NaN where
        (b, w) scatters.
    """
    if direction not in ("tangent", "velocity"):
        raise ParameterError("direction", direction, "'tangent' or 'velocity'")
    check_range("w", w, 0.0, lo_open=True, allow_inf=True)
    check_range("t3", t3, 0.0)
    shape = np.broadcast_shapes(np.shape(b), np.shape(w), np.shape(t3))
    b, w, t3 = (np.broadcast_to(np.asarray(x, dtype=float), shape) for x in (b, w, t3))
    _, bf, wf, b2, iw2 = _inputs(model, b, w)
    t3f = t3.ravel()
    swept, r, rdot, _, _ = _swept(model, bf, wf, b2, iw2, t3f)
    theta = 0.5 * np.pi - np.arcsin(bf) - swept
    if direction == "velocity":
        theta = theta + np.arctan2(rdot, bf * wf / r)
    return theta.reshape(shape)
