"""Pair ensemble: mean free paths, dimer factors, free-distance statistics.

Every closed form / quadrature is checked by an independent method: ball volumes by
recursion, Monte Carlo sampling of the paper's ensemble (fixed seeds, 4-sigma bounds),
a finer quadrature, or scipy.integrate.quad.
"""

import math

import numpy as np
import pytest
from scipy import integrate

from wetgas.errors import ParameterError
from wetgas.theory import pair


def _ball_volume(k):
    """Volume of the unit k-ball by the recursion V_k = 2 pi / k V_(k-2)."""
    v = {0: 1.0, 1: 2.0}
    for j in range(2, k + 1):
        v[j] = 2 * math.pi / j * v[j - 2]
    return v[k]


@pytest.mark.parametrize("D", [2, 3, 4, 5, 6])
def test_mean_free_path_is_one_over_sqrt2_n_cross_section(D):
    # l = <|v|> / (n S <|g|>) with <|g|> = sqrt(2) <|v|>, S = volume of the (D-1)-ball
    n = 0.037
    assert pair.mean_free_path(n, D) == pytest.approx(
        1 / (math.sqrt(2) * n * _ball_volume(D - 1)), rel=1e-14)


def test_mean_free_path_standard_values():
    n = 0.1
    assert pair.mean_free_path(n, 3) == pytest.approx(1 / (math.sqrt(2) * math.pi * n), 1e-14)
    assert pair.mean_free_path(n, 2) == pytest.approx(1 / (2 * math.sqrt(2) * n), 1e-14)
    assert pair.mean_free_path(np.array([0.1, 0.2]), 2).shape == (2,)


def test_relative_speed_is_sqrt2_mean_speed_monte_carlo():
    rng = np.random.default_rng(3)
    v1, v2 = rng.normal(size=(2, 400_000, 3))
    g = np.linalg.norm(v1 - v2, axis=1)
    v = np.linalg.norm(v1, axis=1)
    ratio = g.mean() / v.mean()
    assert abs(ratio - math.sqrt(2)) < 4 * 2.5 * g.std() / v.mean() / math.sqrt(g.size)


def test_bound_pair_mean_free_path_paper_factor():
    for D in (2, 3):
        assert pair.bound_pair_mean_free_path(0.2, D) / pair.mean_free_path(0.2, D) == (
            pytest.approx(0.8 ** (D - 1) * math.sqrt(2 / 3), rel=1e-14))


def test_invalid_inputs_raise_parameter_error():
    with pytest.raises(ParameterError, match="density"):
        pair.mean_free_path(0.0, 2)
    with pytest.raises(ParameterError, match="dim"):
        pair.mean_free_path(0.1, 1)
    with pytest.raises(ParameterError, match="measure"):
        pair.free_distance_stats(2, "lab")
    with pytest.raises(ParameterError, match="dim"):
        pair.dimer_cross_section_ratio(4)
    with pytest.raises(ParameterError, match="y"):
        pair.free_distance_pdf(-1.0, 2)


@pytest.mark.parametrize("D", [2, 3])
def test_dimer_cross_section_quadrature_vs_monte_carlo(D):
    q = pair.dimer_cross_section_ratio(D)
    mc, err = pair.dimer_cross_section_ratio(D, method="montecarlo", n_samples=400_000, seed=7)
    assert abs(q - mc) < 4 * err
    # the paper's collision diameter 5/4 sigma is excluded by far
    assert abs(mc - 1.25 ** (D - 1)) > 20 * err


def test_dimer_cross_section_2d_closed_form():
    # union length 2 + |sin alpha|, alpha uniform: 2 + 2/pi over 2
    assert pair.dimer_cross_section_ratio(2) == pytest.approx(1 + 1 / math.pi, rel=1e-13)


def test_dimer_speed_factor_monte_carlo():
    rng = np.random.default_rng(11)
    n, D = 400_000, 3
    v, v3 = rng.normal(size=(2, n, D))
    V = 0.5 * (rng.normal(size=(n, D)) + rng.normal(size=(n, D)))  # CM of a pair
    g1 = np.linalg.norm(v - v3, axis=1)
    g2 = np.linalg.norm(V - v3, axis=1)
    est = (np.linalg.norm(V, axis=1).mean() / np.linalg.norm(v, axis=1).mean()) / (
        g2.mean() / g1.mean())
    assert pair.dimer_speed_factor(D) == pytest.approx(math.sqrt(2 / 3), rel=1e-14)
    assert est == pytest.approx(math.sqrt(2 / 3), abs=4e-3)


@pytest.mark.parametrize("D,measure", [(2, "paper"), (3, "paper"), (2, "flux"), (3, "flux")])
def test_free_distance_stats_vs_monte_carlo(D, measure):
    s = pair.sample_pair_ensemble(300_000, D, measure, seed=5)
    x = s["x"]
    st = pair.free_distance_stats(D, measure)
    assert abs(x.mean() - st.mean) < 4 * x.std() / math.sqrt(x.size)
    lx = np.log(x)
    assert abs(lx.mean() - st.mean_log) < 4 * lx.std() / math.sqrt(x.size)


