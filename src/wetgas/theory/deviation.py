"""The velocity-deviation matrix M' of one collision cycle and its determinant.

Reduced units: lengths in sigma, relative speeds w = v / v_loss, angles in radians,
theta_b in rad / sigma, theta_w in rad / v_loss.

The map
-------
At a fixed initial relative position r_i, the collision cycle (free flight, bridge,
rupture) maps the initial relative velocity v_i to the final one v_f.  M' = d v_f / d v_i
is its Jacobian; the centre-of-mass velocity is conserved and the relative motion does not
depend on it, so the deviation matrix of the pair in (V, v) is block diagonal,
M = diag(1_D, M'), and det M = det M' (the paper's Eq. (``mem_``)).

The paper's frame: e_x = v_i / w, e_y the unit normal part of r_i, so that
r_i = -X e_x + b e_y, X = x_i + x_col, x_col = sqrt(1 - b^2); e_3, ..., e_D complete the
basis.  The final velocity is v_f = u (cos theta e_x + sin theta e_y), u = sqrt(w^2 - 1),
eps = u / w, theta = theta(b, w) the scattering angle.

Derivation (any dimension D)
----------------------------
* d v_x: only the speed changes (b, e_x, e_y fixed):
  d v_f / d v_x = (du/dw) R1 + u theta_w R2 = (1/eps) R1 + u theta_w R2,
  with R1 = (cos theta, sin theta), R2 = (-sin theta, cos theta) in the (e_x, e_y) plane.
* d v_y = w alpha rotates e_x in its plane by the angle alpha: d e_x = alpha e_y.  The
  normal part of r_i, r_perp = r_i - (r_i . e_x) e_x, changes by
  -b alpha e_x + X alpha e_y, hence d b = X alpha (so d b / d v_y = X / w) and
  d e_y = -alpha e_x: the whole frame turns rigidly by alpha, and theta changes by
  theta_b X alpha.  The final velocity turns by alpha (1 + X theta_b):
  d v_f / d v_y = eps (1 + X theta_b) R2.
* d v_k = w beta (k >= 3) tilts e_x out of the plane: d e_x = beta e_k, d r_perp =
  X beta e_k, so d b = 0 and d e_y = (X / b) beta e_k: the plane of motion tilts about
  r_i and v_f gains d v_f = u (cos theta + (X / b) sin theta) beta e_k:
  d v_f / d v_k = eps (cos theta + (X / b) sin theta) e_k.

So, in the basis (e_x, e_y, e_3, ...),

    M' = [[ cos/eps - u theta_w sin,  -eps (1 + X theta_b) sin,  0 ...],
          [ sin/eps + u theta_w cos,  +eps (1 + X theta_b) cos,  0 ...],
          [ 0,  0,  eps (cos theta + (X/b) sin theta) 1_(D-2) ]],

which is the paper's matrix (its eps v_i theta_v is u theta_w), and exactly

    det M' = (1 + X theta_b) [eps (cos theta + (X / b) sin theta)]^(D - 2)

(theta_w drops out: the 2 x 2 block is R (diag(1/eps, eps(1 + X theta_b))) plus a shear).
The paper's Eq. (``DetM_``), (-1 + x_i theta_b) (1 - 1/w^2)^(D/2 - 1)
(1 + (x_i / b) sin theta)^(D - 2), follows by replacing x_col theta_b -> -2,
(x_col / b) sin theta -> 2 - 2 b^2 and cos theta -> 2 b^2 - 1, which holds exactly only
for dry hard spheres (theta = pi - 2 arcsin b); for wet pairs the relative error is
O(sigma / x_i).  Eq. (DetM) keeps only the leading terms x_i theta_b and
(x_i / b) sin theta.

Bound pairs
-----------
For a bound pair "final" is a moment inside the bridge.  At a core contact the speed is
w again (the depth is g(1) = 1, the same as before contact), so the map to the state at a
contact (theta: the accumulated polar angle of the velocity there) has the same structure
with u -> w, eps -> 1: det = (1 + X theta_b) (cos theta + (X / b) sin theta)^(D - 2).  At a
fixed time between contacts the speed s(b, w) also varies and this form is not exact.
"""

