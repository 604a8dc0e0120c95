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
VCRIT = ["theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", 0.5]
LYAP = ["lyapunov", "--dim", 2, "--n", 16, "--phi", 0.05, "--model", "dry",
        "--temperature", 1, "--transient", 50, "--collisions", 200, "--seed", 1]
TRANS = ["transport", "--dim", 2, "--n", 32, "--density", 0.05, "--model", "dry",
         "--temperature", 1, "--collisions", 500, "--lags", 5, "--seed", 1]
ENSEMBLE = ["ensemble", "--dim", 2, "--n", 64, "--phi", 0.05, "--model", "dry",
            "--temperature", 1, "--collisions", 500, "--seed", 1]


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

    monkeypatch.setattr(rs, "available_memory", lambda: rs.BYTES_BASE + 1000 * 2048)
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
