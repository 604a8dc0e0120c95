"""Small-eps expansions of the leading coefficient A_D (Minimal model, Maxwell, 'paper').

eps = E_loss / T, gamma = r_crit / sigma.

D = 2, gamma = 1 (the paper's Eq. after ZerlInt)
------------------------------------------------
A_2(eps, 1) = 1 - I/2,  I(eps) = int_0^1 exp(-eps / (1 - x^2)) dx.  With z = 1/(1 - x^2),
I = (1/2) int_1^inf exp(-eps z) z^-2 (1 - 1/z)^(-1/2) dz.  Write (1 - 1/z)^(-1/2) = 1 + h(z):

* int_1^inf (1 - e^(-eps z)) z^-2 dz = (1 - e^-eps) + eps E_1(eps)
  = eps (1 - gamma_E - ln eps) + O(eps^2 ln eps);
* int_1^inf h(z) z^-2 dz = int_0^1 ((1 - y)^(-1/2) - 1) dy = 1 (y = 1/z), so I(0) = 1;
* int_1^inf h(z) (1 - e^(-eps z)) z^-2 dz = eps int_1^inf h(z) / z dz + o(eps)
  = eps int_0^1 ((1 - y)^(-1/2) - 1) / y dy + o(eps) = 2 ln 2 eps + o(eps)
  (h ~ 1/(2z) makes int h/z converge);

so I = 1 - (eps/2)(1 - gamma_E - ln eps + 2 ln 2) + o(eps) and

    A_2(eps, 1) = 1/2 + eps (C - ln(eps)/4) + o(eps),   C = (1 - gamma_E + 2 ln 2)/4
                = 0.452270.

The paper states C = int_1^inf e^-z/(4z) dz + ln 2/2 + (1 - 1/e)/4 = 0.55945.  High-precision
quadrature of A_2 gives (A_2 - 1/2)/eps + ln(eps)/4 = 0.45176, 0.45220, 0.452262, 0.452269
at eps = 1e-3, 1e-4, 1e-5, 1e-6: the derived constant is right (the difference from C
vanishes like eps ln eps); the paper's is not.

gamma > 1 (any D)
-----------------
w_crit^2 = h(b) = 1/(1 - b^2/gamma^2) is bounded, so P(D/2, eps h) = (eps h)^(D/2) /
Gamma(D/2 + 1) + O(eps^(D/2 + 1)) and

    A_D = (D-1)/2 + (1/2) eps^(D/2) <h^(D/2)>_b / Gamma(D/2 + 1) + O(eps^(D/2 + 1)),

with <h^(D/2)>_b = int_0^1 (D-1) b^(D-2) h(b)^(D/2) db; D = 2: gamma artanh(1/gamma).
The expansion is not uniform in gamma: it needs eps << gamma - 1.

gamma = 1, D >= 3
-----------------
With y = 1 - b^2, P_bound = ((D-1)/2) int_0^1 (1-y)^((D-3)/2) P(D/2, eps/y) dy
= ((D-1)/2) eps int_eps^inf P(D/2, z) z^-2 dz + ... and int_0^inf P(a, z) z^-2 dz =
E[1/z]_Gamma(a) = 1/(a - 1), so

    A_D(eps, 1) = (D-1)/2 + (D-1) eps / (2 (D-2)) + o(eps),   D >= 3.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.special import exp1, gammaln

from wetgas.errors import ParameterError, check_dimension, check_range

C_DERIVED = (1.0 - np.euler_gamma + 2.0 * math.log(2.0)) / 4.0
C_PAPER = float(exp1(1.0)) / 4.0 + math.log(2.0) / 2.0 + (1.0 - math.exp(-1.0)) / 4.0


def a2_small_eps(eps, constant: str = "derived"):
    """A_2(eps, r_crit = 1) ~ 1/2 + eps (C - ln(eps)/4), Minimal model, Maxwell, 'paper'.

    Parameters
    ----------
    eps : array_like
        E_loss / T > 0 (the expansion is meant for eps << 1).
    constant : {'derived', 'paper'}
        C = (1 - gamma_E + 2 ln 2)/4 = 0.452270 (derived, confirmed numerically) or the
        paper's int_1^inf e^-z/(4z) dz + ln 2/2 + (1 - 1/e)/4 = 0.55945.

    Returns
    -------
    A_2 : ndarray or float
        Error o(eps) (numerically ~ eps^2 ln eps) for 'derived'.
    """
    check_range("eps", eps, 0.0, lo_open=True)
    if constant == "derived":
        c = C_DERIVED
    elif constant == "paper":
        c = C_PAPER
    else:
        raise ParameterError("constant", constant, "'derived' or 'paper'")
    e = np.asarray(eps, dtype=float)
    out = 0.5 + e * (c - np.log(e) / 4.0)
    return out if out.ndim else float(out)


def _mean_h_power(D: int, r_crit: float, n: int = 200):
    """<h(b)^(D/2)>_b = int_0^1 (D-1) b^(D-2) (1 - b^2/gamma^2)^(-D/2) db (Gauss-Legendre)."""
    x, w = leggauss(n)
    b = (x + 1) / 2
    return float(np.sum(w / 2 * (D - 1) * b ** (D - 2) * (1 - b * b / r_crit**2) ** (-D / 2)))


def leading_small_eps(dim: int, eps, r_crit=1.0):
    """Leading small-eps form of A_D, Minimal model (or square well), Maxwell, 'paper'.

    Parameters
    ----------
    dim : int
        D >= 2.
    eps : array_like
        E_loss / T > 0, eps << 1 (and eps << r_crit - 1 when r_crit > 1).
    r_crit : float
        Rupture distance in sigma, >= 1.

    Returns
    -------
    A : ndarray or float
        D = 2, r_crit = 1: :func:`a2_small_eps` (derived constant);
        r_crit = 1, D >= 3: (D-1)/2 + (D-1) eps / (2 (D-2));
        r_crit > 1: (D-1)/2 + eps^(D/2) <h^(D/2)> / (2 Gamma(D/2 + 1)); D = 2 gives
        1/2 + (eps/2) r_crit artanh(1/r_crit).
    """
    D = check_dimension(dim)
    check_range("eps", eps, 0.0, lo_open=True)
    check_range("r_crit", r_crit, 1.0)
    e = np.asarray(eps, dtype=float)
    rc = float(r_crit)
    if rc == 1.0:
        if D == 2:
            return a2_small_eps(e)
        out = (D - 1) / 2 + (D - 1) * e / (2 * (D - 2))
    else:
        h = (rc * math.atanh(1.0 / rc)) if D == 2 else _mean_h_power(D, rc)
        out = (D - 1) / 2 + 0.5 * e ** (D / 2) * h / math.exp(gammaln(D / 2 + 1))
    return out if out.ndim else float(out)