from __future__ import annotations

import numpy as np

from wetgas.errors import ParameterError, check_dimension, check_range

__all__ = [
    "det_deviation",
    "det_deviation_bound",
    "deviation_matrix",
    "deviation_matrix_bound",
    "deviation_matrix_numeric",
    "paper_frame",
]

FORMS = ("exact", "paper", "leading")


def paper_frame(r_i, v_i):
    """The paper's orthonormal frame of a pair state, with its b and X.

    Parameters
    ----------
    r_i : array_like, shape (D,)
        Relative position in sigma.
    v_i : array_like, shape (D,)
        Relative velocity (any units, non-zero).

    Returns
    -------
    Q : ndarray, shape (D, D)
        Columns e_x = v_i / |v_i|, e_y (unit normal part of r_i), then an orthonormal
        completion (any: M' is a multiple of the identity there).
    b : float
        Impact parameter |r_perp| in sigma.
    X : float
        -r_i . e_x in sigma (X = x_i + sqrt(1 - b^2) on the way in).
    """
    r = np.asarray(r_i, dtype=float).ravel()
    v = np.asarray(v_i, dtype=float).ravel()
    D = r.size
    if D < 2 or v.size != D:
        raise ParameterError("r_i, v_i", (r.size, v.size), "two vectors of one length D >= 2")
    nv = float(np.linalg.norm(v))
    if not nv > 0:
        raise ParameterError("v_i", v.tolist(), "a non-zero velocity")
    ex = v / nv
    X = -float(r @ ex)
    perp = r + X * ex
    b = float(np.linalg.norm(perp))
    cols = [ex]
    if b > 1e-14 * max(1.0, float(np.linalg.norm(r))):
        cols.append(perp / b)
    else:
        b = 0.0
    for k in np.argsort(np.abs(ex)):  # Gram-Schmidt completion with the coordinate axes
        if len(cols) == D:
            break
        e = np.zeros(D)
        e[k] = 1.0
        for c in cols:
            e -= (e @ c) * c
        n = np.linalg.norm(e)
        if n > 1e-8:
            cols.append(e / n)
    return np.column_stack(cols), b, X


def _prepare(theta, theta_b, theta_w, b, w, x_i, D, *, bound):
    D = check_dimension(D)
    for name, val in (("theta", theta), ("theta_b", theta_b), ("theta_w", theta_w)):
        check_range(name, val)
    check_range("b", b, 0.0, 1.0)
    check_range("x_i", x_i, 0.0)
    if bound:
        check_range("w", w, 0.0, lo_open=True)
    else:
        check_range("w", w, 1.0, lo_open=True, allow_inf=True)
    if D > 2 and np.any(np.asarray(b) == 0.0):
        raise ParameterError("b", b, "(0, 1] for D > 2 (the plane of motion needs b > 0)")
    th, thb, thw, b, w, x_i = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                                   (theta, theta_b, theta_w, b, w, x_i)))
    return D, th, thb, thw, b, w, x_i


def _assemble(D, c, s, col_x_r1, col_x_r2, col_y, diag):
    out = np.zeros(c.shape + (D, D))
    out[..., 0, 0] = col_x_r1 * c - col_x_r2 * s
    out[..., 1, 0] = col_x_r1 * s + col_x_r2 * c
    out[..., 0, 1] = -col_y * s
    out[..., 1, 1] = col_y * c
    for k in range(2, D):
        out[..., k, k] = diag
    return out


def _out_of_plane(th, b, X):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.cos(th) + np.where(b > 0, X / b, 0.0) * np.sin(th)


