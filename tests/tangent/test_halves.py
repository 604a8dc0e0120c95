"""The full spectrum in two halves (full_method='halves'): D N vectors forward, D N by the
adjoint maps.  Same spectrum as the direct QR of all 2 D N vectors on the same
trajectory, the identities of the dynamics from two independent halves, and where the
halves cannot be used."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import LyapunovRun, lyapunov_spectrum

DRY = {}
WET = {"model": "squarewell", "eloss": 0.5, "rcrit": 1.5}
RUN = {"collisions": 3000, "transient": 300, "blocks": 6}


def _state(kw, n=12):
    return random_state(2, n, 0.05, seed=3, rcrit=max(1.0, kw.get("rcrit", 1.0)))


def _pair(kw, run=RUN, n=12):
    st = _state(kw, n)
    return (lyapunov_spectrum(st, full_method="direct", **run, **kw),
            lyapunov_spectrum(st, full_method="halves", **run, **kw))


@pytest.mark.parametrize("kw", [DRY, WET], ids=["dry", "squarewell"])
def test_halves_reproduce_the_direct_spectrum(kw):
    d, h = _pair(kw)
    m = d.exponents.size
    assert h.exponents.shape == (m,)
    # same trajectory: the upper half is one and the same computation up to round-off,
    # the lower half a different one (the adjoint's top half) within the block errors
    assert np.allclose(h.exponents[:m // 2], d.exponents[:m // 2], rtol=0,
                       atol=1e-6 * d.exponents[0])
    err = np.hypot(d.errors, h.errors)
    assert np.all(np.abs(h.exponents - d.exponents) <= err + 1e-12)
    assert h.ks_entropy == pytest.approx(d.ks_entropy, rel=1e-8)
    # half the spread per QR, so about half as many QR steps (each of two half-width QRs)
    assert h.reorthonormalisations < 0.7 * d.reorthonormalisations
    assert h.max_spread <= 30.0 and h.redone == 0


@pytest.mark.parametrize("kw", [DRY, WET], ids=["dry", "squarewell"])
def test_symplectic_pairs_from_two_independent_halves(kw):
    """lambda_i + lambda_{2DN+1-i} = 0: lambda_i from the forward vectors, its partner
    from the adjoint ones; the sum of the spectrum (ln |det|) is 0 to round-off."""
    h = _pair(kw)[1]
    lam = h.exponents
    half = lam.size // 2
    pair_err = h.errors[:half] + h.errors[::-1][:half]
    assert np.all(np.abs(h.pair_sums()) <= pair_err + 1e-9 * lam[0])
    assert abs(lam.sum()) < 1e-6 * lam[0]
    if kw is DRY:  # 2 D + 2 zeros, split over the halves
        assert (np.abs(lam) < 0.02 * lam[0]).sum() == 6


def test_restitution_halves_are_not_mirrors():
    """e = 0.9: the sum of the spectrum is 2 ln(e) x (core collisions per time) to
    round-off although the lower half comes from the adjoint vectors alone (measured:
    6e-13 relative, direct 7e-9 at the same interval: half the spread per QR), so the
    lower half is no mirror of the upper one; the halves agree with the direct QR within
    the block errors."""
    e = 0.9
    run = {"collisions": 600, "blocks": 3, "restitution": e, "reortho_every": 16}
    d, h = _pair(DRY, run, n=16)
    rate = h.collisions / h.time
    assert h.exponents.sum() == pytest.approx(2 * np.log(e) * rate, rel=1e-10)
    assert np.all(np.abs(h.exponents - d.exponents) <= np.hypot(d.errors, h.errors))


def test_halves_vectors_stay_a_basis_and_resume_bitwise():
    """The forward and adjoint vectors stay mutually orthogonal (A^-T maps span(Q)^perp
    onto span(A Q)^perp), and a checkpoint carries both."""
    kw = {"collisions": 400, "blocks": 2, "transient": 40, "chunk": 50}
    st = _state(DRY)
    run = LyapunovRun(st, **kw)
    assert run.halves
    run.advance(200)
    Y = np.array(run.vectors)
    assert np.abs(Y @ Y.T - np.eye(Y.shape[0])).max() < 1e-8
    back = LyapunovRun.from_state_dict(run.state_dict(), **kw)
    assert np.array_equal(back.vectors, run.vectors)
    a, b = back.run().result(), run.run().result()
    assert np.array_equal(a.exponents, b.exponents)
    assert np.array_equal(a.exponents, lyapunov_spectrum(st, **kw).exponents)


def test_where_the_halves_do_not_apply():
    st = _state(DRY)
    short = {"collisions": 40, "blocks": 2}
    for bad in ({"thermostat": "rescale"}, {"thermostat": "andersen"}, {"k": 10},
                {"on_qr": lambda *a: None}):
        with pytest.raises(ParameterError, match="full_method"):
            LyapunovRun(st, full_method="halves", **short, **bad)
        assert not LyapunovRun(st, **short, **bad).halves  # the default: direct there
    with pytest.raises(ParameterError, match="full_method"):
        LyapunovRun(st, full_method="mirror", **short)
    # a checkpoint from before the halves (no full_method recorded) was direct, and
    # resumes so by default (wetgas lyapunov --resume of an old run directory)
    run = LyapunovRun(st, full_method="direct", **short)
    run.advance(20)
    d = run.state_dict()
    cfg = json.loads(d["config_json"])
    del cfg["full_method"]
    d["config_json"] = json.dumps(cfg, sort_keys=True)
    ref = run.run().result().exponents
    for given in ({}, {"full_method": "direct"}):
        back = LyapunovRun.from_state_dict(d, **given, **short)
        assert not back.halves
        assert np.array_equal(back.run().result().exponents, ref)
    with pytest.raises(ParameterError, match="full_method"):
        LyapunovRun.from_state_dict(d, full_method="halves", **short)
    # a new checkpoint records the method: resuming a halves run as direct is refused
    d = LyapunovRun(st, **short).state_dict()
    with pytest.raises(ParameterError, match="full_method"):
        LyapunovRun.from_state_dict(d, full_method="direct", **short)
