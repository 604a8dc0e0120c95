"""Closed-form and quadrature two-body orbits of the Capillary Model (reduced units).

Reduced units: lengths in sigma, relative speeds w = v / v_loss, energies in E_loss, times
in sigma / v_loss (E_loss = m v_loss^2 / 4).  After the first contact the relative motion has
energy w^2 - 1 in the effective potential w^2 b^2 / r^2 - g(r) (g: the model's depth
profile, :meth:`BridgeModel.depth`), so the squared radial speed is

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
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from wetgas.errors import ParameterError, check_range
from wetgas.models.bridge import BridgeModel

__all__ = [
    "bound_orbit",
    "bridge_angle",
    "critical_divergence",
    "dtheta_db",
    "dtheta_dw",
    "is_bound",
    "scattering_angle",
    "theta_bound",
]

_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)
_NGL = 48  # Gauss-Legendre nodes per half interval


@lru_cache(maxsize=8)
def _gauss(n: int):
    """Gauss-Legendre nodes and weights on [0, 1]."""
    x, wt = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * wt


# -- the reduced radial function q and its pieces ------------------------------------------
def _q(model, r, b2, iw2):
    """q(r) = 1 - b^2/r^2 - (1 - g(r)) / w^2, computed directly."""
    return (1.0 - b2 / (r * r)) - (1.0 - model.depth(r)) * iw2


def _fprime(model, r):
    """df/dr of the reduced force (exact for built-ins, finite difference for custom)."""
    rc = model.r_crit
    if model.kind == "minimal" or model.kind == "squarewell" or model.zero_range:
        return np.zeros_like(r)
    if model.kind == "extended":
        return np.full_like(r, -2.0 / (rc - 1.0) ** 2)
    h = 1e-5 * (rc - 1.0)
    lo = np.clip(r - h, 1.0, rc)
    hi = np.clip(r + h, 1.0, rc)
    return (model.force_reduced(hi) - model.force_reduced(lo)) / (hi - lo)


def _gdiv(model, r, r0):
    """Divided difference (g(r) - g(r0)) / (r - r0) without cancellation."""
    rc = model.r_crit
    if model.kind == "minimal":
        return np.full(np.broadcast(r, r0).shape, -1.0 / (rc - 1.0))
    if model.kind == "extended":
        return -(2.0 * rc - r - r0) / (rc - 1.0) ** 2
    # custom: the table difference where the points are apart, a local 3-point
    # Gauss-Legendre mean of -f where they are close (the table would cancel there)
    d = r - r0
    close = np.abs(d) < 1e-3 * (rc - 1.0)
    safe = np.where(close, 1.0, d)
    far = (model.depth(r) - model.depth(r0)) / safe
    nodes = (0.5 - np.sqrt(0.15), 0.5, 0.5 + np.sqrt(0.15))
    wts = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)
    mean_f = sum(wt * model.force_reduced(r0 + x * d) for x, wt in zip(nodes, wts, strict=True))
    return np.where(close, -mean_f, far)


def _qdiv(model, r, r0, b2, iw2):
    """(q(r) - q(r0)) / (r - r0)."""
    return b2 * (r + r0) / (r * r * r0 * r0) + iw2 * _gdiv(model, r, r0)


def _dq(model, r, b2, iw2):
    """dq/dr = 2 b^2 / r^3 - f(r) / w^2."""
    return 2.0 * b2 / r**3 - iw2 * model.force_reduced(r)


def _d2q(model, r, b2, iw2):
    """d^2q/dr^2 = -6 b^2 / r^4 - f'(r) / w^2."""
    return -6.0 * b2 / r**4 - iw2 * _fprime(model, r)


