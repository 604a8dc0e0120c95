"""Observables and kinetic-theory formulas, each against an independent computation."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wetgas.errors import ParameterError
from wetgas.sim import observables as ob


def test_bond_histogram_and_clusters_against_union_find():
    rng = np.random.default_rng(0)
    n = 60
    pairs = {tuple(sorted(rng.choice(n, 2, replace=False))) for _ in range(45)}
    bonds = np.array(sorted(pairs))
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for i, j in bonds:
        parent[find(i)] = find(j)
    roots = [find(i) for i in range(n)]
    expect = sorted((roots.count(r) for r in set(roots)), reverse=True)
    assert ob.cluster_sizes(bonds, n).tolist() == expect
    dist = ob.cluster_size_distribution(bonds, n)
    assert dist.sum() == pytest.approx(1.0)
    k = ob.bond_numbers(bonds, n)
    assert k.sum() == 2 * len(bonds)
    h = ob.bond_histogram(k)
    assert h.sum() == pytest.approx(1.0)
    assert h[0] == pytest.approx(np.mean(k == 0))
    with pytest.raises(ParameterError):
        ob.bond_histogram([-1, 2])


@pytest.mark.parametrize("dim", [2, 3])
def test_boltzmann_frequency_against_monte_carlo_flux(dim):
    rng = np.random.default_rng(1)
    T, n = 1.7, 0.05
    v1 = rng.normal(0, math.sqrt(T), (400000, dim))
    v2 = rng.normal(0, math.sqrt(T), (400000, dim))
    g = np.linalg.norm(v1 - v2, axis=1)
    cross = {2: 2.0, 3: math.pi}[dim]  # sigma = 1: a segment of length 2, a disk of area pi
    mc = n * cross * g.mean()
    err = n * cross * g.std() / math.sqrt(len(g))
    assert ob.boltzmann_collision_frequency(dim, n, T) == pytest.approx(mc, abs=4 * err)


@pytest.mark.parametrize(("dim", "b3_over_b2sq", "rel"), [
    (3, 5 / 8, 1e-5),
    # Henderson's 2-D law has slope 25/16 = 1.5625 against the exact 1.56401: 0.1 % low
    (2, 4 / 3 - math.sqrt(3) / math.pi, 1.2e-3),
])
def test_contact_values_have_the_exact_first_virial_term(dim, b3_over_b2sq, rel):
    # Z = 1 + B2 rho chi, Z = 1 + B2 rho + B3 rho^2 + ...  =>  chi = 1 + (B3/B2) rho + ...
    b2_rho_per_phi = {3: 4.0, 2: 2.0}[dim]  # B2 rho = 4 phi (spheres), 2 phi (disks)
    h = 1e-6
    slope = (ob.contact_value(dim, h) - ob.contact_value(dim, -0.0)) / h
    assert slope == pytest.approx(b3_over_b2sq * b2_rho_per_phi, rel=rel)
    if dim == 2:
        assert slope == pytest.approx(25 / 16, rel=1e-5)


@pytest.mark.parametrize(("dim", "n"), [(2, 6), (3, 4), (2, 36)])
def test_finite_size_factor_against_microcanonical_sampling(dim, n):
    rng = np.random.default_rng(2)
    m = 200000
    v = rng.normal(size=(m, n, dim))
    v -= v.mean(axis=1, keepdims=True)
    kin = np.sum(v**2, axis=(1, 2))
    v *= np.sqrt(dim * (n - 1) / kin)[:, None, None]  # T = 1 exactly, zero momentum
    g = np.linalg.norm(v[:, 0] - v[:, 1], axis=1)
    g_maxwell = 2.0 * math.gamma((dim + 1) / 2) / math.gamma(dim / 2)  # T = 1
    ratio = (n - 1) / n * g.mean() / g_maxwell
    err = (n - 1) / n * g.std() / math.sqrt(m) / g_maxwell
    assert ob.finite_size_factor(dim, n) == pytest.approx(ratio, abs=4 * err)


@pytest.mark.parametrize(("dim", "rc", "eps"), [(3, 1.07, 0.3), (3, 1.5, 2.0), (2, 1.2, 1.0)])
@pytest.mark.parametrize("measure", ["flux", "maxwell"])
def test_bound_fraction_against_monte_carlo_collisions(dim, rc, eps, measure):
    rng = np.random.default_rng(3)
    m, T = 400000, 1.0
    E = eps * T
    g = np.linalg.norm(rng.normal(0, math.sqrt(T), (m, dim)) -
                       rng.normal(0, math.sqrt(T), (m, dim)), axis=1)
    u = rng.random(m)
    b = np.sqrt(u) if dim == 3 else u  # density (D - 1) b^(D - 2) on [0, 1]
    vcrit = 2 * math.sqrt(E) / np.sqrt(1 - b**2 / rc**2)
    w = g if measure == "flux" else np.ones(m)
    bound = (g < vcrit).astype(float)
    p = np.sum(w * bound) / np.sum(w)
    err = np.sqrt(np.sum(w**2 * (bound - p) ** 2)) / np.sum(w)
    assert ob.bound_fraction(eps, rc, dim, measure) == pytest.approx(p, abs=4 * err + 1e-4)


def test_bound_fraction_limits():
    assert ob.bound_fraction(0.0, 1.1, 3) == 0.0
    assert ob.bound_fraction(60.0, 1.1, 3) == pytest.approx(1.0, abs=1e-12)
    e = np.array([0.1, 0.5, 1.0, 3.0])
    p = ob.bound_fraction(e, 1.1, 3)
    assert np.all(np.diff(p) > 0)
    assert np.all(ob.bound_fraction(e, 1.1, 3, "maxwell") > p)  # slow pairs weigh more


def test_free_cooling_law_against_ode():
    N, D, E, nu1, T0 = 500, 3, 0.05, 1.3, 2.0
    rhs = lambda t, T: [-N * nu1 * np.sqrt(T[0]) * E / (D * (N - 1))]
    t = np.linspace(0, 20, 11)
    sol = solve_ivp(rhs, (0, 20), [T0], t_eval=t, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(ob.free_cooling_temperature(t, T0, nu1, E, D, N), sol.y[0],
                               rtol=1e-8)


def test_mean_free_path_formula_is_1_over_sqrt2_n_cross_section():
    for dim, cross in ((2, 2.0), (3, math.pi)):
        assert ob.mean_free_path(dim, 0.1) == pytest.approx(1 / (math.sqrt(2) * 0.1 * cross))
