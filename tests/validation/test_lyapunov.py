"""Lyapunov spectra of dilute hard disks against the literature; wet spectra's identities.

Sources: Dellago, Posch, Hoover, PRE 53, 1485 (1996) (tangent dynamics, 2D + 2 vanishing
exponents for periodic hard disks); van Beijeren, Dorfman, Posch, Dellago, PRE 56, 5272
(1997): h_KS / (N nu) = -A ln(n sigma^2) + B for dilute hard disks with A = 1/2 and a
simulated B near 0.68 (the paper under test quotes 0.679), nu the collision frequency per
particle.  Our N = 36 is small: the allowance 0.1 on B covers the finite-N shift (N = 16
gives B = 0.66 at n sigma^2 = 0.064, see docs/tangent.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.sim.initial import random_state
from wetgas.sim.tangent import lyapunov_spectrum

pytestmark = pytest.mark.slow


def test_dry_hard_disks_ks_entropy_density_expansion():
    ns, hs, es = [], [], []
    for phi in (0.01, 0.03, 0.09):
        st = random_state(2, 36, phi, seed=11)
        r = lyapunov_spectrum(st, collisions=20000, transient=2000, blocks=10)
        ns.append(r.density)
        hs.append(r.h_per_collision)
        es.append(r.h_per_collision_error)
        assert np.all(np.abs(r.pair_sums()) < r.errors[:72] + r.errors[::-1][:72])
        assert int(np.sum(np.abs(r.exponents) < 0.02 * r.exponents[0])) == 6
    x = -np.log(ns)
    w = 1.0 / np.asarray(es) ** 2
    (A, B), cov = np.polyfit(x, hs, 1, w=np.sqrt(w), cov="unscaled")
    sA, sB = np.sqrt(np.diag(cov))
    print(f"dry N=36: n={ns}, h/(N nu)={hs} +- {es}; A={A:.4f}+-{sA:.4f}, B={B:.4f}+-{sB:.4f}")
    assert abs(A - 0.5) < 3 * sA + 0.05
    assert abs(B - 0.68) < 3 * sB + 0.1


def test_wet_square_well_without_thermostat_is_symplectic():
    """Elastic cores + constant-loss ruptures: every map has det 1 and is symplectic, so
    the spectrum pairs and sums to zero even though the gas cools."""
    st = random_state(2, 16, 0.05, seed=12, rcrit=1.1)
    r = lyapunov_spectrum(st, model="squarewell", eloss=0.003, rcrit=1.1, collisions=3000,
                          transient=400, blocks=4)
    assert r.counts["rupture"] > 50 and r.counts["reflection"] > 5
    assert r.temperature[1] < r.temperature[0]
    assert np.isfinite(r.h_per_encounter_error)
    assert abs(r.exponents.sum()) < 1e-8 * r.exponents[0]
    assert np.all(np.abs(r.pair_sums()) < r.errors[:32] + r.errors[::-1][:32])