def deviation_matrix(theta, theta_b, theta_w, b, w, x_i, D):
    """M' = d v_f / d v_i of a scattering collision cycle, in the paper's frame (exact).

    Parameters
    ----------
    theta : array_like
        Scattering angle theta(b, w) in radians (e.g.
        :func:`wetgas.models.orbits.scattering_angle`).
    theta_b : array_like
        d theta / d b at fixed w, rad / sigma.
    theta_w : array_like
        d theta / d w at fixed b, rad / v_loss (ignored where w = inf, the dry limit).
    b : array_like
        Impact parameter in sigma, 0 <= b <= 1 (b > 0 for D > 2).
    w : array_like
        Relative speed in v_loss, w > 1 (scattering); inf for dry spheres.
    x_i : array_like
        Free-flight distance to contact in sigma, >= 0; X = x_i + sqrt(1 - b^2).
    D : int
        Dimension, >= 2.

    Returns
    -------
    ndarray, shape broadcast(inputs) + (D, D)
        Rows: components of d v_f along (e_x, e_y, e_3, ...); columns: d v_i along them.
    """
    D, th, thb, thw, b, w, x_i = _prepare(theta, theta_b, theta_w, b, w, x_i, D, bound=False)
    X = x_i + np.sqrt(1.0 - b * b)
    dry = np.isinf(w)
    with np.errstate(invalid="ignore"):
        u = np.sqrt(w * w - 1.0)
        eps = np.where(dry, 1.0, u / w)
        u_thw = np.where(dry, 0.0, u * thw)
    c, s = np.cos(th), np.sin(th)
    return _assemble(D, c, s, 1.0 / eps, u_thw, eps * (1.0 + X * thb),
                     eps * _out_of_plane(th, b, X))


def deviation_matrix_bound(theta, theta_b, theta_w, b, w, x_i, D):
    """M' of a bound pair, from the start of the cycle to a core contact (speed w there).

    ``theta``, ``theta_b``, ``theta_w``: the unwrapped polar angle of the velocity at that
    contact and its derivatives at fixed contact number (radians, rad / sigma,
    rad / v_loss).  Same structure as :func:`deviation_matrix` with u -> w, eps -> 1;
    other parameters as there, with any w > 0.
    """
    D, th, thb, thw, b, w, x_i = _prepare(theta, theta_b, theta_w, b, w, x_i, D, bound=True)
    X = x_i + np.sqrt(1.0 - b * b)
    c, s = np.cos(th), np.sin(th)
    return _assemble(D, c, s, np.ones_like(th), w * thw, 1.0 + X * thb, _out_of_plane(th, b, X))


def _det(th, thb, b, eps, x_i, D, form):
    if form not in FORMS:
        raise ParameterError("form", form, "one of " + ", ".join(FORMS))
    with np.errstate(divide="ignore", invalid="ignore"):
        if form == "exact":
            X = x_i + np.sqrt(1.0 - b * b)
            return (1.0 + X * thb) * (eps * _out_of_plane(th, b, X)) ** (D - 2)
        sin_term = np.where(b > 0, x_i / b, 0.0) * np.sin(th)
        if form == "paper":  # Eq. (DetM_)
            return (-1.0 + x_i * thb) * eps ** (D - 2) * (1.0 + sin_term) ** (D - 2)
        return x_i * thb * eps ** (D - 2) * sin_term ** (D - 2)  # Eq. (DetM), signed


