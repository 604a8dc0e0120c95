"""Restart through the files: checkpoint + resumed H5MD == the uninterrupted run, bitwise."""

from __future__ import annotations

import numpy as np
import pytest

from wetgas.io.checkpoint import CheckpointMismatchError, read_checkpoint, write_checkpoint
from wetgas.io.h5md import H5MDWriter, read_h5md
from wetgas.runs.config import RunConfig
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state

FRAME = 250  # collisions between frames; also the engine's chunk (synchronisation points)


def config(model):
    extra = {"steps": 6} if model == "extended" else {}
    return RunConfig(dim=3, n=64, phi=0.1, model=model, eloss=0.5, rcrit=1.1,
                     temperature=1.0, collisions=2000, seed=3, **extra)


def simulation(cfg, state):
    return Simulation(state, model=cfg.model, eloss=cfg.eloss, rcrit=cfg.rcrit,
                      steps=cfg.steps or 1, temperature=cfg.temperature, seed=cfg.seed,
                      chunk=FRAME)


def run_frames(sim, writer, frames):
    for _ in range(frames):
        sim.run(collisions=FRAME)
        s = sim.state()
        writer.append(s, observables={"temperature": s.temperature()})


@pytest.mark.parametrize("model", ["minimal", "extended"])
def test_restart_from_files_is_bitwise(tmp_path, model):
    cfg = config(model)
    s0 = random_state(3, cfg.n, cfg.phi, temperature=cfg.temperature, seed=cfg.seed,
                      rcrit=cfg.rcrit)
    box = s0.box
    # uninterrupted: 8 frames
    with H5MDWriter(tmp_path / "full.h5md", n=cfg.n, dim=3, box=box, config=cfg) as w:
        full = simulation(cfg, s0.copy())
        run_frames(full, w, 8)
    # interrupted: frames to 6 with a checkpoint at frame 4, then a "crash"
    ck = tmp_path / "run.ckpt.npz"
    with H5MDWriter(tmp_path / "part.h5md", n=cfg.n, dim=3, box=box, config=cfg) as w:
        sim = simulation(cfg, s0.copy())
        run_frames(sim, w, 4)
        write_checkpoint(ck, sim.state(), config=cfg)
        run_frames(sim, w, 2)
    del sim
    restored = read_checkpoint(ck, expect_config_hash=cfg.config_hash())
    at = restored.counter("collisions")
    assert at == 4 * FRAME
    with H5MDWriter(tmp_path / "part.h5md", n=cfg.n, dim=3, box=box, config=cfg,
                    mode="a", resume_step=at) as w:
        assert w.n_frames == 4
        run_frames(simulation(cfg, restored), w, 4)
    a, b = read_h5md(tmp_path / "full.h5md"), read_h5md(tmp_path / "part.h5md")
    assert a.step.tolist() == b.step.tolist() == [FRAME * k for k in range(1, 9)]
    assert a.time.tobytes() == b.time.tobytes()
    assert a.position.tobytes() == b.position.tobytes()
    assert a.velocity.tobytes() == b.velocity.tobytes()
    assert all(np.array_equal(x, y) for x, y in zip(a.bonds, b.bonds, strict=True))
    assert all(np.array_equal(x, y) for x, y in zip(a.bond_step, b.bond_step, strict=True))
    assert a.observables["temperature"].tobytes() == b.observables["temperature"].tobytes()
    assert sum(len(x) for x in a.bonds) > 0  # the test did exercise bridges
    if model == "extended":
        assert any(np.any(x > 0) for x in a.bond_step)  # and staircase steps
    with pytest.raises(CheckpointMismatchError):
        read_checkpoint(ck, expect_config_hash=config("dry").config_hash())
