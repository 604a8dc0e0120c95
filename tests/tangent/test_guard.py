"""Never a silently wrong spectrum: a QR that would lose more precision than max_spread
allows is undone and its segment replayed in halves.

The checks rest on an exact property of Benettin's method: in exact arithmetic the
accumulated ln |R_jj| do not depend on when the QRs are taken, and without a thermostat
the trajectory does not depend on them either (the engine runs in its own pieces).  So
a long interval and a short one must give the same exponents to round-off; before the
guard the long one lost the contracting exponents (issue 10: N = 2 disks at
n sigma^2 = 0.01, reortho_every = 10 gave h = 0.20 instead of 0.107).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import LyapunovRun, lyapunov_spectrum

WET = {"model": "squarewell", "eloss": 0.5, "rcrit": 1.5}


def _roundoff(r, c=1.0):
    """Bound on an exponent's round-off: a QR whose ln |R_ii| spread over S nats has
    relative errors of about c eps e^S in its R_jj (Householder is backward stable;
    typically c ~ 1, at worst c ~ m, the rows, Higham's Theorem 19.4)."""
    return c * r.reorthonormalisations * 2.2e-16 * math.exp(r.max_spread) / r.time


def _close(r, ref):
    """Same trajectory, different QR schedules.  Direct: the positive half to 1e-9 (its
    columns see at most half the spread), the whole spectrum within the typical
    round-off of the two schedules.  Halves: the columns at the full spread are the
    slow ones of both halves (lambda near 0), so the whole spectrum within the
    worst-case round-off (measured: up to the typical bound, wet case)."""
    if r.full_method == "direct":
        pos = ref.exponents > 1e-3 * ref.exponents[0]
        assert np.allclose(r.exponents[pos], ref.exponents[pos], rtol=1e-9)
        assert r.ks_entropy == pytest.approx(ref.ks_entropy, rel=1e-10)
        c = 1.0
    else:
        c = float(r.exponents.size)
    bound = _roundoff(r, c) + _roundoff(ref, c)
    assert np.max(np.abs(r.exponents - ref.exponents)) <= bound
    assert abs(r.ks_entropy - ref.ks_entropy) <= r.exponents.size * bound


def _paired(r, nsig=3.0):
    """Conjugate pairs within nsig combined block errors (a symplectic flow)."""
    h = r.exponents.size // 2
    err = r.errors[:h] + r.errors[::-1][:h]
    return bool(np.all(np.abs(r.pair_sums()) <= nsig * err + 1e-12))


METHODS = pytest.mark.parametrize("method", ["direct", "halves"])


@METHODS
def test_dilute_pair_with_a_long_interval(method):
    # box edge sqrt(200): a segment of 10 collisions stretches by ~1e45
    st = random_state(2, 2, 0.01 * math.pi / 4, seed=1)
    assert st.box[0] == pytest.approx(math.sqrt(200))
    kw = {"collisions": 3000, "blocks": 5, "transient": 100, "full_method": method}
    r = lyapunov_spectrum(st, reortho_every=10, **kw)
    ref = lyapunov_spectrum(st, reortho_every=1, **kw)
    assert r.redone > 0 and r.max_spread <= 30.0
    lam = r.exponents
    # one expanding, one contracting exponent, six (2 D + 2) zeros: not four spurious
    # +0.023 exponents and h doubled
    assert np.sum(np.abs(lam) > 0.02) == 2 and lam[-1] == pytest.approx(-lam[0], rel=1e-6)
    _close(r, ref)
    assert 0.09 < r.ks_entropy < 0.12  # 0.107 in the longer run


@pytest.mark.parametrize("st, kw", [
    (random_state(2, 16, 0.35, seed=2), {}),                 # dense: n sigma^2 = 0.45
    (random_state(2, 16, 0.1, seed=2, rcrit=1.5), WET),      # wet square well
], ids=["dense", "wet"])
@METHODS
def test_long_interval_equals_short_interval(st, kw, method):
    common = {"collisions": 2000, "blocks": 4, "transient": 200, "full_method": method, **kw}
    r = lyapunov_spectrum(st, reortho_every=400, **common)  # ~100 nats per segment
    ref = lyapunov_spectrum(st, reortho_every=2, **common)
    assert r.redone > 0 and ref.redone == 0
    assert ref.max_spread < 10 and r.max_spread <= 30.0 and r.full_method == method
    _close(r, ref)
    assert _paired(r)  # the contracting half is there (it was lost before the guard)
    assert r.time == ref.time and r.counts == ref.counts  # one and the same trajectory


@METHODS
def test_adaptive_interval_keeps_the_trajectory_and_the_positive_half(method):
    st = random_state(2, 16, 0.05, seed=3)
    common = {"collisions": 1500, "blocks": 3, "transient": 150, "full_method": method}
    r = lyapunov_spectrum(st, **common)
    ref = lyapunov_spectrum(st, reortho_every=2, **common)
    assert r.reorthonormalisations < ref.reorthonormalisations / 4  # the point of it
    _close(r, ref)
    # the engine's trajectory, untouched by the tangent space
    sim = Simulation(st, chunk=10000)  # the driver's default chunk at N = 16
    sim.run(collisions=1650)
    run = LyapunovRun(st, **common).run()
    assert np.array_equal(sim.state().pos, run.state.pos)
    assert np.array_equal(sim.state().vel, run.state.vel)


def test_one_collision_beyond_the_bound_stops_the_run():
    st = random_state(2, 2, 0.01 * math.pi / 4, seed=1)
    with pytest.raises(ParameterError, match="max_spread"):
        lyapunov_spectrum(st, collisions=200, blocks=2, max_spread=3.0)
    with pytest.raises(ParameterError, match="max_spread"):
        lyapunov_spectrum(st, collisions=200, blocks=2, max_spread=40.0)
