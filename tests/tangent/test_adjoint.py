"""The adjoint (inverse-transpose) maps: B^T A = I on real event logs, event by event and
over whole runs, with A from the forward maps (themselves checked against finite
differences of the engine in test_spectrum.py)."""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import propagate_tangent

CASES = [
    (2, {"model": "dry"}),
    (2, {"model": "dry", "restitution": 0.8}),
    (2, {"model": "squarewell", "eloss": 1.0, "rcrit": 1.5}),
    (2, {"model": "extended", "eloss": 0.5, "rcrit": 1.5, "steps": 4, "restitution": 0.9}),
    (3, {"model": "dry", "restitution": 0.9}),
    (3, {"model": "squarewell", "eloss": 0.5, "rcrit": 1.3}),
]


def _log(dim, kw, time):
    st = random_state(dim, 8, 0.15, seed=4, rcrit=max(1.0, kw.get("rcrit", 1.0)))
    sim = Simulation(st, log_events=True, **kw)
    sim.run(time=time)
    return st, sim.event_log(), sim.R if sim.wet else None


def _prefix(log, e):
    return {key: val[:e] for key, val in log.items()}


def _both(st, log, t, R):
    m = 2 * st.dim * st.n
    A = propagate_tangent(st, log, np.eye(m), t, R).vectors.T  # column a = A e_a
    B = propagate_tangent(st, log, np.eye(m), t, R, adjoint=True).vectors.T
    return A, B


@pytest.mark.parametrize("dim, kw", CASES)
def test_adjoint_inverts_every_event(dim, kw):
    st, log, R = _log(dim, kw, 3.0)
    times = np.asarray(log["time"])
    assert len(times) >= 8
    kinds = set()
    for e in range(1, len(times) + 1):
        sub = _prefix(log, e)
        A, B = _both(st, sub, float(times[e - 1]), R)
        scale = np.abs(A).max() * np.abs(B).max()
        assert np.abs(B.T @ A - np.eye(A.shape[0])).max() < 1e-12 * scale, (e, log["kind"][e - 1])
        kinds.add(log["kind"][e - 1])
    if kw["model"] != "dry":
        assert {"capture", "rupture"} <= kinds  # the energy-jump maps are exercised


@pytest.mark.parametrize("dim, kw", [CASES[0], CASES[2], CASES[3]])
def test_adjoint_over_a_segment(dim, kw):
    """Tens of events and free flights (A grown to cond ~1e8): B = A^-T to round-off x
    cond (longer runs only measure the conditioning)."""
    st, log, R = _log(dim, kw, 5.0)
    assert len(log["time"]) > 15
    A, B = _both(st, log, float(log["time"][-1]) + 0.3, R)
    cond = np.linalg.cond(A)
    assert cond > 1e6
    assert np.abs(B.T @ A - np.eye(A.shape[0])).max() < 1e-15 * cond
    assert np.abs(B - np.linalg.inv(A).T).max() < 1e-15 * cond * np.abs(B).max()


def test_transpose_without_inverse_is_caught():
    """The check can fail: the forward map's own transpose is not the adjoint."""
    st, log, R = _log(*CASES[2], 3.0)
    A, B = _both(st, log, float(log["time"][-1]), R)
    assert np.abs(A.T @ A - np.eye(A.shape[0])).max() > 0.1
    assert np.abs(B.T @ A - np.eye(A.shape[0])).max() < 1e-9