def det_deviation(theta, theta_b, b, w, x_i, D, *, form: str = "exact"):
    """det M' of a scattering cycle (theta_w drops out of the determinant).

    Parameters
    ----------
    theta, theta_b, b, w, x_i, D
        As in :func:`deviation_matrix`.
    form : {'exact', 'paper', 'leading'}
        ``exact``: (1 + X theta_b) [eps (cos theta + (X/b) sin theta)]^(D-2);
        ``paper``: the paper's Eq. (``DetM_``), (-1 + x_i theta_b) eps^(D-2)
        (1 + (x_i/b) sin theta)^(D-2) (exact only for dry spheres);
        ``leading``: Eq. (DetM) with its sign, x_i theta_b eps^(D-2) ((x_i/b) sin theta)^(D-2).

    Returns
    -------
    ndarray
        Dimensionless determinant, broadcast over the inputs.
    """
    D, th, thb, _, b, w, x_i = _prepare(theta, theta_b, 0.0, b, w, x_i, D, bound=False)
    with np.errstate(invalid="ignore"):
        eps = np.where(np.isinf(w), 1.0, np.sqrt(1.0 - 1.0 / (w * w)))
    return _det(th, thb, b, eps, x_i, D, form)


def det_deviation_bound(theta, theta_b, b, x_i, D, *, form: str = "exact"):
    """det M' of a bound pair up to a core contact: eps = 1 (speed unchanged).

    ``exact``: (1 + X theta_b) (cos theta + (X/b) sin theta)^(D-2); ``paper``:
    (-1 + x_i theta_b) (1 + (x_i/b) sin theta)^(D-2) (Eq. (``DetM_``) with the step function,
    whose dry-sphere replacements do not hold for bound orbits at all); ``leading``:
    x_i theta_b ((x_i/b) sin theta)^(D-2).  Arguments as :func:`deviation_matrix_bound`.
    """
    D, th, thb, _, b, _, x_i = _prepare(theta, theta_b, 0.0, b, 1.0, x_i, D, bound=True)
    return _det(th, thb, b, np.ones_like(th), x_i, D, form)


def deviation_matrix_numeric(model, b: float, w: float, x_i: float, D: int = 2, *,
                             h: float = 1e-5, contact: int | None = None,
                             rtol: float = 1e-13, atol: float = 1e-14) -> np.ndarray:
    """M' by central finite differences of the direct integrator (a reference, slow).

    Each component of the initial relative velocity (in the paper's frame) is perturbed by
    +-h w at fixed r_i; the collision cycle is integrated by
    :func:`wetgas.models.integrate.integrate_collision` and the final velocities (or, with
    ``contact=n``, the velocities just after the n-th core contact of a bound pair) are
    differenced.

    Parameters
    ----------
    model : BridgeModel or None
        None for dry hard spheres.
    b, w, x_i, D
        Initial state as in :func:`wetgas.models.integrate.impact_state`.
    h : float
        Relative step, 0 < h < 0.1 (truncation error O(h^2), integrator noise
        O(rtol / h)).
    contact : int, optional
        Differentiate the velocity after this core contact (>= 1) instead of the final one.
    rtol, atol : float
        Integrator tolerances.

    Returns
    -------
    ndarray, shape (D, D)
        In the paper's frame (rows: d v along e_x, e_y, ...; columns: d v_i along them).
    """
    from wetgas.models.integrate import impact_state, integrate_collision

    check_range("h", h, 0.0, 0.1, lo_open=True, hi_open=True)
    if contact is not None and (int(contact) != contact or contact < 1):
        raise ParameterError("contact", contact, "None or an integer >= 1")
    r0, v0 = impact_state(b, w, x_i, D)
    kw = dict(rtol=rtol, atol=atol)
    if contact is not None:
        kw["max_contacts"] = max(int(contact), 2)

    def final(v):
        res = integrate_collision(model, r0, v, **kw)
        if contact is None:
            if res.outcome != "scattered":
                raise ParameterError("(b, w)", (b, w), "a scattering state (got "
                                     f"{res.outcome} at a perturbed velocity)")
            return res.v_final
        if res.n_contacts < contact:
            raise ParameterError("contact", contact, f"<= {res.n_contacts} contacts here")
        return res.contact_velocities[contact - 1]

    J = np.empty((D, D))
    step = h * w
    for k in range(D):
        dv = np.zeros(D)
        dv[k] = step
        J[:, k] = (final(v0 + dv) - final(v0 - dv)) / (2.0 * step)
    return J

