"""The run driver: files on schedule, bitwise resume, Ctrl-C, initial states from files."""

from __future__ import annotations

import json
import os
import shutil
import signal

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.io.checkpoint import (
    CheckpointCorruptError,
    CheckpointMismatchError,
    read_checkpoint,
    write_checkpoint,
)
from wetgas.io.h5md import H5MDWriter, read_h5md
from wetgas.models.bridge import BridgeModel
from wetgas.runs import simulate as driver
from wetgas.runs.config import RunConfig, parse_config
from wetgas.runs.simulate import RunFiles, RunInterrupted, load_initial, run_config
from wetgas.sim.engine import SUMMARY_KEYS, Simulation, staircase
from wetgas.sim.quick import run_simulation

pytestmark = pytest.mark.usefixtures("warm_engine")

WALL_KEYS = {"wall_s", "collisions_per_s", "events_per_s"}


def make(outdir=None, traj=0, ckpt=0, formats=("h5md",), **over):
    base = dict(dim=3, n=64, phi=0.1, model="minimal", eloss=0.5, rcrit=1.1,
                temperature=1.0, warmup_collisions=200, collisions=1500, seed=3)
    base.update(over)
    if outdir is not None:
        base["output"] = {"dir": str(outdir), "trajectory_every": traj,
                          "checkpoint_every": ckpt, "formats": list(formats)}
    return RunConfig.from_dict(base)


def physics(summary):
    return {k: v for k, v in summary.items() if k not in WALL_KEYS}


