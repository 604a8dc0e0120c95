"""Dry hard spheres/disks: collision frequency and mean free time against the literature.

Sources (see README_edmd.md): L. Lue, J. Chem. Phys. 122, 044513 (2005) (mean free time
0.13031 at n sigma^3 = 0.5, m = sigma = T = 1; DynamO's test tolerance 1 %); Enskog
collision frequency with the Carnahan-Starling (3-D) and Henderson (2-D) contact values;
the finite-N factor of wetgas.sim.observables.finite_size_factor (derived there).
"""

import math

import numpy as np
import pytest

from wetgas.sim import observables as ob
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state


def frequency_blocks(dim, n, phi, seed, collisions, blocks, warmup):
    """Per-particle collision frequency of independent blocks of one run, T = 1."""
    sim = Simulation(random_state(dim, n, phi, temperature=1.0, seed=seed), model="dry")
    sim.run(collisions=warmup)
    out = []
    for _ in range(blocks):
        t0, c0 = sim.time, sim.counters()["collisions"]
        sim.run(collisions=collisions // blocks)
        out.append(2.0 * (sim.counters()["collisions"] - c0) / (n * (sim.time - t0)))
    assert sim.temperature() == pytest.approx(1.0, rel=1e-11)
    return np.array(out)


def mean_err(x):
    return x.mean(), x.std(ddof=1) / math.sqrt(len(x))


def test_mean_free_time_at_n_sigma3_half_lue_2005():
    n_density = 0.5
    phi = ob.packing_fraction(3, n_density)
    nu = frequency_blocks(3, 1000, phi, seed=1, collisions=200_000, blocks=8, warmup=20_000)
    m, e = mean_err(1.0 / nu)
    assert m == pytest.approx(0.13031, rel=0.01)  # DynamO's tolerance
    assert abs(m - 0.13031) < 5 * e + 0.0015 * 0.13031  # 0.15 %: Lue's digits / finite N


@pytest.mark.parametrize(("dim", "n", "phi"), [(2, 36, 0.02), (3, 40, 0.02)])
def test_small_dilute_box_collision_frequency_needs_the_finite_n_factor(dim, n, phi):
    nus = np.concatenate([frequency_blocks(dim, n, phi, seed=s, collisions=80_000, blocks=5,
                                           warmup=2000) for s in (1, 2)])
    m, e = mean_err(nus)
    n_density = ob_number_density(dim, phi)
    enskog = ob.enskog_collision_frequency(dim, n_density, 1.0)
    f = ob.finite_size_factor(dim, n)
    assert m == pytest.approx(enskog * f, abs=4 * e)
    assert abs(m - enskog) > 6 * e  # the plain formula is resolved as wrong at this N


@pytest.mark.slow
@pytest.mark.parametrize(("dim", "phi"), [(2, 0.01), (3, 0.01), (2, 0.05), (3, 0.05)])
def test_dilute_collision_frequency_against_enskog_boltzmann(dim, phi):
    n = 2000
    nus = np.concatenate([frequency_blocks(dim, n, phi, seed=s, collisions=400_000, blocks=4,
                                           warmup=20_000) for s in (1, 2, 3)])
    m, e = mean_err(nus)
    n_density = ob_number_density(dim, phi)
    pred = ob.enskog_collision_frequency(dim, n_density, 1.0) * ob.finite_size_factor(dim, n)
    assert m == pytest.approx(pred, abs=4 * e)
    boltz = ob.boltzmann_collision_frequency(dim, n_density, 1.0)
    assert m / boltz == pytest.approx(ob.contact_value(dim, phi), abs=6 * e / boltz + 2e-3)


def ob_number_density(dim, phi):
    return phi * 2.0**dim * math.gamma(dim / 2 + 1) / math.pi ** (dim / 2)
