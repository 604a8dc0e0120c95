"""The pair ensemble of the paper's Eq. (average): mean free paths and free distances.

Units: sigma = 1, m = 1, k_B = 1 and T from <m v^2 / 2> = D T / 2.  Lengths are in sigma,
densities are the number density n in sigma^-D.

Measures
--------
Every average here names the measure of the velocity pair (v1, v2):

``'paper'``
    The paper's Eq. (average): (v1, v2) independently Maxwell distributed
    (alpha = m / 2T), impact parameter b with density (D-1) b^(D-2) on [0, 1] and, given
    the speeds |v1|, |v2|, the free distance x_i exponential with mean
    l v_i / (|v1| + |v2|), v_i = |v1 - v2|.
``'flux'``
    The same, but velocity pairs weighted by v_i, as colliding pairs in a gas are.

Under both measures the centre-of-mass velocity V = (v1 + v2)/2 and the relative velocity
v = v1 - v2 are independent (the weight depends on v only): V ~ N(0, T/2m), and
P(v) ~ v^(D-1) exp(-m v^2 / 4T) ('paper') or v^D exp(-m v^2 / 4T) ('flux').

Free-distance statistics by quadrature (prolate spheroidal coordinates)
-----------------------------------------------------------------------
With x_i exponential of mean l v_i / (|v1| + |v2|), <x_i>/l = <v_i / (|v1| + |v2|)> and
<ln x_i/l> = -gamma_Euler + <ln(v_i / (|v1| + |v2|))>.  Fix v and write V in prolate
spheroidal coordinates (mu, nu) with foci at -+v/2 (focal half distance a = v/2):
|V + v/2| + |V - v/2| = 2 a cosh(mu), so v_i / (|v1| + |v2|) = 1 / cosh(mu) exactly, with
|V|^2 = a^2 (cosh^2 mu - sin^2 nu) and d^D V = a^D (sinh^2 mu + sin^2 nu)
(sinh mu sin nu)^(D-2) dmu dnu dOmega_(D-2).  The Gaussian weights of V and v then
integrate over |v| in closed form, leaving the smooth two-dimensional weight

    W(mu, nu) = (sinh^2 mu + sin^2 nu) (sinh mu sin nu)^(D-2) K^(-p),
    K = 1 + sinh^2 mu + cos^2 nu,     p = D ('paper') or D + 1/2 ('flux'),

on mu in [0, inf), nu in [0, pi].  W is analytic and decays as exp(-D mu), so composite
Gauss-Legendre quadrature reaches ~1e-14 with a few thousand nodes.  This is the
"speeds + angle" reduction of the paper's average, in coordinates that make the ratio a
single variable.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.special import gammaln

from wetgas.errors import ParameterError, check_dimension, check_range

MEASURES = ("paper", "flux")


def check_measure(measure: str) -> str:
    """Validate the name of a pair measure ('paper' or 'flux')."""
    if measure not in MEASURES:
        raise ParameterError("measure", measure, "one of " + ", ".join(MEASURES))
    return measure


# -- mean free paths ---------------------------------------------------------------------
def mean_free_path(density, dim: int):
    """Mean free path l = Gamma((D+1)/2) / (sqrt(2) pi^((D-1)/2) n sigma^(D-1)).

    Parameters
    ----------
    density : array_like
        Number density n in sigma^-D, n > 0.
    dim : int
        Dimension D >= 2.

    Returns
    -------
    l : ndarray or float
        Mean free path in sigma (D = 3: 1 / (sqrt 2 pi n); D = 2: 1 / (2 sqrt 2 n)).
    """
    D = check_dimension(dim)
    check_range("density", density, 0.0, lo_open=True)
    n = np.asarray(density, dtype=float)
    out = math.exp(gammaln((D + 1) / 2)) / (math.sqrt(2.0) * math.pi ** ((D - 1) / 2)) / n
    return out if out.ndim else float(out)


def bound_pair_mean_free_path(density, dim: int):
    """The paper's mean free path of a bound pair, l' = (4/5)^(D-1) sqrt(2/3) l.

    The paper takes the collision diameter of a touching dimer with a sphere as 5/4 sigma
    and a factor sqrt(2/3) from the mass ratio 2m : m.  See
    :func:`dimer_cross_section_ratio` and :func:`dimer_speed_factor` for an independent
    evaluation of both factors.

    Parameters
    ----------
    density : array_like
        Number density n in sigma^-D.
    dim : int
        Dimension D >= 2.

    Returns
    -------
    l_prime : ndarray or float
        In units of sigma.
    """
    D = check_dimension(dim)
    return (0.8 ** (D - 1)) * math.sqrt(2.0 / 3.0) * mean_free_path(density, D)


def dimer_cross_section_ratio(dim: int, *, method: str = "quadrature", n_samples: int = 400_000,
                              seed: int = 0):
    """Orientation-averaged cross-section of a touching dimer over that of a single sphere.

    A sphere (diameter sigma) hits a dimer (two spheres of diameter sigma whose centres
    are sigma apart, axis uniformly oriented) iff its centre passes within sigma of one
    of the two dimer centres.  Projected on the plane normal to the relative velocity the
    target is the union of two (D-1)-balls of radius sigma whose centres are
    sigma sin(alpha) apart (alpha: angle between axis and velocity).  The single-sphere
    target is one such ball.  The paper's value is (5/4)^(D-1) (collision diameter 5/4).

    Parameters
    ----------
    dim : {2, 3}
    method : {'quadrature', 'montecarlo'}
        ``quadrature``: exact union length/area averaged over alpha by Gauss-Legendre
        (2-D: 1 + 1/pi in closed form).  ``montecarlo``: random orientations and random
        points in the projection plane (returns (ratio, standard error)).
    n_samples, seed : int
        Monte Carlo sample size and seed.

    Returns
    -------
    ratio : float, or (float, float) for ``montecarlo``
    """
    D = check_dimension(dim)
    if D not in (2, 3):
        raise ParameterError("dim", dim, "2 or 3")
    if method == "quadrature":
        x, w = leggauss(200)
        if D == 2:  # alpha uniform on [0, pi/2]; union length 2 + sin(alpha), single 2
            a = (x + 1) * np.pi / 4
            return float(np.sum(w * np.pi / 4 * (2.0 + np.sin(a))) / (np.pi / 2) / 2.0)
        # D = 3: cos(alpha) uniform on [0, 1]; union area = 2 pi - lens(d), d = sin(alpha)
        c = (x + 1) / 2
        d = np.sqrt(1.0 - c * c)
        lens = 2.0 * np.arccos(d / 2.0) - 0.5 * d * np.sqrt(4.0 - d * d)
        return float(np.sum(w / 2 * (2.0 * np.pi - lens)) / np.pi)
    if method != "montecarlo":
        raise ParameterError("method", method, "'quadrature' or 'montecarlo'")
    check_range("n_samples", n_samples, 100)
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(n_samples, D))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    # velocity along e_1: project the two centres +-axis/2 on the plane of e_2..e_D
    proj = 0.5 * axis[:, 1:]
    pts = rng.uniform(-2.0, 2.0, size=(n_samples, D - 1))  # box [-2, 2]^(D-1) holds it all
    hit = (np.sum((pts - proj) ** 2, axis=1) < 1.0) | (np.sum((pts + proj) ** 2, axis=1) < 1.0)
    box = 4.0 ** (D - 1)
    single = np.pi if D == 3 else 2.0
    ratio = hit.mean() * box / single
    err = math.sqrt(hit.mean() * (1 - hit.mean()) / n_samples) * box / single
    return float(ratio), float(err)


def dimer_speed_factor(dim: int):
    """Mean free path factor of a dimer's centre of mass from the mass ratio, exactly.

    A dimer of mass 2m moves with V (variance T/2m per component) among spheres of mass
    m; its free path is <|V|> / (n S' <|V - v_3|>).  A single sphere has
    <|v|> / (n S <|v - v_3|>).  Both relative speeds are Maxwellian, so
    <|V|>/<|v|> = 1/sqrt(2) and <|V - v3|>/<|v - v3|> = sqrt(3/2)/sqrt(2), and the factor
    l' S' / (l S) = sqrt(2/3) in every dimension: the paper's value.

    Returns
    -------
    factor : float
        (<|V|>/<|v|>) / (<|V-v3|>/<|v-v3|>), computed from the chi-distribution means.
    """
    D = check_dimension(dim)
    # <|X|> for X ~ N(0, s^2 I_D) is s sqrt(2) Gamma((D+1)/2)/Gamma(D/2): only s matters
    mean_speed = lambda s: s * math.sqrt(2.0) * math.exp(gammaln((D + 1) / 2) - gammaln(D / 2))
    v, V = mean_speed(1.0), mean_speed(math.sqrt(0.5))
    g_single, g_dimer = mean_speed(math.sqrt(2.0)), mean_speed(math.sqrt(1.5))
    return (V / v) / (g_dimer / g_single)


# -- free-distance statistics by quadrature -------------------------------------------------
@functools.lru_cache(maxsize=64)
def _spheroidal_rule(D: int, measure: str, n_nu: int = 48, n_mu: int = 12, panel: float = 0.5):
    """Nodes mu, weights W of the prolate-spheroidal reduction (normalised, nu summed out)."""
    p = D if measure == "paper" else D + 0.5
    xn, wn = leggauss(n_nu)
    nu = (xn + 1) * np.pi / 4  # [0, pi/2]; the weight is symmetric under nu -> pi - nu
    wnu = wn * np.pi / 4
    mu_max = 40.0 / D  # W ~ exp(-D mu): the rest is below 1e-17
    edges = np.arange(0.0, mu_max + panel, panel)
    xm, wm = leggauss(n_mu)
    a, b = edges[:-1, None], edges[1:, None]
    mu = ((xm + 1) * (b - a) / 2 + a).ravel()
    wmu = (wm * (b - a) / 2).ravel()
    sm2 = np.sinh(mu)[:, None] ** 2
    K = 1.0 + sm2 + np.cos(nu)[None, :] ** 2
    W = (sm2 + np.sin(nu)[None, :] ** 2) * (np.sinh(mu)[:, None] * np.sin(nu)[None, :]) ** (D - 2)
    W = W * K ** (-p) * wnu[None, :]
    Wmu = W.sum(axis=1) * wmu
    Wmu = Wmu / Wmu.sum()
    Wmu.setflags(write=False)
    mu.setflags(write=False)
    return mu, Wmu


@dataclass(frozen=True)
class FreeDistanceStats:
    """Statistics of the free distance x_i of colliding pairs, in units of l.

    Attributes
    ----------
    dim : int
    measure : str
    mean : float
        <x_i>/l = <v_i / (|v1| + |v2|)>.
    mean_log : float
        <ln(x_i / l)> = -gamma_Euler + <ln(v_i / (|v1| + |v2|))>.
    mean_log_ratio : float
        <ln(v_i / (|v1| + |v2|))>.
    """

    dim: int
    measure: str
    mean: float
    mean_log: float
    mean_log_ratio: float


def free_distance_stats(dim: int, measure: str = "paper") -> FreeDistanceStats:
    """<x_i>/l and <ln x_i/l> of the pair ensemble, by deterministic quadrature (~1e-13).

    Parameters
    ----------
    dim : int
        Dimension D >= 2.
    measure : {'paper', 'flux'}
        Pair measure (see module docstring).

    Returns
    -------
    FreeDistanceStats
        Paper, D = 2: mean 0.71196, mean_log -1.01604 (the paper quotes 0.71 and -1.01).
    """
    D = check_dimension(dim)
    check_measure(measure)
    mu, W = _spheroidal_rule(D, measure)
    lncosh = mu + np.log1p(np.exp(-2 * mu)) - math.log(2.0)
    log_ratio = -float(np.sum(W * lncosh))
    mean = float(np.sum(W / np.cosh(mu)))
    return FreeDistanceStats(D, measure, mean, log_ratio - np.euler_gamma, log_ratio)


def free_distance_pdf(y, dim: int, measure: str = "paper"):
    """Density of y = x_i / l after averaging the velocities (the paper's Fig. xDist).

    p(y) = < h exp(-y h) >, h = (|v1| + |v2|) / v_i = cosh(mu), by the quadrature of
    :func:`free_distance_stats`.

    Parameters
    ----------
    y : array_like
        x_i / l >= 0.
    dim : int
    measure : {'paper', 'flux'}

    Returns
    -------
    pdf : ndarray
        In units of 1/l.  Compare with :func:`exponential_same_mean`.
    """
    D = check_dimension(dim)
    check_measure(measure)
    check_range("y", y, 0.0)
    y = np.asarray(y, dtype=float)
    mu, W = _spheroidal_rule(D, measure)
    h = np.cosh(mu)
    out = np.sum(W * h * np.exp(-y[..., None] * h), axis=-1)
    return out if out.ndim else float(out)


def exponential_same_mean(y, dim: int, measure: str = "paper"):
    """Exponential density with the same mean as x_i / l (the dashed curve of Fig. xDist).

    Parameters
    ----------
    y : array_like
        x_i / l >= 0.

    Returns
    -------
    pdf : ndarray
        exp(-y / m) / m with m = <x_i>/l.
    """
    check_range("y", y, 0.0)
    m = free_distance_stats(dim, measure).mean
    y = np.asarray(y, dtype=float)
    return np.exp(-y / m) / m


def sample_pair_ensemble(n_samples: int, dim: int, measure: str = "paper", *, seed: int = 0,
                         rng: np.random.Generator | None = None):
    """Monte Carlo samples of the paper's pair ensemble (for checks and histograms).

    Parameters
    ----------
    n_samples : int
    dim : int
    measure : {'paper', 'flux'}
        ``flux`` is drawn by rejection: a pair is kept with probability v_i / v_max,
        v_max = 12 sqrt(T/m) (the tail beyond is below 1e-15).
    seed : int
        Seed of the generator (ignored if ``rng`` is given).

    Returns
    -------
    dict of ndarray
        ``v1``, ``v2`` (n, D) velocities in sqrt(T/m); ``b`` impact parameter in sigma;
        ``x`` free distance in units of l.
    """
    D = check_dimension(dim)
    check_measure(measure)
    check_range("n_samples", n_samples, 1)
    rng = np.random.default_rng(seed) if rng is None else rng
    n = int(n_samples)
    v1 = rng.normal(size=(n, D))
    v2 = rng.normal(size=(n, D))
    if measure == "flux":
        vmax = 12.0
        keep_v1, keep_v2, have = [], [], 0
        while have < n:
            a, c = rng.normal(size=(2 * n, D)), rng.normal(size=(2 * n, D))
            acc = rng.uniform(size=2 * n) < np.linalg.norm(a - c, axis=1) / vmax
            keep_v1.append(a[acc])
            keep_v2.append(c[acc])
            have += int(acc.sum())
        v1 = np.concatenate(keep_v1)[:n]
        v2 = np.concatenate(keep_v2)[:n]
    b = rng.uniform(size=n) ** (1.0 / (D - 1))
    vi = np.linalg.norm(v1 - v2, axis=1)
    x = rng.exponential(vi / (np.linalg.norm(v1, axis=1) + np.linalg.norm(v2, axis=1)))
    return {"v1": v1, "v2": v2, "b": b, "x": x}
