"""The bound/scattered boundary of a bridged pair: v_crit(b) and its inverse b_crit(v).

Reduced units: b in sigma, speeds in v_loss (w = v / v_loss).

Derivation (any force law).  After the first contact the radial motion has energy
w^2 - 1 (units of E_loss) in the effective potential  w^2 b^2 / r^2 - g(r).  The pair
escapes iff the energy exceeds the effective potential on the whole bridge region:

    w^2 - 1 > w^2 b^2 / r^2 - g(r)   for all r in [1, r_crit]
    <=>  w^2 > h_b(r) = (1 - g(r)) / (1 - b^2 / r^2)   for all r,

so  w_crit(b)^2 = max_{1 <= r <= r_crit} h_b(r).  This is the tangency of the effective
potential with the asymptotic energy (an interior maximum, Extended model) or the rupture
point itself (maximum at r_crit: Minimal model and square well, whose effective potential
is convex).  h_b grows with b at every r, so w_crit(b) is increasing and the inverse
b_crit(w) is single valued: pairs with b < b_crit(w) scatter, the rest are bound.

Closed forms: Eq. (MCMkrit), w_crit = 1 / sqrt(1 - b^2 / r_c^2), exact for the Minimal
model and the square well for every b <= 1 <= r_c; Eq. (ECMkrit) for the Extended model
(see :func:`b_crit_extended_paper`).
"""

from __future__ import annotations

import numpy as np

from wetgas.errors import check_range
from wetgas.models.bridge import BridgeModel

_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)


def _h(model: BridgeModel, r, b2):
    """h_b(r) = (1 - g(r)) / (1 - b^2/r^2), with its finite limit at r = b = 1."""
    num = 1.0 - model.depth(r)
    den = 1.0 - b2 / (r * r)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = num / den
    lim = 0.5 * model.contact_force()  # (1-g) ~ f(1)(r-1), 1 - 1/r^2 ~ 2(r-1)
    return np.where(den <= 0.0, lim, out)


def v_crit(model: BridgeModel, b, *, method: str = "auto"):
    """Critical relative speed w_crit(b) = v_crit / v_loss.

    Parameters
    ----------
    model : BridgeModel
    b : array_like
        Impact parameter in units of sigma, 0 <= b <= 1.
    method : {'auto', 'closed', 'numeric'}
        ``closed`` uses Eq. (MCMkrit) (Minimal model, square well, or r_crit = 1);
        ``numeric`` maximises h_b(r) over the bridge (works for every force law);
        ``auto`` takes the closed form where it is exact.
    """
    check_range("b", b, 0.0, 1.0)
    b = np.asarray(b, dtype=float)
    closed_ok = model.zero_range or model.kind in ("minimal", "squarewell")
    if model.zero_range or method == "closed" or (method == "auto" and closed_ok):
        if not closed_ok:
            raise ValueError("the closed form Eq. (MCMkrit) holds for minimal/squarewell only")
        with np.errstate(divide="ignore"):
            return 1.0 / np.sqrt(1.0 - b * b / model.r_crit**2)
    return np.sqrt(_max_h(model, b))


def _max_h(model: BridgeModel, b, ngrid: int = 129, iters: int = 60):
    """Vectorised max over r in [1, r_c] of h_b(r): grid bracket, then golden section."""
    rc = model.r_crit
    b2 = np.atleast_1d(b * b)[..., None]
    grid = np.linspace(1.0, rc, ngrid)
    vals = _h(model, grid, b2)
    k = np.argmax(vals, axis=-1)
    step = (rc - 1.0) / (ngrid - 1)
    lo = np.clip(1.0 + (k - 1) * step, 1.0, rc)[..., None]
    hi = np.clip(1.0 + (k + 1) * step, 1.0, rc)[..., None]
    for _ in range(iters):  # golden-section shrink of [lo, hi] around the maximum
        x1 = hi - _GOLDEN * (hi - lo)
        x2 = lo + _GOLDEN * (hi - lo)
        left = _h(model, x1, b2) > _h(model, x2, b2)
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
    mid = 0.5 * (lo + hi)
    f1 = f2 = _h(model, mid, b2)
    best = np.maximum(np.maximum(f1, f2), vals.max(axis=-1, keepdims=True))
    endpoints = np.maximum(_h(model, np.float64(rc), b2), _h(model, np.float64(1.0), b2))
    return np.maximum(best, endpoints)[..., 0].reshape(np.shape(b))


def b_crit(model: BridgeModel, w, *, method: str = "auto", tol: float = 1e-13):
    """Critical impact parameter b_crit(w) in sigma: b < b_crit scatters, b > b_crit binds.

    Clipped to [0, 1]: b_crit = 0 for w <= 1 (everything binds) and b_crit = 1 once
    w >= w_crit(1) (everything scatters).

    Parameters
    ----------
    w : array_like
        Relative speed in units of v_loss, w >= 0 (inf allowed: the dry limit).
    method : {'auto', 'closed', 'numeric'}
        ``closed``: r_c sqrt(1 - 1/w^2) (Minimal model, square well) or Eq. (ECMkrit)
        (Extended model); ``numeric``: bisection on the monotone w_crit(b).
    """
    check_range("w", w, 0.0, allow_inf=True)
    w = np.asarray(w, dtype=float)
    rc = model.r_crit
    closed_ok = model.zero_range or model.kind in ("minimal", "squarewell")
    if method in ("auto", "closed") and closed_ok:
        with np.errstate(divide="ignore", invalid="ignore"):
            bc = rc * np.sqrt(np.clip(1.0 - 1.0 / (w * w), 0.0, 1.0))
        return np.clip(bc, 0.0, 1.0)
    if method == "closed":
        if model.kind != "extended":
            raise ValueError("no closed form b_crit for a custom force law")
        return b_crit_extended_paper(w, rc)
    lo = np.zeros_like(w)
    hi = np.ones_like(w)
    wmax = v_crit(model, np.float64(1.0))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        scat = v_crit(model, mid) < w
        lo = np.where(scat, mid, lo)
        hi = np.where(scat, hi, mid)
        if np.all(hi - lo < tol):
            break
    out = 0.5 * (lo + hi)
    out = np.where(w <= 1.0, 0.0, out)
    return np.where(w >= wmax, 1.0, out)


def b_crit_extended_paper(w, r_crit):
    """Eq. (ECMkrit) of the paper: b_crit(w) for the Extended model, clipped to [0, 1].

    delta = r_c / (r_c - 1), w = v / v_loss; real where the square root is.
    """
    w = np.asarray(w, dtype=float)
    d = r_crit / (r_crit - 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        inner = 8.0 + d * d - 8.0 * w * w
        rad = (-8.0 - 20.0 * d**2 + d**4 + 16.0 * w**2 + 20.0 * d**2 * w**2 - 8.0 * w**4
               - d * np.power(np.where(inner > 0, inner, np.nan), 1.5))
        bc = np.sqrt(rad) / (4.0 * np.sqrt(2.0) * w * (d - 1.0))
    # beyond the range where the root is real every pair scatters (w large) or binds (w <= 1)
    bc = np.where(np.isnan(bc), np.where(w > 1.0, 1.0, 0.0), bc)
    return np.clip(bc, 0.0, 1.0)
