"""Shared fixtures.

``warm_engine`` (session scope, not autouse): request it in tests that run the EDMD
engine, so the numba kernels are compiled -- or loaded from the on-disk cache of
``wetgas._jit`` -- once per session, before the first timed or small test, instead of
inside whichever test happens to come first.
"""

from __future__ import annotations

import time

import pytest


@pytest.fixture(scope="session")
def warm_engine():
    """Run one tiny dry and one tiny wet simulation once per session.

    Returns
    -------
    dict
        ``seconds``: wall time of the warm-up (compilation, or cache load, included);
        ``dry``, ``wet``: the two summaries.
    """
    from wetgas.sim.quick import run_simulation

    t0 = time.perf_counter()
    dry = run_simulation(dim=3, n=32, phi=0.1, model="dry", collisions=100, seed=0)
    wet = run_simulation(dim=2, n=32, phi=0.1, model="extended", steps=2, eloss=0.5,
                         rcrit=1.1, collisions=100, seed=0)
    return {"seconds": time.perf_counter() - t0, "dry": dry, "wet": wet}
