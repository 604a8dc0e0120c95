"""LyapunovRun(on_qr=...): the callback sees every accepted QR, Q R is the old vectors
carried along (checked by an independent replay), and it changes nothing in the run."""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import LyapunovRun, kick_map, propagate_tangent

# one QR per engine piece: reortho_every = chunk, blocks and transient multiples of it
ONE_PER_PIECE = {"collisions": 192, "blocks": 2, "transient": 48, "chunk": 24,
                 "reortho_every": 24}
WET = {"model": "squarewell", "eloss": 0.5, "rcrit": 1.5}


def _state(kw):
    return random_state(2, 12, 0.05, seed=3, rcrit=max(1.0, kw.get("rcrit", 1.0)))


@pytest.mark.parametrize("kw", [{}, WET, {"restitution": 0.9, "k": 7}])
def test_q_r_is_the_replayed_segment(kw):
    kw = {**ONE_PER_PIECE, **kw}
    seen = []
    run = LyapunovRun(_state(kw), on_qr=lambda r, Q, R, t: seen.append((Q, R, t)), **kw)
    pieces = 0
    while not run.finished:
        st, Y, before = run.state, np.array(run.vectors), len(seen)
        run.advance(1)
        assert len(seen) > before  # the piece's QRs (more than one where one was redone)
        Q, R, t = seen[-1]
        assert t == run.state.time  # the last at the piece's end
        assert np.all(np.diff([s[2] for s in seen[before:]]) > 0)
        assert np.array_equal(Q, run.vectors)
        assert np.allclose(np.log(np.abs(np.diag(R))), run.last_log_r, rtol=0, atol=1e-12)
        prod = np.eye(run.k)
        for Qs, Rs, _ in seen[before:]:
            assert Rs.shape == (run.k, run.k) and np.array_equal(Rs, np.triu(Rs))
            assert np.allclose(Qs @ Qs.T, np.eye(run.k), rtol=0, atol=1e-12)
            prod = Rs @ prod
        # independent: the public replay of the logged piece from the previous vectors
        # (A Q_0 = Q_1 R_1, A' Q_1 = Q_2 R_2, ...: the piece maps Y to R_m ... R_1 on Q_m)
        rep = propagate_tangent(st, run.last_log, Y, t, run._R)
        assert rep.max_velocity_mismatch < 1e-9
        assert np.allclose(rep.vectors, prod.T @ Q, rtol=0, atol=1e-10 * np.abs(prod).max())
        pieces += 1
    assert pieces == 10 and len(seen) == run.result().reorthonormalisations

def test_rescale_kick_r_is_kick_times_flow():
    """At a kick the QR's R maps the old vectors to the kicked replayed ones."""
    kw = {**ONE_PER_PIECE, "thermostat": "rescale", "k": 6}
    seen = []
    run = LyapunovRun(_state(kw), on_qr=lambda r, Q, R, t: seen.append((Q, R)), **kw)
    for _ in range(3):
        st, Y = run.state, np.array(run.vectors)
        run.advance(1)
        Q, R = seen[-1]
        rep = propagate_tangent(st, run.last_log, Y, run.state.time)
        vmid = rep.vel - rep.vel.mean(axis=0)  # the kick removes the mean velocity first
        f = np.sqrt(0.5 * np.sum(st.vel ** 2) / (0.5 * np.sum(vmid ** 2)))
        kicked = kick_map(vmid, rep.vectors, f)
        assert np.allclose(kicked, R.T @ Q, rtol=0, atol=1e-10 * np.abs(R).max())


def test_adaptive_every_accepted_qr_and_nothing_changes():
    # (on_qr needs the direct full spectrum: its default there)
    kw = {"collisions": 400, "blocks": 4, "transient": 40, "chunk": 100,
          "full_method": "direct"}
    st = _state(kw)
    times = []
    a = LyapunovRun(st, on_qr=lambda r, Q, R, t: times.append(t), **kw).run().result()
    b = LyapunovRun(st, **kw).run().result()
    assert np.array_equal(a.exponents, b.exponents)
    assert len(times) == a.reorthonormalisations
    assert np.all(np.diff(times) > 0)


def test_bad_callback():
    with pytest.raises(ParameterError, match="on_qr"):
        LyapunovRun(_state({}), on_qr=3)
