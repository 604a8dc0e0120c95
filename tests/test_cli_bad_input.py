"""Every CLI command against a table of bad values: status 2, a message that names what
was typed, no traceback, nothing on stdout, and nothing left that blocks the rerun.

The table covers wrong types, NaN, inf, negatives, huge integers, unwritable and
not-a-directory paths, and truncated files; the commands run in-process (typer's
CliRunner), so the whole table takes seconds.
"""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from wetgas.cli.main import app

pytestmark = pytest.mark.usefixtures("warm_engine")

runner = CliRunner()
HUGE = "100000000000000000000000"
SIM = ["simulate", "--dim", 2, "--n", 64, "--phi", 0.05, "--model", "minimal",
       "--eloss", 0.1, "--rcrit", 1.1, "--temperature", 1, "--collisions", 300, "--seed", 1]
KSE = ["theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.1, "--accuracy", "fast"]
KAC = KSE + ["--stretching", "kac", "--kac-n", 4, "--kac-collisions", 1000]
KINETIC = KSE + ["--stretching", "kinetic", "--density", 0.01, "--kac-n", 4,
                 "--kac-collisions", 1000]
VCRIT = ["theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", 0.5]
LYAP = ["lyapunov", "--dim", 2, "--n", 16, "--phi", 0.05, "--model", "dry",
        "--temperature", 1, "--transient", 50, "--collisions", 200, "--seed", 1]
TRANS = ["transport", "--dim", 2, "--n", 32, "--density", 0.05, "--model", "dry",
         "--temperature", 1, "--collisions", 500, "--lags", 5, "--seed", 1]
ENSEMBLE = ["ensemble", "--dim", 2, "--n", 64, "--phi", 0.05, "--model", "dry",
            "--temperature", 1, "--collisions", 500, "--seed", 1]
THEORY_T = ["theory", "transport", "--dim", 2, "--eps", 0.1]
KIN_T = THEORY_T + ["--kinetic", "--density", 0.05, "--kinetic-n", 8,
                    "--kinetic-collisions", 1000]
BIG_N = 1_000_000_000  # no machine holds it: refused at once, before any allocation


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def set_flag(base, flag, value):
    """``base`` with ``flag`` set to ``value`` (replaced if present, else appended)."""
    args = list(base)
    if flag in args:
        args[args.index(flag) + 1] = value
    else:
        args += [flag, value]
    return args


def assert_refused(res, *named):
    """Status 2, no traceback, nothing on stdout, and the message names ``named``."""
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    assert "Traceback" not in res.output
    assert res.stdout == ""
    for text in named:
        assert str(text) in res.stderr, (text, res.stderr)


SIM_DRY = [a for a in SIM if a not in ("--eloss", 0.1, "--rcrit", 1.1)]
SIM_DRY[SIM_DRY.index("minimal")] = "dry"
LYAP_WET = [*LYAP[:LYAP.index("dry")], "minimal", "--eloss", 0.1, "--rcrit", 1.1,
            *LYAP[LYAP.index("dry") + 1:]]


# -- numbers: the flag (and the value) named in the message ------------------------------
NUMBERS = [
    # wrong types: click refuses them, naming the option
    (KSE, "--eps", "abc"), (KSE, "--dim", "2.5"), (SIM, "--n", "many"),
    (SIM, "--phi", "x"), (VCRIT, "--b", "half"),
    # NaN, inf, negative
    (KSE, "--eps", "nan"), (KSE, "--eps", "inf"), (KSE, "--eps", -1),
    (KSE, "--rcrit", "inf"), (KSE, "--density", "nan"), (KSE, "--density", -0.1),
    (KSE, "--density", 5), (KSE, "--c-eps", -1), (KSE, "--dim", -3),
    (VCRIT, "--rcrit", "nan"), (VCRIT, "--b", "inf"), (VCRIT, "--b", -0.5),
    (["theory", "pair"], "--dim", -1),
    (SIM, "--phi", "nan"), (SIM, "--phi", "inf"), (SIM, "--phi", -0.1),
    (SIM, "--density", "inf"), (SIM, "--eloss", "nan"), (SIM, "--eloss", -0.1),
    (SIM, "--rcrit", "inf"), (SIM, "--rcrit", 1000), (SIM, "--temperature", 0),
    (SIM, "--temperature", "-inf"), (SIM, "--restitution", "nan"),
    (SIM, "--elastic-speed", "inf"), (SIM, "--n", -5), (SIM, "--seed", -1),
    # huge integers
    (SIM, "--collisions", HUGE), (SIM, "--warmup-collisions", HUGE), (SIM, "--n", HUGE),
    (SIM, "--seed", HUGE), (KSE, "--dim", HUGE),
    # choices
    (KSE, "--convention", "newest"), (KSE, "--accuracy", "perfect"),
    (KSE, "--stretching", "exact"), (KAC, "--dim", 4), (KAC, "--kac-n", 2),
    (KAC, "--kac-collisions", 10), (KAC, "--seed", -1), (KAC, "--kac-n", HUGE),
    (KAC, "--kac-collisions", HUGE), (KAC, "--seed", HUGE), (KAC, "--kac-collisions", "nan"),
    (SIM, "--model", "wet"),
    (SIM, "--thermostat", "nose-hoover"), (SIM, "--formats", "pdb"),
    # issue 19: the new commands bounded like the run layer (a traceback, or minutes of
    # full CPU, before) and their memory checked before anything is allocated
    (ENSEMBLE, "--collisions", HUGE), (ENSEMBLE, "--warmup-collisions", HUGE),
    (ENSEMBLE, "--seed", HUGE), (ENSEMBLE, "--blocks", 1_000_000),
    (ENSEMBLE, "--blocks", 501), (ENSEMBLE, "--n", BIG_N), (ENSEMBLE, "--collisions", 10**14),
    (LYAP, "--n", BIG_N), (LYAP_WET, "--n", BIG_N),
    (set_flag(LYAP, "--n", 200_000), "--k", 200_000),
    # flags that cannot act are refused, not ignored
    (ENSEMBLE, "--steps", 3), (set_flag(ENSEMBLE, "--model", "minimal"), "--steps", 3),
    (ENSEMBLE, "--eloss", 0.2), (ENSEMBLE, "--rcrit", 1.1),
    (SIM_DRY, "--eloss", 0.2), (SIM_DRY, "--rcrit", 1.1),
    (LYAP, "--eloss", 0.2), (LYAP, "--rcrit", 1.1),
    (LYAP, "--checkpoint-every", 100), (LYAP, "--checkpoint-seconds", 5),
    (KSE, "--kac-n", 5), (KSE, "--kac-collisions", 5000), (KSE, "--seed", 3),
    # issue 16: the kinetic prediction
    (KSE, "--thermostat", "rescale"), (KAC, "--thermostat", "none"),
    (KINETIC, "--thermostat", "andersen"), (KINETIC, "--dim", 4),
    (KINETIC, "--model", "extended"), (KINETIC, "--rcrit", 1.0),
    (KINETIC, "--kac-n", 2), (KINETIC, "--kac-collisions", HUGE), (KINETIC, "--seed", HUGE),
    (KINETIC, "--density", 0.2), (KINETIC, "--density", 1e-4),
    (KINETIC, "--clusters", "ring"), (KAC, "--clusters", "compact"),
    # issue 17: the kinetic self-diffusion (theory transport --kinetic)
    (THEORY_T, "--kinetic-n", 8), (THEORY_T, "--kinetic-collisions", 5000),
    (THEORY_T, "--seed", 3), (KIN_T, "--dim", 4), (KIN_T, "--model", "extended"),
    (KIN_T, "--rcrit", 1.0), (KIN_T, "--density", 0.5), (KIN_T, "--density", "nan"),
    (KIN_T, "--kinetic-n", 2), (KIN_T, "--kinetic-n", HUGE),
    (KIN_T, "--kinetic-collisions", 10), (KIN_T, "--kinetic-collisions", HUGE),
    (KIN_T, "--seed", HUGE), (KIN_T, "--seed", -1),
]


@pytest.mark.parametrize("base, flag, value", NUMBERS,
                         ids=[f"{b[0]}-{b[1] if b[0] == 'theory' else ''}{f}={v}"
                              for b, f, v in NUMBERS])
def test_bad_number_names_the_flag(base, flag, value, tmp_path):
    args = set_flag(base, flag, value)
    if flag == "--formats":
        args += ["--out", tmp_path / "run"]
    res = invoke(*args)
    assert_refused(res, flag)


def test_kinetic_diffusion_needs_a_density_and_its_switch_needs_it():
    # --kinetic predicts D at one state; --no-shadow is a switch of the Kac run only
    assert_refused(invoke(*THEORY_T, "--kinetic"), "--density")
    assert_refused(invoke(*THEORY_T, "--no-shadow"), "--no-shadow", "--kinetic")


@pytest.mark.parametrize("flag, value", [("--trajectory-every", 10),
                                         ("--checkpoint-every", 100),
                                         ("--formats", "xyz")])
def test_output_flags_without_an_output_directory_are_refused(flag, value):
    assert_refused(invoke(*SIM, flag, value), flag, "--out")


def test_resume_without_out_and_overrides_on_resume(tmp_path):
    assert_refused(invoke("simulate", "--resume"), "--out", "--resume needs --out DIR")
    out = tmp_path / "run"
    assert invoke(*SIM, "--out", out, "--checkpoint-every", 100).exit_code == 0
    res = invoke("simulate", "--out", out, "--resume", "--eloss", 0.2, "--seed", 3)
    assert_refused(res, "eloss: 0.1 in the run, 0.2 given", "seed: 1 in the run, 3 given")
    assert "resuming" not in res.stderr
    # the run itself is untouched: resuming it as it is still works
    res = invoke("simulate", "--out", out, "--resume", "--json")
    assert res.exit_code == 0, res.output


# -- paths: not a directory, unwritable, truncated files ------------------------------------
def _paths(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("not a directory\n")
    return afile / "sub", "/sys/wetgas-test-unwritable"


@pytest.mark.parametrize("which", [0, 1], ids=["not-a-directory", "unwritable"])
def test_output_paths(tmp_path, which):
    bad = _paths(tmp_path)[which]
    assert_refused(invoke(*SIM, "--out", bad), str(bad))
    assert_refused(invoke("figures", "--out", bad, "--only", "fig_delta_A"), str(bad))
    out = tmp_path / "figs"
    assert_refused(invoke("figures", "--out", out, "--only", "fig99"), "figure", "fig99")
    assert not out.exists()


def test_failed_starts_leave_nothing_that_blocks_the_rerun(tmp_path, monkeypatch):
    out = tmp_path / "run"
    for flag, value in (("--collisions", HUGE), ("--trajectory-every", HUGE),
                        ("--checkpoint-every", -4)):
        assert_refused(invoke(*SIM, "--out", out, flag, value), flag)
        assert not out.exists()
    # the machine's memory is checked before anything is written
    import wetgas.runs.simulate as rs

    monkeypatch.setattr(rs, "available_memory",
                        lambda: rs.BYTES_BASE + 1000 * rs.BYTES_PER_PARTICLE)
    assert_refused(invoke(*set_flag(SIM, "--n", 5000), "--out", out), "--n",
                   "at most about 1,000 particles")
    assert not out.exists()
    monkeypatch.undo()
    # a failure inside the run, before any data: what it created is removed again
    from wetgas.sim.engine import Simulation

    def broken(self, *a, **k):
        raise OSError(28, "No space left on device", str(out / "trajectory.h5md"))

    monkeypatch.setattr(Simulation, "run", broken)
    assert_refused(invoke(*SIM, "--out", out, "--trajectory-every", 100),
                   "No space left on device")
    assert not out.exists()
    monkeypatch.undo()
    res = invoke(*SIM, "--out", out, "--trajectory-every", 100, "--json")
    assert res.exit_code == 0, res.output


def test_truncated_files(tmp_path):
    out = tmp_path / "run"
    # an interrupted run: checkpoint and trajectory to resume from
    from wetgas.cli import simulate as sim_cli
    from wetgas.runs.simulate import RunFiles, run_config

    def interrupted(config, **kw):
        kw["progress"] = lambda info: info["collisions"] >= 150
        return run_config(config, **kw)

    args = [*SIM, "--out", out, "--trajectory-every", 50, "--checkpoint-every", 50]
    real = sim_cli._run
    sim_cli._run = interrupted
    try:
        assert invoke(*args).exit_code == 130
    finally:
        sim_cli._run = real
    files = RunFiles(out)
    # a truncated trajectory: refused, saying what to do; nothing changed
    raw = files.h5md.read_bytes()
    files.h5md.write_bytes(raw[: len(raw) // 2])
    ckpt = files.checkpoint.read_bytes()
    res = runner.invoke(app, ["simulate", "--out", str(out), "--resume"])
    assert_refused(res, str(files.h5md), "damaged", "move the damaged file away")
    assert files.checkpoint.read_bytes() == ckpt
    # --initial from a truncated trajectory, a truncated TOML file
    res = invoke(*SIM, "--initial", files.h5md)
    assert_refused(res, "--initial", str(files.h5md))
    toml = tmp_path / "run.toml"
    toml.write_text("dim = 2\nn = 6")
    assert_refused(invoke("simulate", toml), "toml", str(toml))
    toml.write_text('dim = 2\nmodel = "mini')
    assert_refused(invoke("simulate", toml), "toml")
    # the advice works: without the damaged file the run continues from its checkpoint
    files.h5md.rename(tmp_path / "damaged.h5md")
    res = invoke("simulate", "--out", out, "--resume", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["collisions"] == 300
    # a truncated checkpoint
    files.checkpoint.write_bytes(ckpt[: len(ckpt) // 3])
    assert_refused(invoke("simulate", "--out", out, "--resume"), "checkpoint")


def test_debug_shows_the_traceback(tmp_path):
    bad = _paths(tmp_path)[0]
    res = invoke(*SIM, "--out", bad)
    assert "--debug" in res.stderr and "Traceback" not in res.stderr
    res = invoke("--debug", *SIM, "--out", bad)
    assert res.exit_code == 2 and "Traceback" in res.stderr
    assert res.stderr.rstrip().splitlines()[-1].startswith("error:")
    res = invoke(*SIM, "--out", bad)  # the option does not stick between calls
    assert "Traceback" not in res.stderr


# -- the commands of the other layers, where they exist ------------------------------------
OTHERS = [
    (LYAP, "--k", HUGE, "k"), (LYAP, "--k", -1, "k"), (LYAP, "--collisions", -5, "collisions"),
    (LYAP, "--phi", "nan", "phi"), (LYAP, "--blocks", 1, "blocks"),
    (LYAP, "--full-method", "mirror", "full_method"),
    (ENSEMBLE, "--phi", "inf", "phi"), (ENSEMBLE, "--n", -3, "n"),
    (ENSEMBLE, "--blocks", -1, "blocks"),
    (TRANS, "--lags", 2, "lags"), (TRANS, "--collisions", -5, "collisions"),
    (TRANS, "--density", "nan", "density"), (TRANS, "--fit-from", 1.5, "fit_from"),
    (TRANS, "--sample-interval", "inf", "sample_interval"), (TRANS, "--n", HUGE, "n"),
    (TRANS, "--blocks", 1, "blocks"),
]
IDS = [f"{b[0]}{f}={v}" for b, f, v, _ in OTHERS]


def _other(base, flag, value):
    if base[0] not in {c.name for c in app.registered_commands}:
        pytest.skip(f"no {base[0]} command")
    return invoke(*set_flag(base, flag, value))


@pytest.mark.parametrize("base, flag, value, key", OTHERS, ids=IDS)
def test_other_commands_refuse_bad_numbers(base, flag, value, key):
    res = _other(base, flag, value)
    assert res.exit_code == 2 and "Traceback" not in res.output and res.stdout == ""
    assert f"invalid {flag} = " in res.stderr or f"{key} = " in res.stderr, res.stderr


@pytest.mark.parametrize("base, flag, value, key", OTHERS, ids=IDS)
def test_other_commands_name_the_flag(base, flag, value, key):
    assert_refused(_other(base, flag, value), flag)


def test_sweep_with_a_missing_or_truncated_file(tmp_path):
    if "sweep" not in {g.name for g in app.registered_groups}:
        pytest.skip("no sweep command")
    store = tmp_path / "store"
    res = invoke("sweep", "run", tmp_path / "missing.toml", "--store", store)
    assert_refused(res, "missing.toml")
    bad = tmp_path / "sweep.toml"
    bad.write_text("[grid\n")
    assert_refused(invoke("sweep", "run", bad, "--store", store), "sweep.toml")
    assert not store.exists()


def test_a_half_written_frame_is_not_grown_into_fill_values(tmp_path):
    import h5py
    import numpy as np

    from wetgas.io.h5md import H5MDFormatError, H5MDWriter, frame_count

    path = tmp_path / "t.h5md"
    pos = np.random.default_rng(0).uniform(0, 4, size=(8, 2))
    with H5MDWriter(path, n=8, dim=2, box=[4.0, 4.0]) as w:
        for step in (0, 10, 20):
            w.append(step=step, pos=pos, vel=pos, time=float(step))
        w.set_parameter("note", "three frames")
    assert frame_count(path) == 3 and frame_count(tmp_path / "none.h5md") == 0
    with h5py.File(path, "a") as f:  # the velocities of the last frame never arrived
        f["particles/all/velocity/value"].resize(2, axis=0)
        assert f["parameters"].attrs["note"] == "three frames"
    with pytest.raises(H5MDFormatError, match="velocity"):
        H5MDWriter(path, n=8, dim=2, box=[4.0, 4.0], mode="a", resume_step=20)
    with H5MDWriter(path, n=8, dim=2, box=[4.0, 4.0], mode="a", resume_step=10) as w:
        assert w.n_frames == 2  # cutting back before the damage is safe


# -- issue 19: what a table row cannot express ----------------------------------------------
def test_a_failed_lyapunov_start_leaves_nothing_that_blocks_the_rerun(tmp_path):
    out = tmp_path / "rms"
    res = invoke(*LYAP, "--max-spread", 1, "--out", out)  # refused inside the run
    assert_refused(res, "--max-spread")
    assert not out.exists()
    res = invoke(*LYAP, "--out", out, "--json")  # the corrected command
    assert res.exit_code == 0, res.output
    assert (out / "summary.json").is_file()


def _interrupted_lyapunov(out):
    """A lyapunov run in ``out`` stopped (as by Ctrl-C) after its first checkpoint."""
    from wetgas.cli import lyapunov as lyap_cli
    from wetgas.runs.lyapunov import run_lyapunov

    def interrupted(config, **kw):
        kw["progress"] = lambda info: info["collisions"] >= 100
        return run_lyapunov(config, **kw)

    toml = out.parent / "chunked.toml"  # pieces of 50 collisions, so that it can stop
    toml.write_text('dim = 2\nn = 16\nphi = 0.05\nmodel = "dry"\ntemperature = 1.0\n'
                    'seed = 2\n[lyapunov]\ntransient = 50\ncollisions = 200\nchunk = 50\n')
    real = lyap_cli._run
    lyap_cli._run = interrupted
    try:
        res = invoke("lyapunov", toml, "--out", out, "--checkpoint-every", 10)
    finally:
        lyap_cli._run = real
    assert res.exit_code == 130, res.output


def test_a_damaged_lyapunov_checkpoint_says_what_to_do(tmp_path):
    from wetgas.runs.lyapunov import LyapunovFiles

    out = tmp_path / "run"
    _interrupted_lyapunov(out)
    files = LyapunovFiles(out)
    raw = files.checkpoint.read_bytes()
    files.checkpoint.write_bytes(raw[: len(raw) // 3])
    res = invoke("lyapunov", "--out", out, "--resume")
    assert_refused(res, str(files.checkpoint), "Move the damaged file away")
    # the advice works: without the damaged file the run starts again from the beginning
    files.checkpoint.rename(tmp_path / "damaged.npz")
    res = invoke("lyapunov", "--out", out, "--resume", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["collisions"] == 200


def test_ctrl_c_without_out_stops_at_once(tmp_path):
    """No output directory, nothing to save: the first Ctrl-C stops within the piece
    (before, it promised a checkpoint and ran the piece -- here the whole run -- on)."""
    import os
    import signal
    import threading
    import time

    from wetgas.runs.config import LyapunovConfig
    from wetgas.runs.lyapunov import run_lyapunov
    from wetgas.runs.simulate import RunInterrupted

    if (signal.getsignal(signal.SIGINT) is not signal.default_int_handler
            or threading.current_thread() is not threading.main_thread()):
        pytest.skip("SIGINT is not Python's default handler here")
    # one piece of ~10 s of tangent work (chunk = the whole run)
    cfg = LyapunovConfig.from_dict({"dim": 2, "n": 100, "phi": 0.05, "model": "dry",
                                    "temperature": 1.0, "seed": 1,
                                    "lyapunov": {"transient": 0, "collisions": 60_000,
                                                 "chunk": 60_000, "reortho_every": 50}})
    sent = []

    def ctrl_c():  # once the run's handler is in place, and the piece under way
        while signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            time.sleep(0.01)
        time.sleep(0.5)
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Thread(target=ctrl_c, daemon=True)
    timer.start()
    with pytest.raises(RunInterrupted) as ri:
        run_lyapunov(cfg, checkpoint_seconds=None)
    stopped = time.perf_counter()
    timer.join()
    assert stopped - sent[0] < 2.0  # the whole piece takes ~10 s
    assert ri.value.checkpoint is None and "nothing was saved" in str(ri.value)
    assert "checkpoint" not in str(ri.value).replace("nothing was saved", "")


SWEEP_BASE = """
command = "simulate"
[base]
dim = 2
n = 20
density = 0.5
model = "dry"
temperature = 1.0
collisions = 300
"""


def test_a_huge_sweep_is_refused_at_once(tmp_path):
    import time

    sw = tmp_path / "sw.toml"
    store = tmp_path / "store"
    for sweep, named in (("[sweep]\nseeds = 10000000\n", "sweep.seeds"),
                         ("[sweep]\ngrid = { restitution = [1.0, 0.9] }\nseeds = 60000\n",
                          "120,000 grid points")):
        sw.write_text(SWEEP_BASE + sweep)
        t0 = time.perf_counter()
        assert_refused(invoke("sweep", "run", sw, "--store", store), named)
        assert time.perf_counter() - t0 < 5 and not store.exists()


def test_a_repeated_grid_value_is_refused(tmp_path):
    sw = tmp_path / "sw.toml"
    sw.write_text(SWEEP_BASE.replace("temperature = 1.0\n", "")
                  + "[sweep]\ngrid = { temperature = [1, 1.0] }\nseeds = [1]\n")
    assert_refused(invoke("sweep", "run", sw, "--store", tmp_path / "s"),
                   "sweep.grid.temperature", "distinct values")


def _sweep_store(tmp_path, run=True):
    sw = tmp_path / "sw.toml"
    sw.write_text(SWEEP_BASE + "[sweep]\ngrid = { restitution = [1.0, 0.95] }\n"
                  "seeds = [1, 2]\n")
    store = tmp_path / "store"
    if run:
        res = invoke("sweep", "run", sw, "--store", store)
        assert res.exit_code == 0, (res.output, invoke("sweep", "status", store).output)
    return sw, store


def test_a_truncated_task_file_is_not_done_and_is_run_again(tmp_path):
    sw, store = _sweep_store(tmp_path)
    task = sorted((store / "tasks").iterdir())[0]
    good = task.read_bytes()
    task.write_bytes(good[: len(good) // 2])
    res = invoke("sweep", "status", store, "--json")
    info = json.loads(res.stdout)
    assert (info["done"], info["unreadable"], info["pending"]) == (3, 1, 0)
    assert list(info["unreadable_files"]) == [str(task)]
    res = invoke("sweep", "status", store)
    assert f"unreadable {task}" in res.stdout
    assert_refused(invoke("sweep", "gather", store, "--out", tmp_path / "g.nc"), str(task),
                   "sweep run")
    res = invoke("sweep", "run", sw, "--store", store, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout) == {"tasks": 4, "done": 1, "skipped": 3, "failed": 0}
    assert f"{task} cannot be read" in res.stderr and "3 done before, 1 to run" in res.stderr
    assert json.loads(invoke("sweep", "status", store, "--json").stdout)["done"] == 4
    res = invoke("sweep", "gather", store, "--out", tmp_path / "g.nc")
    assert res.exit_code == 0, res.output


def test_a_read_only_store_is_refused_before_a_task_runs(tmp_path, monkeypatch):
    import errno
    import os

    import wetgas.sweep.executors as ex
    import wetgas.sweep.store as ss

    sw, store = _sweep_store(tmp_path)
    victim = sorted((store / "tasks").iterdir())[0]
    victim.unlink()  # one task pending
    ran = []
    real_run_task = ex.run_task
    monkeypatch.setattr(ex, "run_task", lambda *a, **k: ran.append(a) or
                        real_run_task(*a, **k))
    for d in (store / "tasks", store / "failed"):
        d.chmod(0o555)
    if os.geteuid() == 0:  # root writes through the mode bits: a read-only filesystem
        def read_only(directory):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(directory))

        monkeypatch.setattr(ss, "_probe_write", read_only, raising=False)
    try:
        res = invoke("sweep", "run", sw, "--store", store)
    finally:
        for d in (store / "tasks", store / "failed"):
            d.chmod(0o755)
    assert_refused(res, str(store), "can be written")
    assert ran == [] and not victim.exists()


def test_gather_of_a_store_without_finished_tasks_is_refused(tmp_path):
    from wetgas.sweep import load_sweep
    from wetgas.sweep.store import Store

    sw, store = _sweep_store(tmp_path, run=False)
    Store.create_or_open(store, load_sweep(sw))  # created, nothing run
    out = tmp_path / "g.nc"
    assert_refused(invoke("sweep", "gather", store, "--out", out), "no", "sweep run")
    assert not out.exists()


@pytest.mark.parametrize("base", [LYAP, ENSEMBLE], ids=["lyapunov", "ensemble"])
def test_a_run_too_big_says_only_that(base):
    """One line: the error, not a start line promising the run first."""
    res = invoke(*set_flag(base, "--n", BIG_N))
    assert_refused(res, "--n")
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), lines