def _scale(q0, c, a, length):
    """Distance mu from the anchor to the nearest root of q0 + c x + a x^2, in (0, length]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = c * c - 4.0 * a * q0
        complex_mod = np.sqrt(np.abs(q0 / a))
        real_mod = 2.0 * q0 / (np.abs(c) + np.sqrt(np.abs(disc)))
        mu_pos = np.where(disc < 0.0, complex_mod, real_mod)
        mu_zero = np.abs(c / a)
        mu = np.where(q0 > 0.0, mu_pos, mu_zero)
    mu = np.where(np.isfinite(mu), mu, length)
    return np.clip(mu, 1e-30 * length + 1e-300, np.maximum(length, 1e-300))


def _half(model, b2, iw2, r0, q0, sign, length, integrand, n=_NGL):
    """int over r = r0 + sign * x, x in [0, length], of integrand(r, q) dr (vectorised).

    ``q0 = q(r0) >= 0``; the map x = mu sinh^2 t (see the module docstring).
    """
    c = sign * _dq(model, r0, b2, iw2)
    a = 0.5 * _d2q(model, r0, b2, iw2)
    mu = _scale(q0, c, a, length)
    tmax = np.arcsinh(np.sqrt(length / mu))
    t_nodes, t_wts = _gauss(n)
    t = tmax[..., None] * t_nodes
    sh = np.sinh(t)
    x = mu[..., None] * sh * sh
    jac = mu[..., None] * np.sinh(2.0 * t)
    r0e = r0[..., None]
    r = r0e + sign * x
    b2e, iw2e = b2[..., None], iw2[..., None]
    q = q0[..., None] + x * sign * _qdiv(model, r, r0e, b2e, iw2e)
    q = np.maximum(q, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):  # empty halves (length 0) only
        vals = integrand(r, q, b2e, iw2e) * jac
        out = np.sum(vals * t_wts, axis=-1) * tmax
    return np.where(length > 0.0, out, 0.0)


# -- minimum of q over the bridge ------------------------------------------------------------
def _q_min(model, b2, iw2, ngrid=65, iters=64):
    """Location r_m and value q_m of the minimum of q over [1, r_c] (vectorised).

    At b = 1, where q(1) = 0, the contact point is excluded when q rises from it (the
    grazing orbit leaves the contact), so that q_m > 0 still means "scatters".
    """
    rc = model.r_crit
    grid = np.linspace(1.0, rc, ngrid)
    b2e, iw2e = b2[..., None], iw2[..., None]
    vals = _q(model, grid, b2e, iw2e)
    graze = (b2 >= 1.0) & (_dq(model, np.ones_like(b2), b2, iw2) > 0.0)
    vals[..., 0] = np.where(graze, np.inf, vals[..., 0])
    k = np.argmin(vals, axis=-1)
    step = (rc - 1.0) / (ngrid - 1)
    lo = np.clip(1.0 + (k - 1) * step, 1.0, rc)
    hi = np.clip(1.0 + (k + 1) * step, 1.0, rc)
    for _ in range(iters):
        x1 = hi - _GOLDEN * (hi - lo)
        x2 = lo + _GOLDEN * (hi - lo)
        left = _q(model, x1, b2, iw2) < _q(model, x2, b2, iw2)
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
    rm = 0.5 * (lo + hi)
    qm = _q(model, rm, b2, iw2)
    # the end points exactly, where they are lower (Minimal model: q is concave)
    q_rc = (1.0 - b2 / rc**2) - iw2
    use_rc = q_rc <= qm
    rm, qm = np.where(use_rc, rc, rm), np.where(use_rc, q_rc, qm)
    q_1 = np.where(graze, np.inf, 1.0 - b2)
    use_1 = q_1 <= qm
    rm, qm = np.where(use_1, 1.0, rm), np.where(use_1, q_1, qm)
    return rm, qm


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


def _scatters(model, b, b2, iw2):
    """Boolean mask of scattering (b, w) and the minimum (r_m, q_m) of q."""
    if model.zero_range or model.kind == "squarewell":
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


# -- integrals over the bridge of a scattering orbit ----------------------------------------
def _bridge_integral(model, b2, iw2, rm, qm, integrand, n=_NGL):
    """int_1^{r_c} integrand(r, q) dr over four mapped halves (cut at r_m and the middles)."""
    rc = model.r_crit
    one = np.ones_like(b2)
    q1 = np.sqrt(1.0 - b2) ** 2  # 1 - b^2 (b <= 1)
    qrc = (1.0 - b2 / rc**2) - iw2
    l1 = 0.5 * (rm - 1.0)
    l2 = 0.5 * (rc - rm)
    total = _half(model, b2, iw2, one, q1, 1.0, l1, integrand, n)
    total = total + _half(model, b2, iw2, rm, qm, -1.0, l1, integrand, n)
    total = total + _half(model, b2, iw2, rm, qm, 1.0, l2, integrand, n)
    total = total + _half(model, b2, iw2, rc * one, qrc, -1.0, l2, integrand, n)
    return total


def _ang_integrand(r, q, b2, iw2):
    return np.sqrt(b2) / (r * r * np.sqrt(q))


def _db_integrand(r, q, b2, iw2):
    # d/db of (b / r^2) q^(-1/2):  (1/r^2) q^(-3/2) (q + b^2/r^2) = (1 - (1-g)/w^2)/(r^2 q^1.5)
    return (q + b2 / (r * r)) / (r * r * q * np.sqrt(q))


def _dw_integrand(r, q, b2, iw2):
    # (1 - g) / (r^2 q^(3/2)), with 1 - g = (1 - b^2/r^2 - q) w^2
    one_minus_g = (1.0 - b2 / (r * r) - q) / iw2
    return one_minus_g / (r * r * q * np.sqrt(q))


def _scatter_setup(model, b, w):
    shape, b, w, b2, iw2 = _inputs(model, b, w)
    scat, rm, qm = _scatters(model, b, b2, iw2)
    return shape, b, w, b2, iw2, scat, rm, qm


def _bridge_angle_flat(model, b, b2, iw2, scat, rm, qm):
    rc = model.r_crit
    if model.zero_range:
        phi = np.zeros_like(b)
    elif model.kind == "squarewell":
        phi = np.arcsin(b) - np.arcsin(b / rc)
    else:
        phi = np.zeros_like(b)
        s = scat
        if np.any(s):
            phi[s] = _bridge_integral(model, b2[s], iw2[s], rm[s], qm[s], _ang_integrand)
    return np.where(scat, phi, np.nan)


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
    shape, b, w, b2, iw2, scat, rm, qm = _scatter_setup(model, b, w)
    return _bridge_angle_flat(model, b, b2, iw2, scat, rm, qm).reshape(shape)


def _eps(iw2):
    return np.sqrt(np.clip(1.0 - iw2, 0.0, 1.0))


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
    shape, b, w, b2, iw2, scat, rm, qm = _scatter_setup(model, b, w)
    phi = _bridge_angle_flat(model, b, b2, iw2, scat, rm, qm)
    eps = _eps(iw2)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(scat, b / (eps * model.r_crit), 0.0)
    theta = np.pi - np.arcsin(b) - np.arcsin(np.clip(u, 0.0, 1.0)) - phi
    return np.where(scat, theta, np.nan).reshape(shape)


def dtheta_db(model: BridgeModel, b, w):
    """Derivative d theta / d b of :func:`scattering_angle` at fixed w, radians per sigma.

    Differentiated under the integral (valid where the radial speed stays positive, i.e.
    on every scattering orbit with b < 1):

        d theta/db = -1/sqrt(1 - b^2) - 1/sqrt(eps^2 r_c^2 - b^2)
                     - int_1^{r_c} (1 - (1 - g)/w^2) / (r^2 q^(3/2)) dr.

    Dry limit -2 / sqrt(1 - b^2); -inf at b = 1; NaN for bound (b, w).
    """
    shape, b, w, b2, iw2, scat, rm, qm = _scatter_setup(model, b, w)
    rc = model.r_crit
    eps = _eps(iw2)
    with np.errstate(divide="ignore", invalid="ignore"):
        outer = -1.0 / np.sqrt(1.0 - b2) - 1.0 / np.sqrt((eps * rc) ** 2 - b2)
        if model.zero_range:
            inner = np.zeros_like(b)
        elif model.kind == "squarewell":
            inner = 1.0 / np.sqrt(1.0 - b2) - 1.0 / np.sqrt(rc * rc - b2)
        else:
            inner = np.zeros_like(b)
            s = scat & (b < 1.0)
            if np.any(s):
                inner[s] = _bridge_integral(model, b2[s], iw2[s], rm[s], qm[s], _db_integrand)
        out = outer - inner
    out = np.where(b >= 1.0, -np.inf, out)
    return np.where(scat, out, np.nan).reshape(shape)


def dtheta_dw(model: BridgeModel, b, w):
    """Derivative d theta / d w of :func:`scattering_angle` at fixed b, radians per v_loss.

        d theta/dw = (b / w^3) [ 1 / (eps^2 sqrt(eps^2 r_c^2 - b^2))
                                 + int_1^{r_c} (1 - g) / (r^2 q^(3/2)) dr ].

    0 in the dry limit w = inf; NaN for bound (b, w).
    """
    shape, b, w, b2, iw2, scat, rm, qm = _scatter_setup(model, b, w)
    rc = model.r_crit
    eps = _eps(iw2)
    with np.errstate(divide="ignore", invalid="ignore"):
        outer = 1.0 / (eps * eps * np.sqrt((eps * rc) ** 2 - b2))
        inner = np.zeros_like(b)
        cont = not (model.zero_range or model.kind == "squarewell")
        s = scat & np.isfinite(w)
        if cont and np.any(s):
            inner[s] = _bridge_integral(model, b2[s], iw2[s], rm[s], qm[s], _dw_integrand)
        out = b * iw2 * np.sqrt(iw2) * (outer + inner)
    out = np.where(np.isinf(w), 0.0, out)
    return np.where(scat, out, np.nan).reshape(shape)


# -- bound orbits --------------------------------------------------------------------------
def _turning_point(model, b2, iw2, rm, ngrid=65, iters=62):
    """Smallest root r_max > 1 of q on a bound orbit (q(r_m) < 0), by bracketed bisection."""
    rc = model.r_crit
    grid = np.linspace(1.0, rc, ngrid)
    step = (rc - 1.0) / (ngrid - 1)
    vals = _q(model, grid, b2[..., None], iw2[..., None])
    vals[..., 0] = 1.0  # q(1) = 1 - b^2 >= 0: the orbit starts at the contact
    neg = vals < 0.0
    has = neg.any(axis=-1)
    k = np.argmax(neg, axis=-1)
    use_grid = has & (grid[k] <= rm)
    hi = np.where(use_grid, grid[k], rm)
    # all grid points before the first negative one have q >= 0: the root is above them
    j = np.where(use_grid, k - 1, np.floor((rm - 1.0) / step).astype(int))
    lo = np.minimum(grid[np.clip(j, 0, ngrid - 1)], hi)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        pos = _q(model, mid, b2, iw2) >= 0.0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    return 0.5 * (lo + hi)


def _time_integrand(r, q, b2, iw2):
    return 1.0 / np.sqrt(q)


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
        q1 = 1.0 - bs2
        half = 0.5 * (rmx - 1.0)
        one = np.ones_like(rmx)
        zero = np.zeros_like(rmx)
        ang = (_half(model, bs2, iws2, one, q1, 1.0, half, _ang_integrand, n)
               + _half(model, bs2, iws2, rmx, zero, -1.0, half, _ang_integrand, n))
        tim = (_half(model, bs2, iws2, one, q1, 1.0, half, _time_integrand, n)
               + _half(model, bs2, iws2, rmx, zero, -1.0, half, _time_integrand, n))
        rmax[s], phi[s], tarc[s] = rmx, 2.0 * ang, 2.0 * tim * np.sqrt(iws2)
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
    b = np.atleast_1d(np.asarray(b, dtype=float))
    wc = np.atleast_1d(v_crit(model, b, method="numeric"))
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
    q1 = 1.0 - b2
    one = np.ones_like(r)
    zero = np.zeros_like(r)
    mid = 0.5 * (1.0 + rmx)
    first = r <= mid

    def pair(anchor, q0, sign, length):
        return (_half(model, b2, iw2, anchor, q0, sign, length, _time_integrand, n),
                _half(model, b2, iw2, anchor, q0, sign, length, _ang_integrand, n))

    t_a, p_a = pair(one, q1, 1.0, np.where(first, r - 1.0, mid - 1.0))
    t_b, p_b = pair(rmx, zero, -1.0, np.where(first, 0.0, rmx - mid))
    t_c, p_c = pair(rmx, zero, -1.0, np.where(first, 0.0, rmx - r))
    return (t_a + t_b - t_c) * np.sqrt(iw2), p_a + p_b - p_c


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
