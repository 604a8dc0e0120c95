"""Numbers stated in the paper (Fingerle, Herminghaus, Zaburdaev, "Chaoticity of the Wet
Granular Gas") and standard kinetic theory, each with its source in README.md.

Where the paper and our independent evaluation disagree, the test asserts our value and
that the paper's is excluded (the derivations are in the report / docs/paper-notes.md).
"""

import math

import numpy as np
import pytest

from wetgas.theory import asymptotics, kse, pair


def test_mean_free_path_standard_2d_3d():
    # paper Sec. VI, l = Gamma((D+1)/2) / (sqrt 2 pi^((D-1)/2) n sigma^(D-1))
    assert pair.mean_free_path(1.0, 3) == pytest.approx(1 / (math.sqrt(2) * math.pi), 1e-14)
    assert pair.mean_free_path(1.0, 2) == pytest.approx(1 / (2 * math.sqrt(2)), 1e-14)


def test_mean_free_distance_071():
    # paper Sec. "The Ensemble Average": <x_i> ~ 0.71 l for D = 2
    assert round(pair.free_distance_stats(2).mean, 2) == 0.71


def test_mean_log_free_distance_minus_101():
    # paper Sec. "Results", after Eq. (LT1): <ln x_i/l> ~ -1.01 for D = 2 (we get -1.0160)
    assert pair.free_distance_stats(2).mean_log == pytest.approx(-1.01, abs=0.0075)


def test_exponential_would_give_minus_euler_gamma():
    # paper: an exponential x_i of mean l gives <ln x_i/l> = -gamma_Euler
    from scipy import integrate
    val = integrate.quad(lambda y: math.log(y) * math.exp(-y), 0, np.inf)[0]
    assert val == pytest.approx(-np.euler_gamma, abs=1e-10)


def test_dry_b2_minus_0528():
    # paper Sec. "Results": in the dry limit B_2 = -0.52(8)
    assert kse.dry_b_coefficient_2d() == pytest.approx(-0.528, abs=5e-4)
    assert kse.kse_coefficients(2, 0.0, 1.0, convention="paper").B == pytest.approx(
        -0.528, abs=5e-4)


def test_dry_limit_of_log_dtheta_db_is_one():
    # paper: lim <ln sigma|dtheta_scatt/db|> = int_0^1 ln(2/sqrt(1-b^2)) db = 1
    r = kse.kse_coefficients(2, 0.0, 1.3, quadrature=kse.ACCURATE)
    assert r.terms["log_dtheta_db_scatt"] == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize("D", [2, 3, 4])
def test_dry_a_is_hard_sphere_value(D):
    # paper Eq. (GeneralResult) and van Beijeren et al. 1997: A_D = (D-1)/2 dry
    assert kse.leading_coefficient(D, 0.0, 1.5) == (D - 1) / 2
    assert kse.leading_coefficient(D, 1e-9, 1.5) == pytest.approx((D - 1) / 2, abs=1e-9)


def test_c2_constant():
    # paper Eq. (LT1): C_D at D = 2 is (3/2) ln 2
    assert kse.c_constant(2) == pytest.approx(1.5 * math.log(2), abs=1e-15)


def test_small_eps_constant_disagrees_with_paper():
    # paper, after Eq. (ZerlInt): C ~ 0.56.  Our derivation and quadrature: 0.45227.
    eps = 1e-6
    c = (kse.leading_coefficient(2, eps, 1.0, convention="paper") - 0.5) / eps + math.log(eps) / 4
    assert c == pytest.approx(asymptotics.C_DERIVED, abs=1e-5)
    assert asymptotics.C_PAPER == pytest.approx(0.56, abs=0.005)
    assert abs(c - asymptotics.C_PAPER) > 0.1


def test_bound_pair_mass_factor_sqrt_two_thirds_agrees():
    # paper, before Eq. (611): factor sqrt(2/3) from the mass ratio
    assert pair.dimer_speed_factor(3) == pytest.approx(math.sqrt(2 / 3), rel=1e-14)


def test_bound_pair_collision_diameter_disagrees_with_paper():
    # paper: collision diameter of the dimer 5/4 sigma, cross-section ratio (5/4)^(D-1)
    assert pair.dimer_cross_section_ratio(2) == pytest.approx(1 + 1 / math.pi, rel=1e-12)
    assert abs(pair.dimer_cross_section_ratio(2) - 1.25) > 0.06
    assert abs(pair.dimer_cross_section_ratio(3) - 1.5625) > 0.07
