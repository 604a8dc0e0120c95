"""Lyapunov spectra of dilute hard disks against the literature; wet spectra's identities.

Sources: Dellago, Posch, Hoover, PRE 53, 1485 (1996) (tangent dynamics, 2D + 2 vanishing
exponents for periodic hard disks); van Beijeren, Dorfman, Posch, Dellago, PRE 56, 5272
(1997): h_KS / (N nu) = -A ln(n sigma^2) + B for dilute hard disks with A = 1/2 and a
simulated B near 0.68 (the paper under test quotes 0.679), nu the collision frequency per
particle.  A two-parameter fit of A and B over n sigma^2 = 0.013-0.11 absorbs the
O(n sigma^2) term into A and comes out low in B (0.62-0.63); with the exact A = 1/2 and
a linear term, B0 + c n sigma^2, it is 0.669 +- 0.004 at N = 36 and 0.678 +- 0.002 at
N = 100 (docs/tangent.md, `benchmarks/lyapunov_dry_n.py`).  That N study also bounds the
finite-N shift of B at n sigma^2 = 0.038: +0.01 from N = 36 to N >= 64, flat beyond,
hence the allowance 0.02 on B0 (that shift plus the literature's two digits).
"""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import lyapunov_spectrum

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
    # the exact A = 1/2 and the next term of the density expansion
    z = np.asarray(hs) - 0.5 * x
    (c, B0), cov = np.polyfit(np.asarray(ns), z, 1, w=np.sqrt(w), cov="unscaled")
    sB0 = np.sqrt(cov[1, 1])
    print(f"A = 1/2: B0={B0:.4f}+-{sB0:.4f}, c={c:.3f}")
    assert abs(B0 - 0.68) < 3 * sB0 + 0.02


def test_wet_square_well_without_thermostat_is_symplectic():
    """Elastic cores + constant-loss ruptures: every map has det 1 and is symplectic, so
    the spectrum pairs and sums to zero even though the gas cools.  A short fixed interval:
    the adaptive one lets the contracting half carry ~1e-6 lambda_1 of round-off."""
    st = random_state(2, 16, 0.05, seed=12, rcrit=1.1)
    r = lyapunov_spectrum(st, model="squarewell", eloss=0.003, rcrit=1.1, collisions=3000,
                          transient=400, blocks=4, reortho_every=4)
    # every kind of bridge event is linearised (the trajectory since issue 10 has 5
    # reflections; the test asks that there are some, not how many)
    assert r.counts["rupture"] > 50 and r.counts["reflection"] > 0
    assert r.temperature[1] < r.temperature[0]
    assert np.isfinite(r.h_per_encounter_error)
    assert abs(r.exponents.sum()) < 1e-8 * r.exponents[0]
    assert np.all(np.abs(r.pair_sums()) < r.errors[:32] + r.errors[::-1][:32])


def test_dry_hard_spheres_leading_coefficient_is_one():
    # 3-D: h_KS/(N nu) = A ln(1/(n sigma^3)) + B + c n sigma^3 with the exact A = (D-1)/2
    # = 1 (van Beijeren et al. 1997; wetgas.theory.kse gives the same A); the linear term
    # is needed over n sigma^3 = 0.003-0.1 (without it A comes out 0.97 with chi^2 = 95 at
    # N = 64, docs/tangent.md); 2D + 2 = 8 exponents vanish
    from wetgas.sim.observables import packing_fraction

    ns, hs, es = [], [], []
    for d in (0.003, 0.01, 0.03, 0.1):
        st = random_state(3, 27, packing_fraction(3, d), seed=11)
        r = lyapunov_spectrum(st, collisions=10000, transient=1000, blocks=10)
        ns.append(r.density)
        hs.append(r.h_per_collision)
        es.append(r.h_per_collision_error)
        assert int(np.sum(np.abs(r.exponents) < 0.02 * r.exponents[0])) == 8
    x = np.asarray(ns)
    w = 1.0 / np.asarray(es) ** 2
    X = np.c_[np.log(1.0 / x), np.ones_like(x), x]
    cov = np.linalg.inv(X.T @ (X * w[:, None]))
    A, B, c = cov @ (X.T @ (w * np.asarray(hs)))
    sA = np.sqrt(cov[0, 0])
    print(f"dry 3-D N=27: h/(N nu)={hs}; A={A:.4f}+-{sA:.4f}, B={B:.4f}, c={c:.3f}")
    assert abs(A - 1.0) < 3 * sA + 0.02
