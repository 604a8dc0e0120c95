"""Small-eps expansions of A_D, checked against high-precision quadrature of A_D."""

import math

import numpy as np
import pytest
from scipy import integrate

from wetgas.errors import ParameterError
from wetgas.theory import asymptotics, kse


def _a2_quad(eps):
    """A_2(eps, 1) = 1/2 + (1/2) int_0^1 (1 - exp(-eps/(1-x^2))) dx (increment to 1e-12 rel).

    quad, split at the boundary layer 1 - x ~ eps and geometrically towards x = 1.
    """
    pts = sorted({1 - c * eps for c in (100, 10, 1, 0.1)} | {1 - 10.0**-k for k in range(1, 14)})
    pts = [p for p in pts if 0 < p < 1]
    f = lambda x: -math.expm1(-eps / (1 - x * x)) if x < 1 else 1.0
    return 0.5 + 0.5 * integrate.quad(f, 0, 1, points=pts, limit=800, epsabs=0.0,
                                      epsrel=1e-12)[0]


def test_constants():
    assert asymptotics.C_DERIVED == pytest.approx(0.452270, abs=1e-6)
    assert asymptotics.C_PAPER == pytest.approx(0.5594, abs=1e-4)


def test_derived_constant_by_extrapolation():
    # C(eps) = (A_2 - 1/2)/eps + ln(eps)/4 -> C; the remainder is O(eps ln eps)
    epss = np.array([1e-4, 1e-5, 1e-6])
    c = np.array([(_a2_quad(e) - 0.5) / e + math.log(e) / 4 for e in epss])
    assert np.all(np.abs(c - asymptotics.C_DERIVED) < 5 * epss * np.abs(np.log(epss)))
    # Richardson-type fit C + k eps ln eps through the two smallest eps
    x = epss[1:] * np.log(epss[1:])
    k = (c[2] - c[1]) / (x[1] - x[0])
    c0 = c[2] - k * x[1]
    assert c0 == pytest.approx(asymptotics.C_DERIVED, abs=1e-7)
    assert abs(c0 - asymptotics.C_PAPER) > 0.1


def test_a2_small_eps_against_quadrature_and_kse():
    for eps in (1e-3, 1e-4, 1e-5):
        a = _a2_quad(eps)
        assert kse.leading_coefficient(2, eps, 1.0, convention="paper") == pytest.approx(
            a, rel=1e-11)
        assert abs(asymptotics.a2_small_eps(eps) - a) < 3 * eps**2 * abs(math.log(eps)) + 1e-14
        assert abs(asymptotics.a2_small_eps(eps, "paper") - a) > 0.1 * eps
    assert asymptotics.a2_small_eps(np.array([1e-3, 1e-4])).shape == (2,)


@pytest.mark.parametrize("D,rc", [(2, 1.5), (3, 1.5), (4, 2.0), (3, 1.0), (4, 1.0)])
def test_leading_small_eps_general(D, rc):
    # the increment A - (D-1)/2 relative error falls with eps (order of the next term)
    errs = []
    for eps in (1e-3, 1e-4):
        a = kse.leading_coefficient(D, eps, rc, convention="paper")
        inc = a - (D - 1) / 2
        errs.append(abs(asymptotics.leading_small_eps(D, eps, rc) - a) / inc)
    assert errs[0] < 0.05
    assert errs[1] < errs[0] / 3


def test_leading_small_eps_d2_closed_form_for_gamma_gt_1():
    rc = 1.3
    mean_h = integrate.quad(lambda b: 1 / (1 - b * b / rc**2), 0, 1)[0]
    assert asymptotics.leading_small_eps(2, 1e-3, rc) == pytest.approx(0.5 + 0.5e-3 * mean_h,
                                                                       rel=1e-14)


def test_invalid():
    with pytest.raises(ParameterError, match="constant"):
        asymptotics.a2_small_eps(0.1, "guess")
    with pytest.raises(ParameterError, match="eps"):
        asymptotics.a2_small_eps(0.0)
    with pytest.raises(ParameterError, match="r_crit"):
        asymptotics.leading_small_eps(2, 0.1, 0.5)