def assert_same_trajectory(pa, pb):
    a, b = read_h5md(pa), read_h5md(pb)
    assert a.step.tolist() == b.step.tolist()
    for name in ("time", "position", "velocity", "box"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert all(np.array_equal(x, y) for x, y in zip(a.bonds, b.bonds, strict=True))
    assert all(np.array_equal(x, y) for x, y in zip(a.bond_step, b.bond_step, strict=True))
    assert a.observables.keys() == b.observables.keys()
    for k in a.observables:
        assert a.observables[k].tobytes() == b.observables[k].tobytes(), k


def final_state(outdir):
    st = read_checkpoint(RunFiles(outdir).checkpoint)
    info = st.params.pop("driver")
    return st, info


def assert_same_final_state(da, db):
    (a, _), (b, _) = final_state(da), final_state(db)
    assert a.equal(b)


# -- no files: the same run as the engine's own run_simulation -------------------------------
def test_without_output_it_is_the_engines_run_simulation():
    cfg = make()
    got = run_config(cfg)
    assert tuple(got) == SUMMARY_KEYS
    ref = run_simulation(**cfg.run_kwargs())  # independent driver code: the engine's own
    assert physics(got) == physics(ref)
    assert got["collisions"] == 1500 and got["captures"] > 0 and got["ruptures"] > 0


# -- files on schedule ---------------------------------------------------------------------
def test_files_on_schedule_and_ledger_from_the_files(tmp_path):
    out = tmp_path / "run"
    cfg = make(out, traj=300, ckpt=400, formats=("h5md", "xyz", "gsd"), dim=2,
               model="extended", steps=3, warmup_collisions=100, collisions=1000)
    files = RunFiles(out)
    seen = set()

    def progress(info):
        if files.checkpoint.exists():
            seen.add(read_checkpoint(files.checkpoint).counter("collisions"))

    summary = run_config(cfg, progress=progress)
    # checkpoints at absolute multiples of 400 collisions, and the final one
    assert seen == {400, 800, 1100}
    assert json.loads(files.summary.read_text()) == summary
    assert parse_config(files.config.read_text()) == cfg
    tr = read_h5md(files.h5md)
    # start of the measurement, every 300 measured collisions, the end
    assert tr.step.tolist() == [100, 400, 700, 1000, 1100]
    assert tr.parameters["config_hash"] == cfg.config_hash()
    st, info = final_state(out)
    assert info["phase"] == "done" and info["exact"]
    assert st.counter("collisions") == 1100
    assert tr.position[-1].tobytes() == st.pos.tobytes()
    assert tr.velocity[-1].tobytes() == st.vel.tobytes()
    # energy ledger rebuilt from the stored arrays: kinetic from the velocities, bridge
    # potential from the staircase regions (the step heights crossed outward)
    kin = 0.5 * np.einsum("fij,fij->f", tr.velocity, tr.velocity)
    _, dE = staircase(BridgeModel("extended", cfg.rcrit), cfg.steps, cfg.eloss)
    ucum = np.concatenate([[0.0], np.cumsum(dE)])
    pot = np.array([ucum[s].sum() for s in tr.bond_step])
    total = kin + pot + tr.observables["dissipated"]
    assert np.all(np.abs(total - total[0]) <= 1e-12 * total[0])
    assert np.array_equal(tr.observables["bound_pairs"], [len(b) for b in tr.bonds])
    assert sum(len(b) for b in tr.bonds) > 0 and any(np.any(s > 0) for s in tr.bond_step)
    # exports: five frames each
    text = files.xyz.read_text().splitlines()
    assert sum(1 for line in text if line.startswith("Lattice=")) == 5
    import gsd.hoomd

    with gsd.hoomd.open(files.gsd, "r") as g:
        assert len(g) == 5
        assert g[-1].configuration.step == 1100


# -- resume --------------------------------------------------------------------------------
def stop_at(collisions, how):
    def progress(info):
        if info["collisions"] >= collisions:
            if how == "raise":
                raise KeyboardInterrupt
            return True
        return False

    return progress


@pytest.mark.parametrize("over, chunk, at, how, phase", [
    (dict(thermostat=True), None, 900, "raise", "measure"),   # thermostat: chunk = N
    (dict(model="extended", steps=4, dim=2), 150, 120, "return", "warmup"),
    (dict(model="dry", restitution=0.9), 250, 1500, "raise", "measure"),
])
def test_interrupted_and_resumed_run_is_bitwise_the_uninterrupted_one(tmp_path, over, chunk,
                                                                      at, how, phase):
    full = run_config(make(tmp_path / "full", traj=250, ckpt=400, **over), chunk=chunk)
    cfg = make(tmp_path / "part", traj=250, ckpt=400, **over)
    with pytest.raises(RunInterrupted) as ri:
        run_config(cfg, progress=stop_at(at, how), chunk=chunk)
    exc = ri.value
    assert exc.phase == phase and exc.exact and exc.collisions >= at
    assert exc.checkpoint == RunFiles(cfg.output.dir).checkpoint and exc.checkpoint.exists()
    assert "--resume" in str(exc) and str(cfg.output.dir) in str(exc)
    assert not RunFiles(cfg.output.dir).summary.exists()
    resumed = run_config(cfg, resume=True, chunk=chunk)
    assert physics(resumed) == physics(full)
    assert_same_trajectory(tmp_path / "full" / "trajectory.h5md",
                           tmp_path / "part" / "trajectory.h5md")
    assert_same_final_state(tmp_path / "full", tmp_path / "part")


def test_resume_after_a_crash_drops_the_frames_past_the_checkpoint(tmp_path):
    full = run_config(make(tmp_path / "full", traj=200, ckpt=500, collisions=1400))
    cfg = make(tmp_path / "part", traj=200, ckpt=500, collisions=1400)
    files = RunFiles(cfg.output.dir)
    saved = tmp_path / "old.ckpt.npz"

    def progress(info):  # keep the checkpoint at collision 500 aside
        if files.checkpoint.exists() and not saved.exists():
            shutil.copy(files.checkpoint, saved)

    run_config(cfg, progress=progress)
    # "crash": the run went on to the end, but only the checkpoint at 500 survived
    assert read_checkpoint(saved).counter("collisions") == 500
    shutil.copy(saved, files.checkpoint)
    files.summary.unlink()
    assert read_h5md(files.h5md).step[-1] == 1600
    resumed = run_config(cfg, resume=True)
    assert physics(resumed) == physics(full)
    assert_same_trajectory(tmp_path / "full" / "trajectory.h5md", files.h5md)
    assert_same_final_state(tmp_path / "full", tmp_path / "part")


def test_resume_of_a_finished_run_and_of_an_empty_directory(tmp_path):
    cfg = make(tmp_path / "a", traj=500, ckpt=0, collisions=1000)
    first = run_config(cfg)
    frames = read_h5md(RunFiles(cfg.output.dir).h5md).step.tolist()
    again = run_config(cfg, resume=True)
    assert physics(again) == physics(first)
    assert read_h5md(RunFiles(cfg.output.dir).h5md).step.tolist() == frames
    fresh = run_config(make(tmp_path / "b", traj=500, ckpt=0, collisions=1000), resume=True)
    assert physics(fresh) == physics(first)  # no checkpoint: the run from the start


@pytest.mark.skipif(signal.getsignal(signal.SIGINT) is not signal.default_int_handler,
                    reason="SIGINT is not Python's default handler here")
def test_ctrl_c_stops_at_a_synchronisation_point_and_resumes_bitwise(tmp_path):
    over = dict(dim=2, model="minimal", warmup_collisions=0, collisions=1200)
    full = run_config(make(tmp_path / "full", traj=300, **over), chunk=100)
    cfg = make(tmp_path / "part", traj=300, **over)
    sent = []

    def progress(info):
        if info["collisions"] >= 500 and not sent:
            sent.append(info["collisions"])
            os.kill(os.getpid(), signal.SIGINT)  # a real Ctrl-C

    with pytest.raises(RunInterrupted) as ri:
        run_config(cfg, progress=progress, chunk=100)
    assert ri.value.exact and ri.value.collisions == sent[0]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    resumed = run_config(cfg, resume=True, chunk=100)
    assert physics(resumed) == physics(full)
    assert_same_trajectory(tmp_path / "full" / "trajectory.h5md",
                           tmp_path / "part" / "trajectory.h5md")


def test_interrupt_inside_the_engine_is_checkpointed_and_flagged(tmp_path, monkeypatch):
    """A second Ctrl-C lands inside the engine: the engine stops between synchronisation
    points; the driver still checkpoints, says the resumed run is not bitwise, resumes."""

    class Hard(Simulation):
        calls = 0

        def run(self, collisions=None, time=None, **kw):
            Hard.calls += 1
            if Hard.calls == 3:  # stop half-way through the segment, as the engine does
                super().run(collisions=max(1, (collisions or 2) // 2), **kw)
                self.interrupted = True
                return "interrupted"
            return super().run(collisions=collisions, time=time, **kw)

    cfg = make(tmp_path / "run", traj=300, ckpt=300)
    monkeypatch.setattr(driver, "Simulation", Hard)
    with pytest.raises(RunInterrupted) as ri:
        run_config(cfg)
    assert not ri.value.exact and "not bitwise" in str(ri.value)
    st, info = final_state(cfg.output.dir)
    assert not info["exact"] and st.counter("collisions") == ri.value.collisions
    summary = run_config(cfg, resume=True)
    assert summary["collisions"] == cfg.collisions
    assert summary["energy_ledger_error"] < 1e-12
    _, info = final_state(cfg.output.dir)
    assert info["phase"] == "done" and not info["exact"]
    steps = read_h5md(RunFiles(cfg.output.dir).h5md).step
    assert np.all(np.diff(steps) > 0) and steps[-1] == 1700


def test_resume_refuses_mismatch_corruption_and_a_changed_schedule(tmp_path):
    cfg = make(tmp_path / "run", traj=300, ckpt=300, collisions=600)
    with pytest.raises(RunInterrupted):
        run_config(cfg, progress=stop_at(500, "raise"))
    with pytest.raises(CheckpointMismatchError, match="config_hash"):
        run_config(make(tmp_path / "run", traj=300, ckpt=300, collisions=600, seed=4),
                   resume=True)
    with pytest.raises(ParameterError, match="output.trajectory_every") as e:
        run_config(make(tmp_path / "run", traj=200, ckpt=300, collisions=600), resume=True)
    assert e.value.name == "output.trajectory_every"
    with pytest.raises(ParameterError, match="chunk"):
        run_config(cfg, resume=True, chunk=64)
    with pytest.raises(ParameterError) as e:
        run_config(cfg)  # a fresh run would overwrite the interrupted one
    assert e.value.name == "output.dir"
    with pytest.raises(ParameterError) as e:
        run_config(make(), resume=True)
    assert e.value.name == "output.dir"
    ck = RunFiles(cfg.output.dir).checkpoint
    raw = bytearray(ck.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    ck.write_bytes(bytes(raw))
    with pytest.raises(CheckpointCorruptError):
        run_config(cfg, resume=True)


# -- initial states from files ---------------------------------------------------------------
def test_start_from_a_trajectory_frame_or_a_checkpoint(tmp_path):
    over = dict(dim=2, warmup_collisions=0, collisions=600)
    run_config(make(tmp_path / "a", traj=300, **over))
    a = read_h5md(tmp_path / "a" / "trajectory.h5md")
    a_state, _ = final_state(tmp_path / "a")
    assert len(a.bonds[-1]) > 0
    b_cfg = make(tmp_path / "b", traj=300, **over)
    run_config(b_cfg, initial=tmp_path / "a" / "trajectory.h5md")
    b = read_h5md(tmp_path / "b" / "trajectory.h5md")
    assert b.step[0] == 0 and b.time[0] == 0.0  # a new run
    assert b.position[0].tobytes() == a.position[-1].tobytes()
    assert b.velocity[0].tobytes() == a.velocity[-1].tobytes()
    assert np.array_equal(b.bonds[0], a.bonds[-1])
    assert b.parameters["initial_file"].endswith("trajectory.h5md")
    c_cfg = make(tmp_path / "c", traj=300, **over)
    run_config(c_cfg, initial=tmp_path / "a" / "checkpoint.ckpt.npz")
    c = read_h5md(tmp_path / "c" / "trajectory.h5md")
    assert c.position[0].tobytes() == a_state.pos.tobytes()
    assert np.array_equal(c.bonds[0], a_state.bonds)
    # a checkpoint also carries the pending first-arrival flags (a trajectory does not);
    # one bridge is marked pending so that the flag's round trip is seen whatever the run
    p_state = read_checkpoint(RunFiles(tmp_path / "a").checkpoint)
    p_state.bond_pending[0] = not p_state.bond_pending[0]
    write_checkpoint(tmp_path / "p.ckpt.npz", p_state)
    s = load_initial(tmp_path / "p.ckpt.npz", c_cfg)
    assert np.array_equal(s.bond_pending, p_state.bond_pending)
    assert not np.array_equal(s.bond_pending, a_state.bond_pending)
    # on resume the initial state must be the one the run started from
    with pytest.raises(ParameterError) as e:
        run_config(b_cfg, resume=True, initial=tmp_path / "p.ckpt.npz")
    assert e.value.name == "initial"
    # dry: the bridges of the file are dropped
    d = load_initial(tmp_path / "a" / "trajectory.h5md", make(**{**over, "model": "dry"}))
    assert len(d.bonds) == 0


def write_frame(path, pos, box):
    pos = np.asarray(pos, float)
    with H5MDWriter(path, n=len(pos), dim=pos.shape[1], box=box) as w:
        w.append(step=0, pos=pos, vel=np.zeros_like(pos), time=0.0)


def test_bad_initial_files_name_the_parameter(tmp_path):
    cfg = make(dim=2, n=16, phi=0.1)
    L = cfg.box_length
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(4), np.arange(4), indexing="ij"), -1).reshape(-1, 2)
    pos = (grid + 0.5) * (L / 4) + 0.01 * rng.random((16, 2))
    pos[7] = pos[3] + [0.6, 0.0]  # cores of 3 and 7 overlap by 0.4
    write_frame(tmp_path / "overlap.h5md", pos, [L, L])
    with pytest.raises(ParameterError, match="particles 3 and 7 overlap") as e:
        run_config(cfg, initial=tmp_path / "overlap.h5md")
    assert e.value.name == "initial"
    write_frame(tmp_path / "small.h5md", pos[:15], [L, L])
    with pytest.raises(ParameterError) as e:
        load_initial(tmp_path / "small.h5md", cfg)
    assert e.value.name == "n"
    write_frame(tmp_path / "box.h5md", (grid + 0.5) * 2.0, [8.0, 8.0])
    with pytest.raises(ParameterError) as e:
        load_initial(tmp_path / "box.h5md", cfg)
    assert e.value.name == "phi"
    (tmp_path / "x.txt").write_text("1 2 3")
    for bad in (tmp_path / "x.txt", tmp_path / "missing.h5md"):
        with pytest.raises(ParameterError) as e:
            load_initial(bad, cfg)
        assert e.value.name == "initial"


# -- a run of given duration, progress, argument checks --------------------------------------
def test_run_of_given_time_and_progress_reports(tmp_path):
    base = make().normalized(include_output=False)
    base.pop("collisions")
    cfg = RunConfig.from_dict({**base, "time": 1.5, "output": {
        "dir": str(tmp_path / "t"), "trajectory_every": 400}})
    reports = []
    summary = run_config(cfg, progress=reports.append)
    st, info = final_state(tmp_path / "t")
    t_mark = info["mark"]["time"]
    assert st.time == pytest.approx(t_mark + 1.5, rel=1e-13)
    assert summary["collision_frequency"] == pytest.approx(
        2 * summary["collisions"] / (cfg.n * 1.5), rel=1e-12)
    phases = [r["phase"] for r in reports]
    assert phases[0] == "warmup" and phases[-1] == "done" and "measure" in phases
    assert phases == sorted(phases, key=["warmup", "measure", "done"].index)
    fr = [r["fraction"] for r in reports if r["phase"] != "warmup"]
    assert all(b >= a for a, b in zip(fr, fr[1:])) and fr[-1] == 1.0
    assert reports[-1]["target_time"] == pytest.approx(t_mark + 1.5)
    assert all(r["eta_s"] is None or r["eta_s"] >= 0 for r in reports)
    # collisions mode: fractions of warm-up + measured collisions
    reports.clear()
    run_config(make(), progress=reports.append)
    assert reports[-1]["fraction"] == 1.0 and reports[-1]["target_collisions"] == 1700


def test_argument_checks():
    with pytest.raises(ParameterError) as e:
        run_config({"dim": 3})
    assert e.value.name == "config"
    with pytest.raises(ParameterError) as e:
        run_config(make(), chunk=0)
    assert e.value.name == "chunk"
    with pytest.raises(ParameterError) as e:  # r_crit = sigma is no event-driven bridge
        run_config(make(rcrit=1.0))
    assert e.value.name == "rcrit"
