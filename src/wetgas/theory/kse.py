"""The Kolmogorov-Sinai entropy of the dilute wet gas: coefficients A_D and B_D.

h_KS / (N nu) = -A_D ln(n sigma^D) + B_D + O(n sigma^D)     (the paper's Eq. Expansion)

Notation: eps = E_loss / T, gamma = r_crit / sigma, reduced relative speed
u = v sqrt(m / 4T) (u^2 = E_rel / T) and w = v / v_loss, so w^2 = u^2 / eps.

Leading coefficient (Eq. GeneralResult)
---------------------------------------
A_D = (D-1)/2 + P_bound / 2, with

    P_bound = <1>_{v < v_crit(b)} = int_0^1 db (D-1) b^(D-2) P(U < sqrt(eps) w_crit(b)).

For Maxwell velocities the inner probability is a regularised lower incomplete gamma
function, P(D/2, eps w_crit^2) ('paper' measure) or P((D+1)/2, eps w_crit^2) ('flux').
w_crit(b) comes from :func:`wetgas.models.critical.v_crit` (closed form for the Minimal
model and the square well, numerical maximisation for the others).  In D = 2 ('paper')
this is the paper's A_2 = 1 - (1/2) int_0^1 exp(-eps f(x)) dx, f = w_crit^2.

The b integral uses composite Gauss-Legendre on geometrically graded panels towards
b = 1 (panel k covers [1 - 2^-k, 1 - 2^-(k+1)]): for gamma -> 1, w_crit diverges at b = 1
and the integrand has a boundary layer of width ~eps there; the grading resolves it on
every scale, giving A_D to ~1e-12 (tested against ``scipy.integrate.quad``).

Constant part (Eq. BCoeffForm, with the lead's c_eps)
-----------------------------------------------------
B_D = (1/2) [ -C_D + (D-1) <ln x_i/l> - C~_D P_bound + <ln(v_i/V_i)>_bound
              + <ln(sigma |dtheta/db|)>_scatt
              + (D-2) ( c_eps <ln eps_v>_scatt + <ln |sin theta|> ) ],

C_D  = (D-1)/2 ln 2 + (D-1)^2/2 ln pi - (D-2)/(D-1) - (D-1) ln Gamma((D+1)/2),
C~_D = (D-1) ln(5/4) + ln(3)/2 + (D-1)/2 ln pi - ln Gamma((D+1)/2).

C_D collects (D-1) ln(l/sigma) - (D-2) <ln b/sigma> = -(D-1) ln(n sigma^D) - C_D; the
paper's Eq. (LT1) writes "-ln n sigma^D - C_D", which misses the factor (D-1) on the log
for D != 2 (its A_D, Eq. GeneralResult, has it right).  C~_D is ln(l'/sigma) + ln(n sigma^D)
with the paper's l' = (4/5)^(D-1) sqrt(2/3) l.

eps_v = sqrt(1 - v_loss^2 / v^2) is the *velocity* ratio of Eq. (ResKoeff).  The exact
transverse factor of det M' is eps_v^(D-2), i.e. (D-2) * 1 * <ln eps_v>: ``c_eps = 1``
(default).  The paper's c_eps = 1/2 is right if its eps is read as the energy ratio
E_f/E_i = eps_v^2 (its verbal definition); with the formula of Eq. (ResKoeff) it counts
the factor half.  ``c_eps`` is selectable.

The bound time t3 (``bound_time``)
----------------------------------
For a bound pair the paper takes dtheta_bound/db = v t3 / sigma^2 (Eq. ThBoundApprox) with
t3 exponential, rate k (Eq. t3dist), so <ln sigma|dtheta_bound/db|> = <ln(v t3 / sigma)>.

* ``'paper'``: k = V/l' and t3 replaced by its mean 1/k before the logarithm (Eq. 611):
  the bound term -(ln n sigma^D + C~_D) P_bound + <ln v/V>_bound of Eq. (LT2).
* ``'log-mean'``: the same rate, but <ln t3 | k> = -ln k - gamma_E exactly (the logarithm
  is not linear in t3): C~_D -> C~_D + gamma_E, i.e. B_D -> B_D - gamma_E P_bound / 2.
* ``'kinetic'``: the rate of a third particle (mass m, Maxwell at T) hitting the pair,
  k(V) = n S' g(|V|), g = <|V - v3|>_{v3} (finite at V = 0, where V/l' vanishes), S' the
  orientation-averaged dimer cross-section.  Then <ln t3> = -ln n - ln S' - ln g(V) - gamma_E
  and, V being independent of (v, b) under both measures (V ~ N(0, T/2m)),

      <ln(v t3/sigma)>_bound = -(ln n sigma^D + C~_kin) P_bound + <ln v/V>_bound,
      C~_kin = ln(S'/sigma^(D-1)) + <ln g(|V|)>_V + gamma_E - <ln |V|>_V

  (velocities in sqrt(T/m)).  The ln(n sigma^D) part, hence A_D, is unchanged;
  B_D -> B_D + (C~_D - C~_kin) P_bound / 2 (D = 2: -0.3929 P_bound, D = 3: -0.3098 P_bound).
  For velocity samples the average uses each sampled pair's own V:
  <ln(v/g(V))>_bound - (ln S' + gamma_E) P_bound.

Conventions (``convention``)
----------------------------
Four choices name the theory; ``convention`` sets them all at once, and an explicit
keyword overrides its one choice (docs/paper-notes.md gives the reasons):

============  =======================================  ====================================
choice        ``'best'`` (default: our best estimate)  ``'paper'`` (the published B_D)
============  =======================================  ====================================
measure       ``'flux'``: collisions are flux          ``'paper'``: Maxwell pairs
              weighted (confirmed by the engine)
bound_time    ``'kinetic'``: exact <ln t3> with the    ``'paper'``: t3 -> l'/V inside the log
              kinetic rate of a third particle
dimer         ``'exact'``: S'/S_D = 1 + 1/pi (2-D),    ``'paper'``: (5/4)^(D-1)
              1.4838 (3-D)
c_eps         1 (derived, velocity ratio)              1/2 (the paper's D/2 - 1)
============  =======================================  ====================================

``'best'`` needs D = 2 or 3 for B_D (the dimer cross-section and the kinetic rate are
computed there); A_D depends on the measure alone.

For bound pairs the accumulated angle is uniform, <ln|sin theta|> = -ln 2 there; for
scattering pairs theta = theta_scatt(b, w) from :mod:`wetgas.models.orbits`.  Dry limit
(eps = 0): <ln sigma |theta_b|>_scatt = 1 exactly, and B_2 = -0.5279 (paper: -0.52(8)).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.special import digamma, erf, gammaln, i0e, i1e, roots_genlaguerre

from wetgas.errors import ParameterError, check_dimension, check_range
from wetgas.models import orbits as _orbit_mod
from wetgas.models.bridge import BridgeModel, model_from_name
from wetgas.theory.pair import check_measure, dimer_cross_section_ratio, free_distance_stats
from wetgas.theory.velocity import Maxwell, VelocityLaw, VelocitySamples, resolve_velocity

C_EPS_DERIVED = 1.0
C_EPS_PAPER = 0.5
#: Dimer cross-sections of a bound pair: the paper's (5/4)^(D-1) or the exact average.
DIMERS = ("exact", "paper")
#: The choices of each convention (see the module docstring).
CONVENTIONS = {
    "best": {"measure": "flux", "bound_time": "kinetic", "dimer": "exact",
             "c_eps": C_EPS_DERIVED},
    "paper": {"measure": "paper", "bound_time": "paper", "dimer": "paper",
              "c_eps": C_EPS_PAPER},
}
_ORBIT_NODES_DEFAULT = 48  # orbits' own default: ~1e-13 orbit integrals


# -- constants ---------------------------------------------------------------------------
def c_constant(dim: int) -> float:
    """C_D = (D-1)/2 ln 2 + (D-1)^2/2 ln pi - (D-2)/(D-1) - (D-1) ln Gamma((D+1)/2).

    -(D-1) ln(n sigma^D) - C_D = (D-1) ln(l / sigma) - (D-2) <ln b / sigma>.
    C_2 = (3/2) ln 2.
    """
    D = check_dimension(dim)
    return ((D - 1) / 2 * math.log(2) + (D - 1) ** 2 / 2 * math.log(math.pi)
            - (D - 2) / (D - 1) - (D - 1) * gammaln((D + 1) / 2))


def c_tilde_constant(dim: int) -> float:
    """C~_D = (D-1) ln(5/4) + ln(3)/2 + (D-1)/2 ln pi - ln Gamma((D+1)/2) = -ln(n l').

    l' = (4/5)^(D-1) sqrt(2/3) l is the paper's bound-pair mean free path.
    """
    D = check_dimension(dim)
    return ((D - 1) * math.log(1.25) + math.log(3) / 2 + (D - 1) / 2 * math.log(math.pi)
            - gammaln((D + 1) / 2))


BOUND_TIMES = ("paper", "log-mean", "kinetic")


def resolve_convention(convention: str = "best", *, measure=None, bound_time=None,
                       dimer=None, c_eps=None, velocity=None) -> dict:
    """The four choices that name the theory: the convention's, explicit ones on top.

    Parameters
    ----------
    convention : {'best', 'paper'}
        See :data:`CONVENTIONS` and the module docstring.
    measure, bound_time, dimer, c_eps : optional
        Explicit choices (``None``: the convention's).  Without an explicit ``measure``
        a :class:`~wetgas.theory.velocity.VelocityLaw` passed as ``velocity`` keeps its own.
    velocity : optional
        The velocity argument of the caller (only its measure is read).

    Returns
    -------
    dict
        ``{'convention', 'measure', 'bound_time', 'dimer', 'c_eps'}``, validated.
    """
    if convention not in CONVENTIONS:
        raise ParameterError("convention", convention, "one of " + ", ".join(CONVENTIONS))
    out = {"convention": convention, **CONVENTIONS[convention]}
    if measure is None and isinstance(velocity, VelocityLaw):
        measure = velocity.measure
    given = {"measure": measure, "bound_time": bound_time, "dimer": dimer, "c_eps": c_eps}
    out.update({k: v for k, v in given.items() if v is not None})
    check_measure(out["measure"])
    if out["bound_time"] not in BOUND_TIMES:
        raise ParameterError("bound_time", out["bound_time"], "one of " + ", ".join(BOUND_TIMES))
    if out["dimer"] not in DIMERS:
        raise ParameterError("dimer", out["dimer"], "one of " + ", ".join(DIMERS))
    check_range("c_eps", out["c_eps"], 0.0)
    out["c_eps"] = float(out["c_eps"])
    return out


@functools.lru_cache(maxsize=8)
def _exact_dimer_ratio(D: int) -> float:
    return float(dimer_cross_section_ratio(D))


def dimer_ratio(dim: int, dimer: str = "exact") -> float:
    """Cross-section of a touching dimer over a sphere's: exact or the paper's (5/4)^(D-1).

    Parameters
    ----------
    dim : int
        D >= 2; ``'exact'`` is computed for D = 2, 3 only
        (:func:`wetgas.theory.pair.dimer_cross_section_ratio`: 1 + 1/pi, 1.4838).
    dimer : {'exact', 'paper'}

    Returns
    -------
    float
    """
    D = check_dimension(dim)
    if dimer == "paper":
        return 1.25 ** (D - 1)
    if dimer != "exact":
        raise ParameterError("dimer", dimer, "one of " + ", ".join(DIMERS))
    if D not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3 for dimer='exact' (the exact dimer "
                             "cross-section is computed there); use dimer='paper' or "
                             "convention='paper'")
    return _exact_dimer_ratio(D)


def bound_constant(dim: int, bound_time: str = "paper", dimer: str = "paper") -> float:
    """The constant C that multiplies -P_bound in the bound term (Maxwell velocities).

    <ln sigma|dtheta_bound/db|>_bound = -(ln n sigma^D + C) P_bound + <ln v/V>_bound, with
    C = C~_D + ln(ratio / (5/4)^(D-1)) ('paper'), that + gamma_E ('log-mean'), or
    :func:`kinetic_bound_constant` ('kinetic'); ratio = :func:`dimer_ratio`.
    """
    D = check_dimension(dim)
    if bound_time == "kinetic":
        return kinetic_bound_constant(D, dimer)
    if bound_time not in BOUND_TIMES:
        raise ParameterError("bound_time", bound_time, "one of " + ", ".join(BOUND_TIMES))
    c = c_tilde_constant(D) + math.log(dimer_ratio(D, dimer) / 1.25 ** (D - 1))
    return c + float(np.euler_gamma) if bound_time == "log-mean" else c


# -- the bound time t3 (option bound_time of kse_coefficients) -----------------------------
def _check_kinetic_dim(dim) -> int:
    D = check_dimension(dim)
    if D not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3 (the dimer cross-section is known there)")
    return D


def mean_relative_speed(dim: int, cm_speed):
    """<|V - v3|> over a third particle v3 Maxwell distributed at T, for a given |V|.

    v3 ~ N(0, (T/m) I_D), so |V - v3| is a non-central chi variable; in units of sqrt(T/m),
    with s = |V|:

        D = 2:  g(s) = sqrt(pi/2) e^(-s^2/4) [(1 + s^2/2) I_0(s^2/4) + (s^2/2) I_1(s^2/4)],
        D = 3:  g(s) = sqrt(2/pi) e^(-s^2/2) + (s + 1/s) erf(s / sqrt 2),

    (I_0, I_1 modified Bessel functions); g(0) = <|v3|> and g(s) -> s for s -> inf.

    Parameters
    ----------
    dim : {2, 3}
    cm_speed : array_like
        |V| in sqrt(T/m), >= 0.

    Returns
    -------
    ndarray or float
        <|V - v3|> in sqrt(T/m).
    """
    D = _check_kinetic_dim(dim)
    check_range("cm_speed", cm_speed, 0.0)
    s = np.asarray(cm_speed, dtype=float)
    if D == 2:
        x = 0.25 * s * s
        out = math.sqrt(math.pi / 2) * ((1.0 + 2.0 * x) * i0e(x) + 2.0 * x * i1e(x))
    else:
        small = s < 1e-5  # series 2 sqrt(2/pi) (1 + s^2/6): (1/s) erf(s/sqrt2) is 0/0 at 0
        ss = np.where(small, 1.0, s)
        out = math.sqrt(2.0 / math.pi) * np.exp(-0.5 * ss * ss) + (ss + 1.0 / ss) * erf(
            ss / math.sqrt(2.0))
        out = np.where(small, 2.0 * math.sqrt(2.0 / math.pi) * (1.0 + s * s / 6.0), out)
    return out if out.ndim else float(out)


def dimer_cross_section(dim: int, dimer: str = "exact") -> float:
    """S' = orientation-averaged cross-section of a touching dimer (sigma^(D-1)).

    :func:`dimer_ratio` (exact: :func:`wetgas.theory.pair.dimer_cross_section_ratio`;
    or the paper's (5/4)^(D-1)) times the sphere's
    S_D = pi^((D-1)/2) sigma^(D-1) / Gamma((D+1)/2) (D = 2: 2 sigma; D = 3: pi sigma^2).
    """
    D = _check_kinetic_dim(dim)
    return dimer_ratio(D, dimer) * math.pi ** ((D - 1) / 2) / math.exp(gammaln((D + 1) / 2))


def bound_pair_collision_rate(dim: int, density, cm_speed):
    """Kinetic rate k(V) = n S' <|V - v3|> of a third particle hitting a bound pair.

    Parameters
    ----------
    dim : {2, 3}
    density : array_like
        Number density n in sigma^-D, > 0.
    cm_speed : array_like
        |V| of the pair's centre of mass in sqrt(T/m), >= 0.

    Returns
    -------
    ndarray or float
        k in units of sqrt(T/m) / sigma; finite at V = 0 (the paper's V / l' vanishes).
    """
    D = _check_kinetic_dim(dim)
    check_range("density", density, 0.0, lo_open=True)
    out = np.asarray(density, dtype=float) * dimer_cross_section(D) * np.asarray(
        mean_relative_speed(D, cm_speed))
    return out if out.ndim else float(out)


@functools.lru_cache(maxsize=8)
def _mean_log_g(D: int, n: int = 64) -> float:
    """<ln g(|V|)> for V ~ N(0, T/2m): y = |V|^2 m/T is Gamma(D/2); Gauss-Laguerre in y."""
    y, wy = roots_genlaguerre(n, D / 2 - 1)
    return float(np.sum(wy * np.log(mean_relative_speed(D, np.sqrt(y))))
                 / math.exp(gammaln(D / 2)))


def kinetic_bound_constant(dim: int, dimer: str = "exact") -> float:
    """C~_kin = ln(S'/sigma^(D-1)) + <ln <|V - v3|>>_V + gamma_E - <ln |V|>_V (Maxwell V).

    With the kinetic rate and the exact <ln t3>, the bound term of Eq. (LT2) becomes
    -(ln n sigma^D + C~_kin) P_bound + <ln v_i/V_i>_bound: C~_kin replaces the paper's
    C~_D (velocities in sqrt(T/m), V ~ N(0, T/2m) independent of v under both measures).
    D = 2: 2.25145; D = 3: 2.75985 with the exact S' (``dimer='exact'``; the paper's
    C~_D: 1.46560, 2.14032).
    """
    D = _check_kinetic_dim(dim)
    return (math.log(dimer_cross_section(D, dimer)) + _mean_log_g(D) + float(np.euler_gamma)
            - 0.5 * float(digamma(D / 2)))


# -- quadrature rules in b ----------------------------------------------------------------
@functools.lru_cache(maxsize=32)
def _b_rule_graded(D: int, n_first: int = 24, n_panel: int = 10, n_panels: int = 48):
    """Nodes b and weights (D-1) b^(D-2) db, panels graded geometrically towards b = 1."""
    edges = np.concatenate([[0.0], 1.0 - 0.5 ** np.arange(1, n_panels + 2)])
    xs, ws = [], []
    for k, (lo, hi) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        x, w = leggauss(n_first if k == 0 else n_panel)
        xs.append((x + 1) * (hi - lo) / 2 + lo)
        ws.append(w * (hi - lo) / 2)
    b, w = np.concatenate(xs), np.concatenate(ws)
    w = w * (D - 1) * b ** (D - 2)
    b.setflags(write=False)
    w.setflags(write=False)
    return b, w


@functools.lru_cache(maxsize=32)
def _b_rule_coarse(D: int, n_per_panel: int = 4, n_panels: int = 6, n_zero: int = 2):
    """Coarser rule for B_D: panels graded by 4 towards b = 0 (ln|sin theta| ~ ln b there)
    and towards b = 1 (ln|theta_b| ~ -ln(1 - b^2)/2): [.., 1/16, 1/4, 3/4, 15/16, .., 1]."""
    left = 0.25 ** np.arange(n_zero, 0, -1)
    right = 1.0 - 0.25 ** np.arange(1, n_panels)
    edges = np.concatenate([[0.0], left, right, [1.0]])
    x, w0 = leggauss(n_per_panel)
    lo, hi = edges[:-1, None], edges[1:, None]
    b = ((x + 1) * (hi - lo) / 2 + lo).ravel()
    w = (w0 * (hi - lo) / 2).ravel() * (D - 1) * b ** (D - 2)
    b.setflags(write=False)
    w.setflags(write=False)
    return b, w


@dataclass(frozen=True)
class BQuadrature:
    """Quadrature of the B_D averages (the cost is the number of orbit evaluations).

    Attributes
    ----------
    b_nodes, b_panels : int
        Gauss-Legendre nodes per panel and panels of the b rule ([0, 3/4], then graded by
        factors of 4 towards b = 1).
    tau_nodes : int
        Nodes per panel of the tau = (w_crit / w)^2 rule.
    tau_log_width : float
        Width in ln(tau) of the panels on [tau_min, 1/2].
    tau_graded : int
        Panels graded by halves towards tau = 1 (the critical line).
    b_zero : int
        Panels graded by 4 towards b = 0.
    tau_floor : float
        Smallest tau tabulated.  The dry values F(b, 0) are subtracted before the tau
        quadrature (F - F_dry = O(tau)), so the rest below the floor is O(tau_floor).
    orbit_nodes : int
        Gauss-Legendre nodes per mapped half interval of the orbit integrals
        (:func:`wetgas.models.orbits.scattering_quantities`; 48 gives ~1e-13 orbits).
    """

    b_nodes: int = 4
    b_panels: int = 4
    b_zero: int = 1
    tau_nodes: int = 3
    tau_log_width: float = 3.0
    tau_graded: int = 4
    tau_floor: float = 1e-5
    orbit_nodes: int = _ORBIT_NODES_DEFAULT


FAST = BQuadrature(orbit_nodes=16)
MEDIUM = BQuadrature(b_nodes=4, b_panels=5, b_zero=2, tau_nodes=3, tau_log_width=3.0,
                     tau_graded=5, orbit_nodes=16)
ACCURATE = BQuadrature(b_nodes=8, b_panels=18, b_zero=6, tau_nodes=8, tau_log_width=1.0,
                       tau_graded=14, tau_floor=1e-12)
#: The named rules (``wetgas theory kse --accuracy``).
QUADRATURES = {"fast": FAST, "medium": MEDIUM, "accurate": ACCURATE}


def refined(q: BQuadrature) -> BQuadrature:
    """A finer rule than ``q`` in every direction (twice the nodes per panel, more and
    narrower panels, a lower tau floor); |B(q) - B(refined(q))| estimates q's error.

    The estimate is an estimate: where ln|sin theta| has interior zeros (D = 3, r_crit
    near sigma) the rules converge slowly and it can be low by a factor ~2.
    """
    if not isinstance(q, BQuadrature):
        raise ParameterError("quadrature", q, "a BQuadrature (e.g. kse.FAST)")
    return BQuadrature(b_nodes=2 * q.b_nodes, b_panels=q.b_panels + 4, b_zero=q.b_zero + 2,
                       tau_nodes=2 * q.tau_nodes, tau_log_width=q.tau_log_width / 2,
                       tau_graded=q.tau_graded + 6, tau_floor=q.tau_floor * 1e-2,
                       orbit_nodes=max(q.orbit_nodes, _ORBIT_NODES_DEFAULT))


# -- input handling -----------------------------------------------------------------------
def _model_builder(model, r_crit):
    """Return a function r_crit -> BridgeModel, validating the model argument."""
    if isinstance(model, BridgeModel):
        rc = np.asarray(r_crit, dtype=float)
        if not np.all(rc == model.r_crit):
            raise ParameterError("r_crit", r_crit, f"equal to model.r_crit = {model.r_crit}")
        return lambda _rc: model
    if not isinstance(model, str):
        raise ParameterError("model", model, "a model name or a BridgeModel")
    model_from_name(model, 1.5)  # validates the name
    return lambda rc: model_from_name(model, float(rc))


def _w_crit(model: BridgeModel, b):
    """w_crit(b) (v_crit / v_loss): closed form, or critical's maximisation in a kernel."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _orbit_mod._w_crit(model, b)


def _u_crit(eps, wc):
    """u_c = sqrt(eps) w_crit, shape eps.shape + wc.shape; 0 in the dry limit eps = 0."""
    se = np.sqrt(eps)[..., None]
    with np.errstate(invalid="ignore"):
        uc = se * wc
    return np.where(se == 0.0, 0.0, uc)


def _validate(dim, eps, r_crit, measure):
    D = check_dimension(dim)
    check_measure(measure)
    check_range("eps", eps, 0.0)
    check_range("r_crit", r_crit, 1.0)
    return D


# -- leading coefficient --------------------------------------------------------------------
def bound_probability(dim: int, eps, r_crit, model="minimal", measure: str | None = None,
                      velocity=None, *, convention: str = "best"):
    """P_bound = <1>_{v < v_crit(b)}, vectorised over (broadcast) eps and r_crit.

    Parameters
    ----------
    dim : int
        Dimension D >= 2.
    eps : array_like
        E_loss / T >= 0.
    r_crit : array_like
        Rupture distance in sigma, >= 1.
    model : str or BridgeModel
        'minimal', 'extended', 'squarewell', or a BridgeModel (then r_crit must match).
    measure : {'paper', 'flux'}, optional
        Pair measure (see :mod:`wetgas.theory.pair`); default the convention's ('flux'
        for 'best'), or the measure of a VelocityLaw given as ``velocity``.
    velocity : None, VelocityLaw or (N, D) array
        Velocity distribution (default Maxwell), see :mod:`wetgas.theory.velocity`.
    convention : {'best', 'paper'}
        Supplies the measure when none is given (module docstring).

    Returns
    -------
    P_bound : ndarray or float
        Probability that a colliding pair binds (dimensionless).
    """
    measure = resolve_convention(convention, measure=measure, velocity=velocity)["measure"]
    D = _validate(dim, eps, r_crit, measure)
    law = resolve_velocity(velocity, D, measure)
    build = _model_builder(model, r_crit)
    e, rc = np.broadcast_arrays(np.asarray(eps, dtype=float), np.asarray(r_crit, dtype=float))
    out = np.empty(e.shape)
    b, wb = _b_rule_graded(D)
    for r in np.unique(rc):
        sel = rc == r
        wc = _w_crit(build(r), b)
        out[sel] = _p_bound_kernel(law, e[sel], wc, wb)
    return out if out.ndim else float(out)


def _p_bound_kernel(law: VelocityLaw, eps, wc, wb):
    return np.sum(law.cdf(_u_crit(eps, wc)) * wb, axis=-1)


def leading_coefficient(dim: int, eps, r_crit, model="minimal", measure: str | None = None,
                        velocity=None, *, convention: str = "best"):
    """A_D = (D-1)/2 + P_bound/2 (Eq. GeneralResult), vectorised over eps and r_crit.

    Same parameters as :func:`bound_probability` (default: the flux measure); accuracy
    ~1e-12 absolute for the Minimal model and the square well with Maxwell velocities.

    Returns
    -------
    A : ndarray or float
        Coefficient of -ln(n sigma^D) in h_KS / (N nu).
    """
    D = check_dimension(dim)
    return (D - 1) / 2 + 0.5 * bound_probability(D, eps, r_crit, model, measure, velocity,
                                                 convention=convention)


def a2_closed_form(eps, r_crit, model="minimal"):
    """The paper's D = 2 form A_2 = 1 - (1/2) int_0^1 exp(-eps w_crit(x)^2) dx ('paper').

    Evaluated here with the same graded Gauss-Legendre rule as the general-D code; the
    tests check it against ``scipy.integrate.quad``.
    """
    check_range("eps", eps, 0.0)
    check_range("r_crit", r_crit, 1.0)
    build = _model_builder(model, r_crit)
    e, rc = np.broadcast_arrays(np.asarray(eps, dtype=float), np.asarray(r_crit, dtype=float))
    b, wb = _b_rule_graded(2)
    out = np.empty(e.shape)
    for r in np.unique(rc):
        sel = rc == r
        f = _w_crit(build(r), b) ** 2
        with np.errstate(invalid="ignore"):
            out[sel] = 1.0 - 0.5 * np.sum(np.exp(-e[sel][..., None] * f) * wb, axis=-1)
    return out if out.ndim else float(out)


# -- constant part --------------------------------------------------------------------------
@dataclass(frozen=True)
class KSECoefficients:
    """Result of :func:`kse_coefficients` (arrays broadcast over eps and r_crit).

    Attributes
    ----------
    dim, measure, model, c_eps
        The inputs that name the theory (with ``bound_time`` and ``dimer``; see
        :attr:`choices`).
    A : ndarray
        Leading coefficient A_D.
    B : ndarray or None
        Constant part B_D (None if ``include_b`` was False).
    P_bound : ndarray
        <1>_{v < v_crit}.
    C_D, C_tilde_D : float
        C_D and the paper's C~_D = -ln(n l') (whatever the choices).
    bound_time : str
        Treatment of the bound time t3 ('paper', 'log-mean' or 'kinetic').
    dimer : str
        Dimer cross-section of a bound pair ('exact' or 'paper').
    convention : str
        The convention the choices started from ('best' or 'paper').
    terms : dict of ndarray
        The pieces of B_D: ``log_x`` = <ln x_i/l>, ``log_v_over_V_bound``,
        ``log_dtheta_db_bound`` (<ln sigma|dtheta_bound/db|>_bound + P_bound ln n sigma^D,
        the bound term as ``bound_time`` evaluates it),
        ``log_dtheta_db_scatt``, ``log_eps_scatt`` (<ln eps_v>, eps_v the velocity ratio),
        ``log_sin_scatt`` and ``log_sin`` (all pairs, bound ones contributing -ln 2).
    """

    dim: int
    measure: str
    model: str
    c_eps: float
    A: np.ndarray
    B: np.ndarray | None
    P_bound: np.ndarray
    C_D: float
    C_tilde_D: float
    terms: dict
    bound_time: str = "paper"
    dimer: str = "paper"
    convention: str = "paper"

    @property
    def choices(self) -> dict:
        """Every choice that names the theory: convention, measure, bound_time, dimer,
        c_eps."""
        return {"convention": self.convention, "measure": self.measure,
                "bound_time": self.bound_time, "dimer": self.dimer, "c_eps": self.c_eps}


def _orbits():
    return _orbit_mod


def _observables(orbits, model, b, w, nodes=_ORBIT_NODES_DEFAULT):
    """[ln|sigma theta_b|, ln|sin theta|, ln eps_v] at scattering (b, w), stacked first.

    theta and theta_b come from one orbit pass (:func:`orbits.scattering_quantities`).
    A node exactly on a zero of sin(theta) (log singularity) carries zero weight.
    """
    sq = orbits.scattering_quantities(model, b, w, nodes=nodes)
    th, db = sq.theta, sq.dtheta_db
    with np.errstate(divide="ignore", invalid="ignore"):
        vals = np.stack([np.log(np.abs(db)), np.log(np.abs(np.sin(th))),
                         np.where(np.isinf(w), 0.0, 0.5 * np.log1p(-1.0 / (w * w)))])
    return np.where(np.isfinite(vals), vals, 0.0)


def _scatt_direct(orbits, model, b, eps):
    """func(u) for VelocityLaw.expect_above: the observables at w = u / sqrt(eps)."""
    se = np.sqrt(eps)

    def func(u):
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(se[:, None, None] > 0, u / se[:, None, None], np.inf)
        bb = np.broadcast_to(b[None, :, None], w.shape).ravel()
        ww = w.ravel()
        ok = ww > _w_crit(model, bb)
        vals = np.zeros((3, ww.size))
        if np.any(ok):
            vals[:, ok] = _observables(orbits, model, bb[ok], ww[ok])
        return vals.reshape((3,) + w.shape)

    return func


@functools.lru_cache(maxsize=8)
def _tau_rule(log_tau_min: float, n_node: int, log_width: float, n_graded: int):
    """Nodes/weights in tau = (w_crit / w)^2 on [exp(log_tau_min), 1].

    Log-spaced Gauss-Legendre panels on [tau_min, 1/2] (the weight is a smooth bump in
    ln tau), then panels graded geometrically towards tau = 1, where ln|theta_b| has its
    integrable -ln(1 - tau)/2 singularity on the critical line.
    """
    x, w = leggauss(n_node)
    hi = math.log(0.5)
    npan = max(1, math.ceil((hi - log_tau_min) / log_width))
    edges = np.linspace(log_tau_min, hi, npan + 1)
    lo_, hi_ = edges[:-1, None], edges[1:, None]
    s = ((x + 1) * (hi_ - lo_) / 2 + lo_).ravel()
    ws = (w * (hi_ - lo_) / 2).ravel()
    taus, wts = [np.exp(s)], [ws * np.exp(s)]
    g = 1.0 - 0.5 ** np.arange(1, n_graded + 2)
    g[-1] = 1.0
    lo_, hi_ = g[:-1, None], g[1:, None]
    taus.append(((x + 1) * (hi_ - lo_) / 2 + lo_).ravel())
    wts.append((w * (hi_ - lo_) / 2).ravel())
    tau, wt = np.concatenate(taus), np.concatenate(wts)
    tau.setflags(write=False)
    wt.setflags(write=False)
    return tau, wt


def _scatt_tabulated(orbits, model, law, b, wc, uc, eps, q: BQuadrature):
    """E[obs; scattering] for each (eps, b): one orbit table per model, reused for all eps.

    With tau = (w_crit(b) / w)^2 = (u_c / u)^2 the scattering region is tau in (0, 1) and
    the observables F(b, tau) do not depend on eps; the eps dependence sits in the weight
    pdf(u_c / sqrt(tau)) u_c / (2 tau^(3/2)).  Below tau_min = (u_c / u_max)^2 the weight
    vanishes; eps = 0 (all pairs scatter, w = inf) uses the dry observables.
    """
    ne, nb = uc.shape
    out = np.zeros((3, ne, nb))
    dry = eps == 0.0
    f_dry = _observables(orbits, model, b, np.full_like(b, np.inf))
    out[:, dry, :] = f_dry[:, None, :]
    wet = ~dry
    if not np.any(wet):
        return out
    ucw = uc[wet]
    active = np.any(ucw < law.u_max, axis=0) & np.isfinite(wc)
    if not np.any(active):
        return out
    umin = np.min(ucw[:, active])
    log_tau_min = 2.0 * math.log(max(umin, 1e-300) / law.u_max)
    log_tau_min = math.floor(min(max(log_tau_min, math.log(q.tau_floor)), math.log(0.25)))
    tau, wt = _tau_rule(float(log_tau_min), q.tau_nodes, q.tau_log_width, q.tau_graded)
    ba = b[active]
    bb = np.repeat(ba, tau.size)
    ww = (wc[active][:, None] / np.sqrt(tau)[None, :]).ravel()
    F = _observables(orbits, model, bb, ww, q.orbit_nodes).reshape(3, ba.size, tau.size)
    # subtract the dry values at the same orbit resolution (their errors cancel at small
    # tau); the accurate dry values are added back with the scattering probability below
    if q.orbit_nodes == _ORBIT_NODES_DEFAULT:
        f_dry_q = f_dry[:, active]
    else:
        f_dry_q = _observables(orbits, model, ba, np.full_like(ba, np.inf), q.orbit_nodes)
    F = F - f_dry_q[:, :, None]
    u = ucw[:, active][..., None] / np.sqrt(tau)  # (ne_wet, nb_act, ntau)
    K = wt * law.pdf(u) * ucw[:, active][..., None] / (2.0 * tau ** 1.5)
    p_scatt = 1.0 - law.cdf(ucw[:, active])
    sub = np.einsum("ebt,kbt->keb", K, F) + f_dry[:, None, active] * p_scatt[None]
    tmp = out[:, wet, :]
    tmp[:, :, active] = sub
    out[:, wet, :] = tmp
    return out


def _samples_log_v_over_g(law: VelocitySamples, uc):
    """E[ln(v_i / <|V_i - v3|>); U < u_c] over the sampled pairs (v_i = 2u), each u_c."""
    vals = np.log(2.0 * np.maximum(law.u, 1e-300)) - np.log(mean_relative_speed(law.dim,
                                                                                law.V))
    order = np.argsort(law.u)
    cum = np.concatenate([[0.0], np.cumsum((law.weights * vals)[order])])
    return cum[np.searchsorted(law.u[order], uc, side="left")]


def _bound_term(D, law, bound_time, dimer, pb, log_v_over_V, log_v_over_g):
    """<ln sigma|dtheta_bound/db|>_bound + P_bound ln(n sigma^D) for each bound_time."""
    if bound_time == "kinetic" and isinstance(law, VelocitySamples):
        return -(math.log(dimer_cross_section(D, dimer)) + np.euler_gamma) * pb + log_v_over_g
    return -bound_constant(D, bound_time, dimer) * pb + log_v_over_V


def kse_coefficients(dim: int, eps, r_crit, model="minimal", measure: str | None = None,
                     velocity=None, *, c_eps: float | None = None, include_b: bool = True,
                     quadrature: BQuadrature = FAST, bound_time: str | None = None,
                     dimer: str | None = None, convention: str = "best") -> KSECoefficients:
    """A_D, B_D, P_bound, C_D, C~_D of h_KS/(N nu) = -A_D ln(n sigma^D) + B_D.

    By default the best estimate (``convention='best'``: flux measure, kinetic bound
    time, exact dimer cross-section, c_eps = 1); ``convention='paper'`` gives the paper's
    published choices, and each explicit keyword overrides its one choice.  The result's
    :attr:`~KSECoefficients.choices` names them all.

    Parameters
    ----------
    dim : int
        Dimension D >= 2 (B_D uses the planar scattering orbit, valid in every D).
    eps : array_like
        E_loss / T >= 0 (0: dry hard spheres).
    r_crit : array_like
        Rupture distance in sigma, >= 1 (broadcast with eps).
    model : str or BridgeModel
        'minimal', 'extended', 'squarewell' or a BridgeModel with matching r_crit.
    measure : {'paper', 'flux'}, optional
        Pair measure: the paper's Maxwell pair ensemble or the collision-flux weighting
        (default: the convention's, or the measure of a VelocityLaw ``velocity``).
    velocity : None, VelocityLaw or (N, D) array
        Velocity distribution (default Maxwell).
    c_eps : float, optional
        Coefficient of (D-2) <ln eps_v>_scatt, eps_v the velocity ratio of Eq. (ResKoeff):
        1 (derived; 'best') or 0.5 (the paper's formula read literally; 'paper').
    include_b : bool
        Compute B_D (needs :mod:`wetgas.models.orbits`); A_D alone is much faster.
    quadrature : BQuadrature
        Resolution of the B_D averages: ``FAST`` (default; a 100 x 100 grid in < 1 s),
        ``MEDIUM`` (~1.3x the orbit evaluations) or ``ACCURATE`` (~15x, 48 orbit nodes).
    bound_time : {'paper', 'log-mean', 'kinetic'}, optional
        Treatment of the random bound time t3 in <ln sigma|dtheta_bound/db|>_bound, with
        dtheta_bound/db = v t3 / sigma^2 (Eq. ThBoundApprox).  ``'paper'`` (the
        published B_D): t3 replaced by its mean l'/V (Eqs. t3dist, 611, LT2).
        ``'log-mean'``: t3 exponential with the paper's rate V/l', averaged exactly,
        <ln t3> = ln(l'/V) - gamma_E: B_D shifts by -gamma_E P_bound / 2.  ``'kinetic'``:
        t3 exponential with the kinetic rate k(V) = n S' <|V - v3|>
        (:func:`bound_pair_collision_rate`), exact <ln t3>; C~_D becomes
        :func:`kinetic_bound_constant` (Maxwell).  D = 2, 3 and Maxwell velocities or
        samples only ('best').  A_D is the same for all three.
    dimer : {'exact', 'paper'}, optional
        Cross-section of a bound pair, in l' ('paper', 'log-mean') or in S' ('kinetic'):
        the exact orientation average ('best') or the paper's (5/4)^(D-1) sigma^(D-1)
        times the sphere's (:func:`dimer_ratio`).
    convention : {'best', 'paper'}
        Where the choices left as ``None`` come from (:data:`CONVENTIONS`).

    Returns
    -------
    KSECoefficients
        A to ~1e-12.  B, measured against ``ACCURATE`` on D = 2, 3, eps in {0, .01, .1, 1},
        r_crit in {1, 1.1, 2} (Minimal, Extended, square well): ``FAST`` median error
        1.3e-4 to 1.6e-4, worst 1.2e-3; ``MEDIUM`` median 7e-5, worst 1.8e-3 (square
        well; the worst cases: D = 3, r_crit = 1.1, where ln|sin theta| has interior
        zeros).  ``ACCURATE`` gives the exact dry values to 3e-10; wet, against a finer
        rule (same grid, flux measure), within 1.2e-7 in 2-D and 8.5e-4 in 3-D (Extended
        and square well at r_crit = 2; the rules converge slowly there).  ``wetgas theory
        kse`` reports |B(q) - B(refined(q))| as its error estimate.
    """
    ch = resolve_convention(convention, measure=measure, bound_time=bound_time, dimer=dimer,
                            c_eps=c_eps, velocity=velocity)
    measure, bound_time, dimer, c_eps = (ch["measure"], ch["bound_time"], ch["dimer"],
                                         ch["c_eps"])
    D = _validate(dim, eps, r_crit, measure)
    law = resolve_velocity(velocity, D, measure)
    kinetic = include_b and bound_time == "kinetic"
    if include_b:
        dimer_ratio(D, dimer)  # validates D for the exact cross-section
    if kinetic:
        _check_kinetic_dim(D)
        if not isinstance(law, Maxwell | VelocitySamples):
            raise ParameterError("velocity", type(law).__name__, "Maxwell (None) or "
                                 "VelocitySamples with bound_time='kinetic' (the 'best' "
                                 "convention's; pass bound_time='log-mean' for other laws)")
    build = _model_builder(model, r_crit)
    e, rc = np.broadcast_arrays(np.asarray(eps, dtype=float), np.asarray(r_crit, dtype=float))
    shape = e.shape
    e, rc = e.ravel(), rc.ravel()
    pb = np.empty(e.shape)
    bg, wg = _b_rule_graded(D)
    names = ("log_v_over_V_bound", "log_dtheta_db_scatt", "log_sin_scatt", "log_eps_scatt")
    terms = {k: np.empty(e.shape) for k in names}
    orbits = _orbits() if include_b else None
    log_vg = np.empty(e.shape)  # E[ln(v_i / <|V_i - v3|>); bound] (kinetic, samples)
    if not isinstance(quadrature, BQuadrature):
        raise ParameterError("quadrature", quadrature, "a BQuadrature (e.g. kse.FAST)")
    bc, wbc = _b_rule_coarse(D, quadrature.b_nodes, quadrature.b_panels, quadrature.b_zero)
    for r in np.unique(rc):
        sel = rc == r
        m = build(r)
        pb[sel] = _p_bound_kernel(law, e[sel], _w_crit(m, bg), wg)
        if not include_b:
            continue
        wc = _w_crit(m, bc)
        uc = _u_crit(e[sel], wc)
        terms["log_v_over_V_bound"][sel] = np.sum(law.expect_below_log_ratio(uc) * wbc, axis=-1)
        if kinetic and isinstance(law, VelocitySamples):
            log_vg[sel] = np.sum(_samples_log_v_over_g(law, uc) * wbc, axis=-1)
        if isinstance(law, VelocitySamples):
            sc = law.expect_above(uc, _scatt_direct(orbits, m, bc, e[sel]))
        else:
            sc = _scatt_tabulated(orbits, m, law, bc, wc, uc, e[sel], quadrature)
        sc = np.sum(sc * wbc, axis=-1)
        terms["log_dtheta_db_scatt"][sel] = sc[0]
        terms["log_sin_scatt"][sel] = sc[1]
        terms["log_eps_scatt"][sel] = sc[2]
    cD, ctD = c_constant(D), c_tilde_constant(D)
    A = (D - 1) / 2 + pb / 2
    log_x = (-np.euler_gamma + law.mean_log_free_ratio) * np.ones_like(e)
    if include_b:
        terms["log_sin"] = terms["log_sin_scatt"] - math.log(2.0) * pb
        bound = _bound_term(D, law, bound_time, dimer, pb, terms["log_v_over_V_bound"],
                            log_vg)
        terms["log_dtheta_db_bound"] = bound
        B = 0.5 * (-cD + (D - 1) * log_x + bound + terms["log_dtheta_db_scatt"]
                   + (D - 2) * (c_eps * terms["log_eps_scatt"] + terms["log_sin"]))
        B = B.reshape(shape)
        terms = {k: v.reshape(shape) for k, v in terms.items()}
    else:
        B, terms = None, {}
    terms["log_x"] = log_x.reshape(shape)
    mname = model.kind if isinstance(model, BridgeModel) else model
    return KSECoefficients(D, measure, mname, float(c_eps), A.reshape(shape), B,
                           pb.reshape(shape), cD, ctD, terms, bound_time, dimer, convention)


def h_per_collision(dim: int, eps, r_crit, density, model="minimal", measure: str | None = None,
                    velocity=None, *, c_eps: float | None = None, bound_time: str | None = None,
                    dimer: str | None = None, convention: str = "best"):
    """h_KS / (N nu) = -A_D ln(n sigma^D) + B_D, to O(n sigma^D).

    Parameters
    ----------
    density : array_like
        Reduced number density n sigma^D > 0 (broadcast with eps, r_crit).
    dim, eps, r_crit, model, measure, velocity, c_eps, bound_time, dimer, convention
        As in :func:`kse_coefficients`.

    Returns
    -------
    h : ndarray or float
        KS entropy per particle in units of the collision frequency per particle nu.
    """
    check_range("density", density, 0.0, lo_open=True)
    res = kse_coefficients(dim, eps, r_crit, model, measure, velocity, c_eps=c_eps,
                           bound_time=bound_time, dimer=dimer, convention=convention)
    out = -res.A * np.log(np.asarray(density, dtype=float)) + res.B
    return out if np.ndim(out) else float(out)


def dry_b_coefficient_2d(measure: str = "paper") -> float:
    """B_2 of dry hard disks in this theory: (1/2)(-C_2 + <ln x_i/l> + 1), no orbits needed.

    The 1 is the exact dry <ln sigma|theta_b|> = int_0^1 ln(2/sqrt(1-b^2)) db.
    Paper measure: -0.52788 (the paper quotes -0.52(8)).
    """
    check_measure(measure)
    return 0.5 * (-c_constant(2) + free_distance_stats(2, measure).mean_log + 1.0)