def test_free_distance_stats_converged():
    for D, m in [(2, "paper"), (3, "flux"), (5, "paper")]:
        mu, W = pair._spheroidal_rule(D, m, n_nu=96, n_mu=24, panel=0.25)
        fine = -float(np.sum(W * np.log(np.cosh(mu))))
        assert pair.free_distance_stats(D, m).mean_log_ratio == pytest.approx(fine, abs=1e-12)


def test_free_distance_stats_vs_speed_angle_gauss_legendre_2d():
    # speeds (v1, v2) and the angle chi between them, plain tensor Gauss-Legendre (the ratio
    # has a cone singularity at v1 = v2, chi = 0, so this converges only algebraically)
    x, w = np.polynomial.legendre.leggauss(120)
    v, wv = (x + 1) * 4.5, w * 4.5
    c, wc = (x + 1) * math.pi / 2, w * math.pi / 2
    v1, v2, chi = np.meshgrid(v, v, c, indexing="ij")
    W = (wv[:, None, None] * wv[None, :, None] * wc[None, None, :] * v1 * v2
         * np.exp(-(v1 * v1 + v2 * v2) / 2) / math.pi)
    vi = np.sqrt(v1 * v1 + v2 * v2 - 2 * v1 * v2 * np.cos(chi))
    assert np.sum(W) == pytest.approx(1.0, abs=1e-12)
    assert pair.free_distance_stats(2).mean == pytest.approx(np.sum(W * vi / (v1 + v2)), abs=2e-5)


@pytest.mark.slow
def test_free_distance_stats_vs_brute_quadrature_2d():
    # independent 3-D quadrature over speeds (v1, v2) and the angle chi, D = 2 paper measure
    def ratio(chi, v2, v1):
        vi = np.sqrt(v1 * v1 + v2 * v2 - 2 * v1 * v2 * np.cos(chi))
        return vi / (v1 + v2) * v1 * v2 * np.exp(-(v1 * v1 + v2 * v2) / 2) / math.pi

    val, _ = integrate.tplquad(ratio, 0, 9, 0, 9, 0, math.pi, epsabs=1e-10, epsrel=1e-10)
    assert pair.free_distance_stats(2).mean == pytest.approx(val, abs=1e-8)


def test_flux_sampler_weights_by_relative_speed():
    s = pair.sample_pair_ensemble(200_000, 2, "flux", seed=2)
    vi = np.linalg.norm(s["v1"] - s["v2"], axis=1)
    # under flux, <v_i> = <v^2>/<v> of the Maxwell relative speed (2-D: v ~ Rayleigh(sqrt 2))
    exact = 4.0 / (math.sqrt(2) * math.sqrt(math.pi / 2))
    assert abs(vi.mean() - exact) < 4 * vi.std() / math.sqrt(vi.size)
    b = s["b"]
    assert abs(b.mean() - 0.5) < 4 * b.std() / math.sqrt(b.size)


def test_free_distance_pdf_normalised_and_mean_vs_quad():
    for D, m in [(2, "paper"), (3, "flux")]:
        z = integrate.quad(lambda y: pair.free_distance_pdf(y, D, m), 0, np.inf)[0]
        mean = integrate.quad(lambda y: y * pair.free_distance_pdf(y, D, m), 0, np.inf)[0]
        assert z == pytest.approx(1.0, abs=1e-9)
        assert mean == pytest.approx(pair.free_distance_stats(D, m).mean, abs=1e-9)
        e = integrate.quad(lambda y: y * pair.exponential_same_mean(y, D, m), 0, np.inf)[0]
        assert e == pytest.approx(mean, rel=1e-9)


def test_free_distance_pdf_vs_histogram_and_falls_below_exponential():
    x = pair.sample_pair_ensemble(400_000, 2, seed=9)["x"]
    edges = np.array([0.0, 0.05, 0.2, 0.5, 1.0, 2.0])
    counts, _ = np.histogram(x, edges)
    for k in range(len(edges) - 1):
        p = integrate.quad(lambda y: pair.free_distance_pdf(y, 2), edges[k], edges[k + 1])[0]
        assert abs(counts[k] / x.size - p) < 4 * math.sqrt(p * (1 - p) / x.size)
    # the paper: small x_i are favoured and P(x_i) falls off faster than the exponential of
    # the same mean there (log-slope at 0 by a finite difference)
    assert pair.free_distance_pdf(0.0, 2) > 1.3 * pair.exponential_same_mean(0.0, 2)
    h = 1e-4
    slope = (math.log(pair.free_distance_pdf(h, 2)) - math.log(pair.free_distance_pdf(0.0, 2))) / h
    assert -slope > 1.5 / pair.free_distance_stats(2).mean
