"""Direct integration of one collision of a pair: free flight, bridge, rupture.

This module integrates the relative motion of a pair of spheres *without* using any closed
form of the two-body problem (no scattering-angle integral, no v_crit): it is the
independent reference that the closed forms of :mod:`wetgas.models` and
:mod:`wetgas.theory` are checked against.

Reduced units (those of :mod:`wetgas.models.bridge`): lengths in the diameter sigma,
relative speeds in v_loss (E_loss = m v_loss^2 / 4), times in sigma / v_loss, energies of
the relative motion in E_loss, so that the kinetic energy of the relative motion is |v|^2.

The pair, in its relative coordinate r = r_1 - r_2 and relative velocity v = v_1 - v_2
(any dimension D >= 2), goes through

1. **free flight** until the first contact |r| = 1 (an exact root of a quadratic);
2. **contact**: hard-core specular reflection of the radial relative velocity; the bridge
   forms (potential -g(r), the same depth -1 as before contact, so no energy jump);
3. **bridge**: r'' = -(1/2) f(|r|) r_hat for 1 < |r| < r_crit (``scipy.integrate.solve_ivp``,
   DOP853, terminal events at |r| = 1 and |r| = r_crit; a further core contact is again a
   specular reflection).  The square well has no force inside the bridge: its flight is
   exact, and at |r| = r_crit the radial kick rule applies: if the radial speed obeys
   v_r^2 > 1 it becomes sqrt(v_r^2 - 1) outward (rupture), else it is reflected (bound);
4. **rupture** at |r| = r_crit (continuous models: the bridge simply ends; the potential is
   continuous there, so the final speed is sqrt(w^2 - 1)).

A pair that is still bridged ``t_max`` after its first contact, or after ``max_contacts``
core contacts, is reported as ``bound``.  For continuous models this is decided after the
first arc: a scattering pair never returns to contact (its radial velocity cannot vanish),
a bound one oscillates between 1 and r_max < r_crit forever.

The frame of the paper (its Eq. (Defex)): e_x = v_0 / |v_0|, e_y the unit vector along the
part of r_0 normal to v_0, so that r_0 = -X e_x + b e_y with the impact parameter b >= 0
and X = x_i + sqrt(1 - b^2).  Angles are measured in the (e_x, e_y) plane; the pair
circles clockwise there (angular momentum -b w), and the scattering angle ``theta`` is the
polar angle of the final velocity, *unwrapped* along the orbit (it can be negative or
exceed 2 pi for orbits that spiral).  Dry hard spheres: theta = pi - 2 arcsin b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from wetgas.errors import ParameterError, check_finite, check_range
from wetgas.models.bridge import BridgeModel

__all__ = ["CollisionResult", "Trajectory", "impact_state", "integrate_collision",
           "integrate_impact"]

OUTCOMES = ("scattered", "bound", "missed")


@dataclass(frozen=True)
class Trajectory:
    """A sampled relative trajectory (for figures and tests).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times in sigma / v_loss (non-decreasing; an impulsive event appears as two samples
        at the same time, before and after).
    r, v : ndarray, shape (n, D)
        Relative position (sigma) and velocity (v_loss).
    bridged : ndarray of bool, shape (n,)
        True where the bridge exists (potential -g(|r|)), False before the first contact
        (potential -1) and after the rupture (potential 0).
    """

    t: np.ndarray
    r: np.ndarray
    v: np.ndarray
    bridged: np.ndarray


@dataclass(frozen=True)
class CollisionResult:
    """Outcome of :func:`integrate_collision` (reduced units, see the module docstring).

    Attributes
    ----------
    outcome : {'scattered', 'bound', 'missed'}
        ``missed``: the pair never touches (b > 1 or moving apart).
    v_final : ndarray, shape (D,)
        Final relative velocity (scattered or missed); for bound pairs the velocity at the
        end of the integration.
    r_final : ndarray, shape (D,)
        Relative position at the end (rupture point, or where the integration stopped).
    t_final : float
        Time at which the integration stopped (rupture time for scattered pairs).
    t_contact : float
        Time of the first contact (inf if missed).
    t_rupture : float
        Time of the rupture (nan if bound or missed; equals t_contact for dry spheres).
    n_contacts : int
        Number of core contacts (reflections at |r| = 1).
    b, X : float
        Impact parameter and distance -r_0 . e_x of the start (sigma).
    theta : float
        Unwrapped polar angle of the final velocity in the (e_x, e_y) plane (radians): the
        scattering angle of scattered pairs, 0 for missed ones, the current angle for bound.
    contact_times : ndarray, shape (n_contacts,)
    contact_theta : ndarray, shape (n_contacts,)
        Unwrapped polar angle of the velocity just after each contact.
    contact_velocities : ndarray, shape (n_contacts, D)
        Relative velocity just after each contact (speed w at every contact).
    contact_phi : ndarray, shape (n_contacts,)
        Polar angle swept by r (clockwise, >= 0) from the start to each contact.
    r_max : float
        Bound orbits: the turning distance of the first arc (nan otherwise).
    phi_arc, t_arc : float
        Bound orbits: polar angle swept and time between the first two contacts (nan if
        fewer than two contacts).
    energy_drift : float
        Largest |E - (w^2 - 1)| seen at the events (integration accuracy indicator).
    trajectory : Trajectory or None
        Only with ``record=True``.
    """

    outcome: str
    v_final: np.ndarray
    r_final: np.ndarray
    t_final: float
    t_contact: float
    t_rupture: float
    n_contacts: int
    b: float
    X: float
    theta: float
    contact_times: np.ndarray
    contact_theta: np.ndarray
    contact_velocities: np.ndarray
    contact_phi: np.ndarray
    r_max: float
    phi_arc: float
    t_arc: float
    energy_drift: float
    trajectory: Trajectory | None = field(default=None, repr=False)

    @property
    def scattered(self) -> bool:
        return self.outcome == "scattered"

    @property
    def bound(self) -> bool:
        return self.outcome == "bound"


# ---------------------------------------------------------------------------------------
# helpers


def _plane_frame(r0, v0):
    """e_x along v0, e_y along the normal part of r0; returns (ex, ey, b, X)."""
    D = r0.size
    ex = v0 / np.linalg.norm(v0)
    X = -float(r0 @ ex)
    perp = r0 + X * ex
    b = float(np.linalg.norm(perp))
    if b > 1e-14 * max(1.0, float(np.linalg.norm(r0))):
        ey = perp / b
    else:  # head-on: any normal direction spans a valid plane
        k = int(np.argmin(np.abs(ex)))
        ey = np.zeros(D)
        ey[k] = 1.0
        ey -= (ey @ ex) * ex
        ey /= np.linalg.norm(ey)
        b = 0.0
    return ex, ey, b, X


def _force_scalar(model: BridgeModel):
    """A fast scalar f(r), analytically continued past [1, r_crit] (smooth event steps).

    Minimal: the constant; Extended: the linear law (repulsive beyond r_crit); custom: the
    table, clamped at its ends.
    """
    rc = model.r_crit
    if model.kind == "minimal":
        c = 1.0 / (rc - 1.0)
        return lambda r: c
    if model.kind == "extended":
        c = 2.0 / (rc - 1.0) ** 2
        return lambda r: c * (rc - r)
    grid, _, fvals = model._table
    return lambda r: float(np.interp(r, grid, fvals))


def _time_to_unit_sphere(r, v):
    """Earliest t >= 0 with |r + v t| = 1 for |r| >= 1 approaching, else inf."""
    rv = float(r @ v)
    vv = float(v @ v)
    c = float(r @ r) - 1.0
    if rv >= 0.0 or vv == 0.0:
        return math.inf
    disc = rv * rv - vv * c
    if disc < 0.0:
        if disc < -4.0 * np.finfo(float).eps * rv * rv:
            return math.inf
        disc = 0.0  # grazing within round-off
    return max(c, 0.0) / (-rv + math.sqrt(disc))


def _reflect(r, v):
    """Specular reflection of the radial part of v at the sphere through r."""
    n = r / np.linalg.norm(r)
    return v - 2.0 * float(v @ n) * n


def _swept(ra, rb, ex, ey):
    """Polar angle (>= 0, < pi) swept along a straight chord from ra to rb."""
    xa, ya = float(ra @ ex), float(ra @ ey)
    xb, yb = float(rb @ ex), float(rb @ ey)
    return math.atan2(abs(xa * yb - ya * xb), xa * xb + ya * yb)


class _Run:
    """Mutable bookkeeping of one integration (kept out of the public result)."""

    def __init__(self, model, r0, v0, record):
        self.model = model
        self.ex, self.ey, self.b, self.X = _plane_frame(r0, v0)
        self.w2 = float(v0 @ v0)
        self.phi0 = math.atan2(self.b, -self.X)
        self.Phi = 0.0  # clockwise polar angle swept so far
        self.t = 0.0
        self.r = r0.copy()
        self.v = v0.copy()
        self.contact_times: list[float] = []
        self.contact_theta: list[float] = []
        self.contact_vel: list[np.ndarray] = []
        self.contact_phi: list[float] = []
        self.r_max = math.nan
        self.drift = 0.0
        self.record = record
        self.rec_t: list[float] = []
        self.rec_r: list[np.ndarray] = []
        self.rec_v: list[np.ndarray] = []
        self.rec_b: list[bool] = []

    # -- angles --------------------------------------------------------------------------
    def velocity_angle(self, r, v):
        """Unwrapped polar angle of v: polar angle of r plus the angle of v relative to r."""
        x, y = float(r @ self.ex), float(r @ self.ey)
        vx, vy = float(v @ self.ex), float(v @ self.ey)
        rad = math.hypot(x, y)
        rhat = (x / rad, y / rad)
        that = (-rhat[1], rhat[0])  # counter-clockwise tangent
        delta = math.atan2(vx * that[0] + vy * that[1], vx * rhat[0] + vy * rhat[1])
        return self.phi0 - self.Phi + delta

    # -- bookkeeping ---------------------------------------------------------------------
    def sample(self, bridged):
        if self.record:
            self.rec_t.append(self.t)
            self.rec_r.append(self.r.copy())
            self.rec_v.append(self.v.copy())
            self.rec_b.append(bridged)

    def check_energy(self):
        g = float(self.model.depth(np.linalg.norm(self.r))) if self.model is not None else 1.0
        self.drift = max(self.drift, abs(float(self.v @ self.v) - g - (self.w2 - 1.0)))

    def fly(self, dt, bridged):
        """Exact straight flight for dt (free or square-well interior)."""
        r_new = self.r + self.v * dt
        self.Phi += _swept(self.r, r_new, self.ex, self.ey)
        self.r = r_new
        self.t += dt
        self.sample(bridged)

    def contact(self):
        """Core contact at |r| = 1: put r exactly on the sphere and reflect v."""
        self.r = self.r / np.linalg.norm(self.r)
        self.sample(True)
        self.v = _reflect(self.r, self.v)
        self.sample(True)
        self.contact_times.append(self.t)
        self.contact_vel.append(self.v.copy())
        self.contact_theta.append(self.velocity_angle(self.r, self.v))
        self.contact_phi.append(self.Phi)
        if self.model is not None:
            self.check_energy()

    def result(self, outcome, t_contact, t_rupture):
        ct = np.asarray(self.contact_times)
        cphi = np.asarray(self.contact_phi)
        if outcome == "bound" and ct.size >= 2:
            phi_arc, t_arc = float(cphi[1] - cphi[0]), float(ct[1] - ct[0])
        else:
            phi_arc = t_arc = math.nan
        if outcome == "missed":
            theta = 0.0
        else:
            theta = self.velocity_angle(self.r, self.v)
        traj = None
        if self.record:
            traj = Trajectory(np.asarray(self.rec_t), np.asarray(self.rec_r),
                              np.asarray(self.rec_v), np.asarray(self.rec_b, dtype=bool))
        D = self.r.size
        return CollisionResult(
            outcome=outcome, v_final=self.v.copy(), r_final=self.r.copy(), t_final=self.t,
            t_contact=t_contact, t_rupture=t_rupture, n_contacts=len(self.contact_times),
            b=self.b, X=self.X, theta=theta, contact_times=ct,
            contact_theta=np.asarray(self.contact_theta),
            contact_velocities=np.asarray(self.contact_vel).reshape(-1, D),
            contact_phi=cphi, r_max=self.r_max if outcome == "bound" else math.nan,
            phi_arc=phi_arc, t_arc=t_arc, energy_drift=self.drift, trajectory=traj)


# ---------------------------------------------------------------------------------------
# the bridge phase


def _square_well(run: _Run, rc, t_max, max_contacts, zero_range):
    """Exact flight inside a square-well bridge, starting just after a core contact."""
    rc2 = rc * rc
    while True:
        if zero_range:  # the bridge ends at the contact itself
            dt = 0.0
        else:  # outward from |r| = 1 to |r| = rc
            rv = float(run.r @ run.v)
            vv = float(run.v @ run.v)
            dt = (rc2 - 1.0) / (rv + math.sqrt(rv * rv + vv * (rc2 - 1.0)))
        if run.t + dt > t_max:
            run.fly(t_max - run.t, True)
            return "bound", math.nan
        run.fly(dt, True)
        n = run.r / np.linalg.norm(run.r)
        vr = float(run.v @ n)
        if vr * vr > 1.0:  # rupture: the radial kinetic energy pays E_loss
            run.sample(True)
            run.v = run.v + (math.sqrt(vr * vr - 1.0) - vr) * n
            run.sample(False)
            return "scattered", run.t
        if zero_range:  # captured into a pair sliding in contact: no arcs to follow
            return "bound", math.nan
        run.sample(True)
        run.v = run.v - 2.0 * vr * n  # reflected back into the bridge
        run.sample(True)
        if math.isnan(run.r_max):
            run.r_max = rc
        # inward from |r| = rc to the core: disc = w^2 (1 - b^2) >= 0
        rv = float(run.r @ run.v)
        vv = float(run.v @ run.v)
        disc = max(rv * rv - vv * (rc2 - 1.0), 0.0)
        dt = (rc2 - 1.0) / (-rv + math.sqrt(disc))
        if run.t + dt > t_max:
            run.fly(t_max - run.t, True)
            return "bound", math.nan
        run.fly(dt, True)
        run.contact()
        if len(run.contact_times) >= max_contacts:
            return "bound", math.nan


def _continuous(run: _Run, rc, t_max, max_contacts, rtol, atol):
    """ODE integration of the bridge phase of a continuous force law.

    The force is analytically continued past [1, r_crit] (see :func:`_force_scalar`), so
    every DOP853 step is smooth and accurate up to the events.  Terminal events stop at
    |r| = 1 (inward) and |r| = r_crit (outward).  A nearly tangent crossing of r_crit (or a
    grazing return to the core) can go in and out within one step, with no sign change
    at the step ends; the turning points r . v = 0 are therefore recorded too, and a
    maximum beyond r_crit (minimum inside the core) reveals such a crossing, which is then
    located on the dense output and re-integrated.
    """
    D = run.r.size
    force = _force_scalar(run.model)
    ex, ey = run.ex, run.ey
    rc2 = rc * rc

    def rhs(t, y):
        r = y[:D]
        v = y[D:2 * D]
        rr2 = float(r @ r)
        rr = math.sqrt(rr2)
        acc = (-0.5 * force(rr) / rr) * r
        lz = float(r @ ex) * float(v @ ey) - float(r @ ey) * float(v @ ex)
        out = np.empty(2 * D + 1)
        out[:D] = v
        out[D:2 * D] = acc
        out[2 * D] = -lz / rr2
        return out

    def core(t, y):
        r = y[:D]
        return float(r @ r) - 1.0

    def rupture(t, y):
        r = y[:D]
        return float(r @ r) - rc2

    def turn_out(t, y):
        return float(y[:D] @ y[D:2 * D])

    def turn_in(t, y):
        return float(y[:D] @ y[D:2 * D])

    core.terminal, core.direction = True, -1.0
    rupture.terminal, rupture.direction = True, 1.0
    turn_out.terminal, turn_out.direction = False, -1.0
    turn_in.terminal, turn_in.direction = False, 1.0

    while True:
        y0 = np.concatenate([run.r, run.v, [run.Phi]])
        sol = solve_ivp(rhs, (run.t, t_max), y0, method="DOP853", rtol=rtol, atol=atol,
                        events=(core, rupture, turn_out, turn_in), dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"bridge integration failed: {sol.message}")
        t_stop = float(sol.t[-1])
        # crossings hidden inside a step: a maximum beyond r_crit, a minimum inside the core
        hidden = [(float(t), rupture) for t, y in zip(sol.t_events[2], sol.y_events[2],
                                                      strict=True)
                  if float(y[:D] @ y[:D]) >= rc2 and t <= t_stop]
        hidden += [(float(t), core) for t, y in zip(sol.t_events[3], sol.y_events[3],
                                                   strict=True)
                   if float(y[:D] @ y[:D]) <= 1.0 and t <= t_stop]
        for t, y in zip(sol.t_events[2], sol.y_events[2], strict=True):
            if math.isnan(run.r_max) and float(y[:D] @ y[:D]) < rc2 and (
                    not hidden or t < min(h[0] for h in hidden)):
                run.r_max = float(np.linalg.norm(y[:D]))
        if hidden:
            t_turn, which = min(hidden, key=lambda h: h[0])
            k = max(int(np.searchsorted(sol.t, t_turn)) - 1, 0)
            t_a, y_a = float(sol.t[k]), sol.y[:, k]
            h = lambda tt, ev=which, dense=sol.sol: ev(tt, dense(tt))
            t_guess = t_a if h(t_a) * h(t_turn) > 0 else brentq(h, t_a, t_turn, xtol=1e-15)
            t_e, yend = _refine_event(rhs, which, D, t_a, y_a, t_guess, rtol, atol)
            steps = sol.t[1:k + 1]
        elif sol.status == 1:
            # the event state comes from the (lower-order) dense interpolant: re-integrate
            # it from the last accepted step with Newton updates of the event time
            which = core if sol.t_events[0].size else rupture
            t_e, yend = _refine_event(rhs, which, D, float(sol.t[-2]), sol.y[:, -2],
                                      t_stop, rtol, atol)
            steps = sol.t[1:-1]
        else:  # reached t_max still bridged
            which, t_e, yend = None, t_stop, sol.y[:, -1]
            steps = sol.t[1:-1]
        if run.record:  # the accepted steps (full accuracy, unlike the dense interpolant)
            for k, tk in enumerate(steps, start=1):
                run.rec_t.append(float(tk))
                run.rec_r.append(sol.y[:D, k].copy())
                run.rec_v.append(sol.y[D:2 * D, k].copy())
                run.rec_b.append(True)
        run.t = float(t_e)
        run.r = yend[:D].copy()
        run.v = yend[D:2 * D].copy()
        run.Phi = float(yend[2 * D])
        if which is None:
            run.sample(True)
            return "bound", math.nan
        if which is rupture:  # the bridge ends, potential continuous
            run.r = run.r * (rc / np.linalg.norm(run.r))
            run.sample(True)
            run.sample(False)
            run.check_energy()
            return "scattered", run.t
        run.contact()
        if len(run.contact_times) >= max_contacts:
            return "bound", math.nan


def _refine_event(rhs, event, D, t_a, y_a, t_e, rtol, atol, iters=4):
    """Accurate state on an event surface |r|^2 = c: Newton on the event time.

    Each iterate integrates the full-order DOP853 steps from the accepted state (t_a, y_a)
    to the trial time, so the returned state is as accurate as a regular step.
    """
    y_e = y_a
    for _ in range(iters):
        if t_e > t_a:
            sub = solve_ivp(rhs, (t_a, t_e), y_a, method="DOP853", rtol=rtol, atol=atol)
            y_e = sub.y[:, -1]
        else:
            y_e = y_a
        h = event(t_e, y_e)
        dh = 2.0 * float(y_e[:D] @ y_e[D:2 * D])
        if dh == 0.0:
            break
        dt = -h / dh
        t_e = max(t_e + dt, t_a)
        if abs(dt) <= 1e-15 * max(1.0, abs(t_e)):
            break
    if t_e > t_a:
        y_e = solve_ivp(rhs, (t_a, t_e), y_a, method="DOP853", rtol=rtol, atol=atol).y[:, -1]
    return t_e, y_e


# ---------------------------------------------------------------------------------------
# public API


def integrate_collision(model: BridgeModel | None, r0, v0, *, t_max: float = 1e6,
                        rtol: float = 1e-11, atol: float = 1e-12, max_contacts: int = 3,
                        record: bool = False) -> CollisionResult:
    """Integrate one collision cycle of a pair directly (no closed forms).

    Parameters
    ----------
    model : BridgeModel or None
        The bridge; ``None`` for dry hard spheres (one elastic reflection).
    r0 : array_like, shape (D,)
        Initial relative position r_1 - r_2 in sigma, |r0| >= 1 (no bridge yet), D >= 2.
    v0 : array_like, shape (D,)
        Initial relative velocity in v_loss (|v0| = w > 0).
    t_max : float
        Longest bridged phase in sigma / v_loss, counted from the first contact (the free
        flight before it is exact and not limited); a pair still bridged t_max after its
        first contact is reported as bound.
    rtol, atol : float
        Tolerances of the DOP853 bridge integration (continuous models only; the free
        flights and the square well are exact).
    max_contacts : int
        Stop (``bound``) at this core contact, >= 2.  A second contact already proves
        binding; the default 3 measures two arcs.
    record : bool
        Keep a sampled trajectory (``result.trajectory``).

    Returns
    -------
    CollisionResult

    Raises
    ------
    ParameterError
        For r0 inside the core, v0 = 0, shapes that do not match, non-finite input, or a
        grazing contact (b within 1e-12 of 1) of a wet pair, whose bridged motion is not
        defined (the pair would slide along the core).
    """
    r0 = np.array(r0, dtype=float).ravel()
    v0 = np.array(v0, dtype=float).ravel()
    check_finite("r0", r0)
    check_finite("v0", v0)
    if r0.size < 2 or r0.size != v0.size:
        raise ParameterError("r0, v0", (r0.size, v0.size), "two vectors of one length D >= 2")
    if float(r0 @ r0) < 1.0 - 1e-12:
        raise ParameterError("r0", r0.tolist(), "|r0| >= 1 (the pair starts out of contact)")
    if not float(v0 @ v0) > 0.0:
        raise ParameterError("v0", v0.tolist(), "a non-zero relative velocity")
    check_range("t_max", t_max, 0.0, lo_open=True)
    check_range("rtol", rtol, 0.0, 1e-3, lo_open=True)
    check_range("atol", atol, 0.0, 1e-3, lo_open=True)
    if isinstance(max_contacts, bool) or int(max_contacts) != max_contacts or max_contacts < 2:
        raise ParameterError("max_contacts", max_contacts, "an integer >= 2")
    if model is not None and not isinstance(model, BridgeModel):
        raise ParameterError("model", model, "a BridgeModel or None (dry)")

    run = _Run(model, r0, v0, record)
    run.sample(False)
    t_hit = _time_to_unit_sphere(r0, v0)
    if not math.isfinite(t_hit):
        return run.result("missed", math.inf, math.nan)
    if model is not None and run.b > 1.0 - 1e-12:
        raise ParameterError("b", run.b, "b < 1 - 1e-12 for a wet pair (no grazing contact)")
    run.fly(t_hit, False)
    run.contact()
    t_contact = run.t
    t_end = t_contact + t_max
    if model is None:
        run.sample(False)
        return run.result("scattered", t_contact, t_contact)
    if model.zero_range or model.kind == "squarewell":
        outcome, t_rup = _square_well(run, model.r_crit, t_end, max_contacts, model.zero_range)
    else:
        outcome, t_rup = _continuous(run, model.r_crit, t_end, max_contacts, rtol, atol)
    return run.result(outcome, t_contact, t_rup)


def impact_state(b: float, w: float, x_i: float, D: int = 2):
    """Initial (r0, v0) of the paper's frame: r0 = -(x_i + sqrt(1-b^2)) e_x + b e_y, v0 = w e_x.

    Parameters
    ----------
    b : float
        Impact parameter in sigma, 0 <= b <= 1.
    w : float
        Relative speed in v_loss, w > 0.
    x_i : float
        Free-flight distance to the contact point in sigma, x_i >= 0.
    D : int
        Dimension, D >= 2.
    """
    from wetgas.errors import check_dimension

    D = check_dimension(D)
    check_range("b", b, 0.0, 1.0)
    check_range("w", w, 0.0, lo_open=True)
    check_range("x_i", x_i, 0.0)
    r0 = np.zeros(D)
    v0 = np.zeros(D)
    r0[0] = -(x_i + math.sqrt(1.0 - b * b))
    r0[1] = b
    v0[0] = w
    return r0, v0


def integrate_impact(model: BridgeModel | None, b: float, w: float, x_i: float, D: int = 2,
                     **kwargs) -> CollisionResult:
    """:func:`integrate_collision` from the paper's frame (see :func:`impact_state`).

    ``b`` must be < 1 for a wet pair.  Keyword arguments go to :func:`integrate_collision`.
    """
    if model is not None:
        check_range("b", b, 0.0, 1.0, hi_open=True)
    r0, v0 = impact_state(b, w, x_i, D)
    return integrate_collision(model, r0, v0, **kwargs)
