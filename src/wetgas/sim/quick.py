"""A quick run of the engine: a random initial state, warm-up, measurement, summary.

:func:`run_simulation` sits above :mod:`wetgas.sim.engine` and :mod:`wetgas.sim.initial`
(which melts its lattice with the engine), so the engine does not import the initialiser
that runs it.  Configured runs with files on schedule are
:func:`wetgas.runs.simulate.run_config`'s.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from wetgas.errors import ParameterError
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state
from wetgas.sim.state import SimState


def run_simulation(dim: int = 3, n: int = 1000, phi: float = 0.05, model: str = "dry",
                   steps: int = 8, eloss: float = 0.0, rcrit: float = 1.0,
                   temperature: float = 1.0, restitution: float = 1.0,
                   thermostat: bool = False, warmup_collisions: int = 0,
                   collisions: int | None = 10000, seed: int = 0, out=None, progress=None,
                   state: SimState | None = None, time: float | None = None,
                   **extra) -> dict:
    """Build a random initial state, run warm-up and measurement, return the summary.

    The run of ``wetgas simulate --dim D --n N --phi PHI ... --json`` without files, by
    driver code of its own (:func:`wetgas.runs.simulate.run_config` is the command's; the
    tests compare the two).  The summary (keys :data:`~wetgas.sim.engine.SUMMARY_KEYS`)
    covers only the measured part after the ``warmup_collisions``; it runs
    ``collisions`` collisions, or for ``time`` if that is given instead.  ``out`` (a
    directory) receives ``summary.json`` and ``final_state.npz`` (the
    :meth:`~wetgas.sim.state.SimState.as_arrays` dict) if given; richer output (H5MD,
    checkpoints) belongs to :mod:`wetgas.io`.  Extra keyword arguments go to
    :class:`~wetgas.sim.engine.Simulation` (``delta``, ``chunk``).
    """
    if state is None:
        state = random_state(dim, n, phi, temperature=temperature, seed=seed,
                             rcrit=rcrit if model != "dry" else 1.0)
    if warmup_collisions < 0:
        raise ParameterError("warmup_collisions", warmup_collisions, ">= 0")
    sim = Simulation(state, model=model, eloss=eloss, rcrit=rcrit, steps=steps,
                     restitution=restitution, thermostat=thermostat,
                     temperature=temperature, seed=seed, **extra)
    if warmup_collisions:
        sim.run(collisions=warmup_collisions, progress=progress)
    sim.mark()
    if time is not None:
        sim.run(time=time, progress=progress)
    else:
        sim.run(collisions=collisions, progress=progress)
    summary = sim.summary()
    if out is not None:
        outdir = Path(out)
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "summary.json").write_text(json.dumps(summary, indent=2))
        np.savez(outdir / "final_state.npz", **sim.state().as_arrays())
    return summary
