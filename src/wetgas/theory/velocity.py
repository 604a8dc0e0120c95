"""Velocity distributions for the KSE theory: what :mod:`wetgas.theory.kse` needs of them.

The theory needs, for colliding pairs under a named measure ('paper' or 'flux', see
:mod:`wetgas.theory.pair`), the distribution of the reduced relative speed

    u = |v1 - v2| sqrt(m / 4T),    (so u^2 = E_rel / T with E_rel = (m/4) v^2),

and of the centre-of-mass speed |V| = |v1 + v2| / 2 in units of sqrt(T/m).  T is the
granular temperature, <m v^2 / 2> = D T / 2.  A law here offers

``cdf(u)``
    P(U <= u), used for P_bound;
``expect_above(u_c, func)`` / ``expect_below(u_c, func)``
    E[func(U); U > u_c] and E[func(U); U < u_c], vectorised over the array ``u_c``:
    ``func`` receives speeds of shape ``u_c.shape + (k,)``;
``expect_below_log_ratio(u_c)``
    E[ln(v_i / V_i); U < u_c] with v_i = 2 u sqrt(T/m);
``mean_log_free_ratio``
    <ln(v_i / (|v1| + |v2|))>, the velocity part of <ln x_i / l>.

Laws
----
:class:`Maxwell` (default), :class:`Sonine` (Maxwell with the a2 Sonine correction),
:class:`RelativeSpeedDensity` (a user density of u) and :class:`VelocitySamples` (an
(N, D) array of velocities, e.g. from a simulation: the empirical distribution of random
pairs).  Continuous laws integrate by Gauss-Legendre quadrature on [u_c, u_max] with a
quadratic map that clusters nodes at u_c (where the scattering observables of kse.py have
integrable logarithmic singularities); samples average over the sampled pairs.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.interpolate import CubicHermiteSpline
from scipy.special import digamma, gammainc, gammaln

from wetgas.errors import ParameterError, check_dimension, check_finite, check_range
from wetgas.theory.pair import check_measure, free_distance_stats

U_MAX = 8.0  # reduced relative speed cut-off: exp(-64) relative weight beyond


class VelocityLaw:
    """Base class: a distribution of the reduced relative speed under a pair measure.

    Subclasses give ``cdf`` and ``pdf`` (continuous laws) and the CM log-speed mean; the
    quadratures are shared.
    """

    dim: int
    measure: str
    u_max: float = U_MAX
    n_nodes: int = 32

    # -- to be provided --------------------------------------------------------------------
    def cdf(self, u):  # pragma: no cover - abstract
        raise NotImplementedError

    def pdf(self, u):  # pragma: no cover - abstract
        raise NotImplementedError

    @property
    def mean_log_cm_speed(self) -> float:  # pragma: no cover - abstract
        """<ln(|V| sqrt(m/T))>."""
        raise NotImplementedError

    @property
    def mean_log_free_ratio(self) -> float:
        """<ln(v_i / (|v1| + |v2|))> of the pair measure (Maxwell value unless overridden)."""
        return free_distance_stats(self.dim, self.measure).mean_log_ratio

    # -- shared quadratures -----------------------------------------------------------------
    def _nodes(self, lo, hi):
        """Nodes/weights on [lo, hi] clustered quadratically at lo (shape lo.shape+(n,))."""
        x, w = leggauss(self.n_nodes)
        t = (x + 1) / 2  # [0, 1]
        span = np.maximum(hi - lo, 0.0)[..., None]
        u = lo[..., None] + span * t * t
        wu = span * w * t  # d(t^2) = 2 t dt, dt = dx/2
        return u, wu

    def expect_above(self, u_c, func: Callable):
        """E[func(U); U > u_c] for each u_c (func maps speeds (..., k) to values (..., k))."""
        u_c = np.minimum(np.asarray(u_c, dtype=float), self.u_max)
        u, wu = self._nodes(u_c, np.full_like(u_c, self.u_max))
        return np.sum(wu * self.pdf(u) * func(u), axis=-1)

    def expect_below(self, u_c, func: Callable):
        """E[func(U); U < u_c] for each u_c, by Gauss-Legendre on [0, u_c] (clustered at 0)."""
        u_c = np.minimum(np.asarray(u_c, dtype=float), self.u_max)
        u, wu = self._nodes(np.zeros_like(u_c), u_c)
        with np.errstate(divide="ignore", invalid="ignore"):
            vals = wu * self.pdf(u) * func(u)
        return np.sum(np.where(wu > 0, vals, 0.0), axis=-1)

    def expect_below_log_ratio(self, u_c):
        """E[ln(v_i / V_i); U < u_c], v_i = 2 u, V_i in sqrt(T/m), V independent of v."""
        part = self.expect_below(u_c, lambda u: np.log(2.0 * u))
        return part - self.mean_log_cm_speed * self.cdf(u_c)


class Maxwell(VelocityLaw):
    """Maxwell-Boltzmann velocities (the paper's Eq. VeloSep).

    Under ``'paper'`` u^2 is Gamma(D/2) distributed (Eq. VeloDist), under ``'flux'``
    Gamma((D+1)/2); |V|^2 m/T is chi^2_D / 2 under both, so <ln |V|> = psi(D/2) / 2.

    Parameters
    ----------
    dim : int
    measure : {'paper', 'flux'}
    """

    def __init__(self, dim: int, measure: str = "paper"):
        self.dim = check_dimension(dim)
        self.measure = check_measure(measure)
        self.shape = self.dim / 2 if measure == "paper" else (self.dim + 1) / 2

    def cdf(self, u):
        u = np.asarray(u, dtype=float)
        return gammainc(self.shape, u * u)

    def pdf(self, u):
        u = np.asarray(u, dtype=float)
        a = self.shape
        with np.errstate(divide="ignore"):
            return 2.0 * np.exp((2 * a - 1) * np.log(u) - u * u - gammaln(a))

    @property
    def mean_log_cm_speed(self) -> float:
        return 0.5 * float(digamma(self.dim / 2))


class Sonine(VelocityLaw):
    """Maxwell with the first Sonine correction, f(c) = f_M(c) [1 + a2 S2(c^2)].

    c^2 = m v^2 / 2T, S2(x) = x^2/2 - (D+2) x/2 + D(D+2)/8.  To first order in a2 the
    relative speed of a random pair has, in s = u^2, the density
    Gamma_{D/2}(s) [1 + (a2/2) S2(s)] (integrate the product over the CM velocity; the
    same algebra gives the CM marginal y = m V^2 / T ~ Gamma_{D/2}(y) [1 + (a2/2) S2(y)]).
    The 'flux' measure multiplies the relative density by u.  Approximations, first order
    in a2: the CM-relative correlation (O(a2)) is neglected in <ln(v/V)>_bound, and
    <ln(v_i/(|v1|+|v2|))> keeps its Maxwell value.

    Parameters
    ----------
    dim : int
    a2 : float
        Sonine coefficient, |a2| <= 0.5 (the density must stay positive in the bulk).
    measure : {'paper', 'flux'}
    """

    def __init__(self, dim: int, a2: float, measure: str = "paper"):
        self.dim = D = check_dimension(dim)
        self.measure = check_measure(measure)
        check_range("a2", a2, -0.5, 0.5)
        self.a2 = float(a2)
        self.shape = D / 2 if measure == "paper" else (D + 1) / 2
        h = self.a2 / 2
        # 1 + h S2(s) = c0 + c1 s + c2 s^2
        self._c = (1 + h * D * (D + 2) / 8, -h * (D + 2) / 2, h / 2)
        a = self.shape
        self._gk = [math.exp(gammaln(a + k) - gammaln(a)) for k in range(3)]
        self._norm = sum(c * g for c, g in zip(self._c, self._gk, strict=True))

    def cdf(self, u):
        s = np.asarray(u, dtype=float) ** 2
        a = self.shape
        out = sum(c * g * gammainc(a + k, s)
                  for k, (c, g) in enumerate(zip(self._c, self._gk, strict=True)))
        return out / self._norm

    def pdf(self, u):
        u = np.asarray(u, dtype=float)
        s = u * u
        a = self.shape
        poly = self._c[0] + self._c[1] * s + self._c[2] * s * s
        with np.errstate(divide="ignore"):
            base = 2.0 * np.exp((2 * a - 1) * np.log(u) - s - gammaln(a))
        return base * poly / self._norm

    @property
    def mean_log_cm_speed(self) -> float:
        a = self.dim / 2
        h = self.a2 / 2
        c = (1 + h * self.dim * (self.dim + 2) / 8, -h * (self.dim + 2) / 2, h / 2)
        # E[ln y s^k] under Gamma(a) = Gamma(a+k) psi(a+k) / Gamma(a); <ln|V|> = <ln y>/2
        m = sum(ck * math.exp(gammaln(a + k) - gammaln(a)) * digamma(a + k)
                for k, ck in enumerate(c))
        return 0.5 * float(m)


class RelativeSpeedDensity(VelocityLaw):
    """A user-given density of the reduced relative speed u of random pairs.

    Parameters
    ----------
    dim : int
    pdf : callable
        Unnormalised density p(u) >= 0 of u = |v1 - v2| sqrt(m/4T) for *random* pairs
        (the 'paper' measure); it is normalised on [0, u_max] numerically.  ``'flux'``
        weights it by u.
    measure : {'paper', 'flux'}
    mean_log_cm_speed : float, optional
        <ln(|V| sqrt(m/T))>; default the Maxwell value psi(D/2)/2.  V is taken
        independent of v; <ln(v_i/(|v1|+|v2|))> keeps its Maxwell value.
    u_max : float
        Support cut-off (default 8).
    n_table : int
        Points of the tabulated CDF (cubic Hermite interpolation, error ~ h^4).
    """

    def __init__(self, dim: int, pdf: Callable, measure: str = "paper", *,
                 mean_log_cm_speed: float | None = None, u_max: float = U_MAX,
                 n_table: int = 4001):
        self.dim = check_dimension(dim)
        self.measure = check_measure(measure)
        if not callable(pdf):
            raise ParameterError("pdf", pdf, "a callable density p(u)")
        check_range("u_max", u_max, 0.0, lo_open=True)
        check_range("n_table", n_table, 101)
        self.u_max = float(u_max)
        self._user = pdf
        grid = np.linspace(0.0, self.u_max, int(n_table))
        vals = self._raw(grid)
        if not np.all(np.isfinite(vals)) or np.any(vals < 0):
            raise ParameterError("pdf", pdf, "finite and non-negative on [0, u_max]")
        # cumulative integral by Gauss-Legendre per cell (exact for smooth densities)
        x, w = leggauss(8)
        a, b = grid[:-1, None], grid[1:, None]
        cell = np.sum(self._raw((x + 1) * (b - a) / 2 + a) * w * (b - a) / 2, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(cell)])
        if cum[-1] <= 0:
            raise ParameterError("pdf", pdf, "a density with positive mass on [0, u_max]")
        self._z = cum[-1]
        self._spline = CubicHermiteSpline(grid, cum / self._z, vals / self._z)
        self._cm = 0.5 * float(digamma(self.dim / 2)) if mean_log_cm_speed is None else float(
            mean_log_cm_speed)
        check_finite("mean_log_cm_speed", self._cm)

    def _raw(self, u):
        u = np.asarray(u, dtype=float)
        p = np.asarray(self._user(u), dtype=float) * np.ones_like(u)
        return p * u if self.measure == "flux" else p

    def cdf(self, u):
        u = np.clip(np.asarray(u, dtype=float), 0.0, self.u_max)
        return np.clip(self._spline(u), 0.0, 1.0)

    def pdf(self, u):
        u = np.asarray(u, dtype=float)
        return np.where(u <= self.u_max, self._raw(np.minimum(u, self.u_max)) / self._z, 0.0)

    @property
    def mean_log_cm_speed(self) -> float:
        return self._cm


class VelocitySamples(VelocityLaw):
    """The empirical pair distribution of sampled velocities (e.g. from a simulation).

    Pairs (i, j), i != j, are all pairs if N (N-1)/2 <= ``n_pairs``, else ``n_pairs`` random
    pairs drawn with the given seed.  T is estimated as <|v - <v>|^2> / D (m = 1: the
    velocities are in any unit, the theory uses only ratios to sqrt(T/m)).  Under 'flux'
    each pair is weighted by its relative speed.  All averages are sample averages over
    the pairs, so CM-relative correlations and the speeds entering
    <ln(v_i/(|v1|+|v2|))> are those of the data (no independence assumed).  The
    statistical error of each average is O(pairs^-1/2); ``cdf`` is a step function.

    Parameters
    ----------
    velocities : array_like, shape (N, D)
    measure : {'paper', 'flux'}
    n_pairs : int
    seed : int
    """

    def __init__(self, velocities, measure: str = "paper", *, n_pairs: int = 200_000,
                 seed: int = 0):
        v = np.asarray(velocities, dtype=float)
        if v.ndim != 2 or v.shape[0] < 2:
            raise ParameterError("velocities", v.shape, "an (N, D) array with N >= 2")
        check_finite("velocities", v)
        self.dim = check_dimension(v.shape[1])
        self.measure = check_measure(measure)
        check_range("n_pairs", n_pairs, 1)
        N = v.shape[0]
        v = v - v.mean(axis=0)
        T = float(np.mean(np.sum(v * v, axis=1)) / self.dim)
        if T <= 0:
            raise ParameterError("velocities", "T = 0", "velocities with a spread")
        v = v / math.sqrt(T)
        if N * (N - 1) // 2 <= n_pairs:
            i, j = np.triu_indices(N, k=1)
        else:
            rng = np.random.default_rng(seed)
            i = rng.integers(0, N, size=n_pairs)
            j = (i + rng.integers(1, N, size=n_pairs)) % N
        rel = v[i] - v[j]
        s1, s2 = np.linalg.norm(v[i], axis=1), np.linalg.norm(v[j], axis=1)
        self.u = np.linalg.norm(rel, axis=1) / 2.0
        self.V = np.linalg.norm(v[i] + v[j], axis=1) / 2.0
        w = self.u.copy() if measure == "flux" else np.ones_like(self.u)
        self.weights = w / w.sum()
        with np.errstate(divide="ignore"):
            ratio = np.log(2.0 * self.u) - np.log(s1 + s2)
        ok = np.isfinite(ratio)
        self._free = float(np.sum(self.weights[ok] * ratio[ok]) / np.sum(self.weights[ok]))
        order = np.argsort(self.u)
        self._sorted = self.u[order]
        self._cum = np.cumsum(self.weights[order])
        self.u_max = float(self._sorted[-1])

    def cdf(self, u):
        u = np.asarray(u, dtype=float)
        k = np.searchsorted(self._sorted, u, side="right")
        return np.where(k > 0, self._cum[np.maximum(k - 1, 0)], 0.0)

    def expect_above(self, u_c, func):
        u_c = np.asarray(u_c, dtype=float)
        u = np.broadcast_to(self.u, u_c.shape + self.u.shape)
        mask = u > u_c[..., None]
        with np.errstate(all="ignore"):
            vals = np.where(mask, func(u), 0.0)
        return np.sum(vals * self.weights, axis=-1)

    def expect_below(self, u_c, func):
        u_c = np.asarray(u_c, dtype=float)
        u = np.broadcast_to(self.u, u_c.shape + self.u.shape)
        mask = u < u_c[..., None]
        with np.errstate(all="ignore"):
            vals = np.where(mask, func(u), 0.0)
        return np.sum(vals * self.weights, axis=-1)

    def expect_below_log_ratio(self, u_c):
        with np.errstate(divide="ignore"):
            lr = np.log(2.0 * self.u) - np.log(self.V)
        lr = np.where(np.isfinite(lr), lr, 0.0)
        u_c = np.asarray(u_c, dtype=float)
        mask = self.u < u_c[..., None]
        return np.sum(np.where(mask, lr * self.weights, 0.0), axis=-1)

    @property
    def mean_log_cm_speed(self) -> float:
        return float(np.sum(self.weights * np.log(np.maximum(self.V, 1e-300))))

    @property
    def mean_log_free_ratio(self) -> float:
        return self._free


def resolve_velocity(velocity, dim: int, measure: str) -> VelocityLaw:
    """Turn ``None`` | a VelocityLaw | an (N, D) array into a law of the right D and measure."""
    if velocity is None:
        return Maxwell(dim, measure)
    if isinstance(velocity, VelocityLaw):
        if velocity.dim != dim:
            raise ParameterError("velocity", f"dim {velocity.dim}", f"a law for D = {dim}")
        if velocity.measure != measure:
            raise ParameterError("velocity", f"measure {velocity.measure!r}",
                                 f"a law built with measure={measure!r}")
        return velocity
    arr = np.asarray(velocity)
    if arr.ndim == 2:
        law = VelocitySamples(arr, measure)
        if law.dim != dim:
            raise ParameterError("velocity", arr.shape, f"an (N, {dim}) array")
        return law
    raise ParameterError("velocity", type(velocity).__name__,
                         "None, a VelocityLaw or an (N, D) array of velocities")
