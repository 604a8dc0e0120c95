"""``wetgas simulate``: flags and TOML build the same validated run; --json; errors; resume."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from wetgas.cli import simulate as sim_cli
from wetgas.cli.errors import EXIT_INTERRUPTED
from wetgas.cli.main import app
from wetgas.cli.progress import EVERY_S, ProgressLine
from wetgas.io.h5md import read_h5md
from wetgas.runs.config import RunConfig
from wetgas.runs.simulate import RunFiles, run_config
from wetgas.sim.engine import SUMMARY_KEYS

pytestmark = pytest.mark.usefixtures("warm_engine")

runner = CliRunner()
WALL_KEYS = {"wall_s", "collisions_per_s", "events_per_s"}
FLAGS = ["--dim", 3, "--n", 64, "--phi", 0.1, "--model", "minimal", "--eloss", 0.5,
         "--rcrit", 1.1, "--temperature", 1.0, "--warmup-collisions", 100,
         "--collisions", 800, "--seed", 5]
TOML = """dim = 3
n = 64
phi = 0.1
model = "minimal"
eloss = 0.5
rcrit = 1.1
temperature = 1.0
warmup_collisions = 100
collisions = 800
seed = 5
"""


def run(*args):
    return runner.invoke(app, ["simulate", *[str(a) for a in args]])


def physics(d):
    return {k: v for k, v in d.items() if k not in WALL_KEYS}


def reference(**over):
    base = dict(dim=3, n=64, phi=0.1, model="minimal", eloss=0.5, rcrit=1.1,
                temperature=1.0, warmup_collisions=100, collisions=800, seed=5)
    return run_config(RunConfig.from_dict({**base, **over}))


def test_flags_json_is_exactly_the_summary_of_the_same_run():
    res = run(*FLAGS, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)  # nothing but the JSON document on stdout
    assert tuple(out) == SUMMARY_KEYS
    assert physics(out) == physics(reference())
    assert out["collisions"] == 800 and isinstance(out["bond_histogram"], list)
    # not a terminal: at most plain progress lines (a run under a second shows none)
    assert all(line.startswith("simulate: ")
               for line in res.stderr.splitlines())


def test_toml_file_flags_on_top_and_readable_table(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(TOML)
    res = run(cfg, "--json")
    assert res.exit_code == 0, res.output
    assert physics(json.loads(res.stdout)) == physics(reference())
    res = run(cfg, "--seed", 6, "--thermostat", "rescale", "--restitution", 0.8, "--json")
    assert res.exit_code == 0, res.output
    assert physics(json.loads(res.stdout)) == physics(
        reference(seed=6, thermostat=True, restitution=0.8))
    res = run(cfg, "--model", "extended", "--steps", 3)
    assert res.exit_code == 0, res.output
    for key in SUMMARY_KEYS:
        assert key in res.stdout
    with pytest.raises(json.JSONDecodeError):
        json.loads(res.stdout)


def test_output_directory_and_resume_from_it(tmp_path):
    out = tmp_path / "run"
    res = run(*FLAGS, "--out", out, "--trajectory-every", 200, "--checkpoint-every", 300,
              "--json")
    assert res.exit_code == 0, res.output
    first = json.loads(res.stdout)
    files = RunFiles(out)
    assert json.loads(files.summary.read_text()) == first
    assert read_h5md(files.h5md).step.tolist() == [100, 300, 500, 700, 900]
    # the directory alone is enough to resume (config.toml); a finished run only reports
    res = run("--out", out, "--resume", "--json")
    assert res.exit_code == 0, res.output
    assert physics(json.loads(res.stdout)) == physics(first)
    # a fresh run must not overwrite it
    res = run(*FLAGS, "--out", out, "--trajectory-every", 200, "--checkpoint-every", 300)
    assert res.exit_code == 2 and "invalid --out" in res.stderr and res.stdout == ""


def test_interrupted_run_resumed_from_the_command_line_is_bitwise(tmp_path, monkeypatch):
    out = tmp_path / "run"
    args = [*FLAGS, "--out", out, "--trajectory-every", 200]
    full = json.loads(run(*FLAGS, "--out", tmp_path / "full", "--trajectory-every", 200,
                          "--json").stdout)

    def interrupted(config, **kw):  # a clean stop at collision 500, as Ctrl-C makes
        kw["progress"] = lambda info: info["collisions"] >= 500
        return run_config(config, **kw)

    monkeypatch.setattr(sim_cli, "_run", interrupted)
    res = run(*args, "--json")
    monkeypatch.undo()
    assert res.exit_code == EXIT_INTERRUPTED
    assert "--resume" in res.stderr and "checkpoint written" in res.stderr
    assert res.stdout == ""
    res = run("--out", out, "--resume", "--json")
    assert res.exit_code == 0, res.output
    assert physics(json.loads(res.stdout)) == physics(full)
    a, b = read_h5md(tmp_path / "full" / "trajectory.h5md"), read_h5md(out / "trajectory.h5md")
    assert a.position.tobytes() == b.position.tobytes()


@pytest.mark.parametrize("args, name", [
    (("--rcrit", 0.9), "--rcrit"),
    (("--eloss", -1), "--eloss"),
    (("--n", 1), "--n"),
    (("--phi", 0.7), "--phi"),
    (("--rcrit", "nan"), "--rcrit"),
    (("--restitution", 1.5), "--restitution"),
    (("--elastic-speed", -0.5), "--elastic-speed"),
    (("--model", "sticky"), "--model"),
    (("--steps", 4), "--steps"),          # steps only for extended
    (("--n", 3, "--phi", 0.3), "--n"),    # box too small for a sphere
    (("--rcrit", 1000), "--rcrit"),       # box too small for the bridge: not n's fault
])
def test_bad_flags_name_the_parameter(args, name):
    flags = list(FLAGS)
    for key, value in zip(args[::2], args[1::2], strict=True):
        if key in flags:
            flags[flags.index(key) + 1] = value
        else:
            flags += [key, value]
    res = run(*flags, "--json")
    assert res.exit_code == 2, res.output
    assert f"invalid {name} = " in res.stderr
    assert res.stdout == ""


def test_missing_flag_nan_in_file_and_bad_files(tmp_path):
    res = run(*[a for a in FLAGS if a not in ("--seed", 5)])
    assert res.exit_code == 2 and "invalid --seed" in res.stderr
    bad = tmp_path / "nan.toml"
    bad.write_text(TOML.replace("eloss = 0.5", "eloss = nan"))
    res = run(bad)
    assert res.exit_code == 2 and "invalid eloss = nan" in res.stderr and str(bad) in res.stderr
    junk = tmp_path / "junk.toml"
    junk.write_text("dim = = 3")
    res = run(junk)
    assert res.exit_code == 2 and "invalid toml" in res.stderr
    res = run(tmp_path / "missing.toml")
    assert res.exit_code == 2 and res.stdout == ""
    res = run("--resume", "--out", tmp_path / "nothing-here")
    assert res.exit_code == 2 and "invalid --out" in res.stderr


def test_corrupt_or_mismatched_checkpoint_on_resume(tmp_path):
    out = tmp_path / "run"
    assert run(*FLAGS, "--out", out).exit_code == 0
    res = run(*FLAGS, "--seed", 9, "--out", out, "--resume")  # another run's checkpoint
    assert res.exit_code == 2 and "seed: 5 in the run, 9 given" in res.stderr
    assert "resuming" not in res.stderr
    ck = RunFiles(out).checkpoint
    raw = bytearray(ck.read_bytes())
    raw[len(raw) // 3] ^= 0x01
    ck.write_bytes(bytes(raw))
    res = run("--out", out, "--resume")
    assert res.exit_code == 2 and "checkpoint" in res.stderr.lower()
    assert res.stdout == ""


def test_overlapping_initial_state_file(tmp_path):
    from wetgas.io.h5md import H5MDWriter

    cfg = RunConfig.from_dict({"dim": 2, "n": 16, "phi": 0.1, "model": "dry",
                               "temperature": 1.0, "collisions": 10, "seed": 1})
    L = cfg.box_length
    grid = np.stack(np.meshgrid(np.arange(4), np.arange(4), indexing="ij"), -1).reshape(-1, 2)
    pos = (grid + 0.5) * (L / 4)
    pos[5] = pos[2] + [0.0, 0.3]
    with H5MDWriter(tmp_path / "init.h5md", n=16, dim=2, box=[L, L]) as w:
        w.append(step=0, pos=pos, vel=np.ones_like(pos), time=0.0)
    res = run("--dim", 2, "--n", 16, "--phi", 0.1, "--model", "dry", "--temperature", 1,
              "--collisions", 10, "--seed", 1, "--initial", tmp_path / "init.h5md")
    assert res.exit_code == 2
    assert "invalid --initial" in res.stderr and "particles 2 and 5 overlap" in res.stderr


def test_progress_line():
    buf = io.StringIO()
    plain = ProgressLine(buf)  # not a terminal: lines, not redrawn, every EVERY_S
    assert plain.enabled and not plain.tty and plain.min_interval == EVERY_S
    bar = ProgressLine(buf, width=10, min_interval=0.0, tty=True)
    bar({"phase": "measure", "collisions": 5000, "fraction": 0.5, "temperature": 0.75,
         "wall_s": 10.0, "eta_s": 10.0})
    line = buf.getvalue()
    assert line.startswith("\r") and "#####....." in line and "50.0%" in line
    assert "ETA 00:10" in line and "5,000 coll" in line and "T=0.75" in line
    bar({"phase": "done", "collisions": 10000, "fraction": 1.0, "temperature": 0.5,
         "wall_s": 20.0, "eta_s": 0.0})
    assert buf.getvalue().endswith("\n") and "##########" in buf.getvalue()
    assert "--:--" in bar.render({"phase": "warmup", "collisions": 1, "fraction": None,
                                  "temperature": None, "wall_s": 3700.0, "eta_s": None})
    assert "1:01:40" in bar.render({"phase": "warmup", "collisions": 1, "fraction": None,
                                    "wall_s": 3700.0})


def test_inelastic_collapse_exits_with_the_remedy_and_the_threshold_flag_runs():
    flags = ["--dim", 2, "--n", 1000, "--phi", 0.4, "--model", "dry", "--temperature", 1,
             "--restitution", 0.3, "--collisions", 100_000, "--seed", 1]
    res = run(*flags, "--json")
    assert res.exit_code == 2 and res.stdout == ""
    assert "inelastic collapse" in res.stderr and "elastic_speed" in res.stderr
    res = run(*flags, "--elastic-speed", 0.01, "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["collisions"] == 100_000


def test_a_non_bitwise_resume_is_recorded_and_a_resume_says_where(tmp_path, monkeypatch):
    import h5py

    from wetgas.sim.engine import Simulation

    out = tmp_path / "run"
    args = [*FLAGS, "--out", out, "--trajectory-every", 200]
    real = Simulation.run
    calls = {"n": 0}

    def second_ctrl_c(self, collisions=None, **kw):
        # the engine stopped inside a batch, as after a second Ctrl-C: between
        # synchronisation points, 37 collisions into the second segment
        calls["n"] += 1
        if calls["n"] == 2:
            real(self, collisions=37, **kw)
            return "interrupted"
        return real(self, collisions=collisions, **kw)

    monkeypatch.setattr(Simulation, "run", second_ctrl_c)
    res = run(*args)
    monkeypatch.undo()
    assert res.exit_code == EXIT_INTERRUPTED and "not bitwise" in res.stderr
    res = run("--out", out, "--resume", "--json")
    assert res.exit_code == 0, res.output
    # stderr is not a terminal here: the run still says where it goes on from
    assert "resuming" in res.stderr and "not bitwise" in res.stderr
    summary = json.loads(res.stdout)
    stopped = summary["inexact_resume_at"]
    assert summary["bitwise_restart"] is False and stopped > 0
    assert f"collision {stopped:,}" in res.stderr
    assert json.loads(RunFiles(out).summary.read_text())["bitwise_restart"] is False
    with h5py.File(RunFiles(out).h5md, "r") as f:
        assert not f["parameters"].attrs["bitwise_restart"]
        assert f["parameters"].attrs["inexact_resume_at"] == stopped
    # a bitwise run has neither key
    assert "bitwise_restart" not in json.loads(run(*FLAGS, "--json").stdout)


def test_resume_api_names_every_differing_key(tmp_path):
    from wetgas.runs.simulate import ResumeMismatch, config_differences

    a = RunConfig.from_dict({"dim": 2, "n": 16, "phi": 0.1, "model": "minimal", "eloss": 0.1,
                             "rcrit": 1.1, "temperature": 1.0, "collisions": 10, "seed": 1,
                             "output": {"dir": "x", "trajectory_every": 5}})
    b = RunConfig.from_dict({"dim": 2, "n": 16, "phi": 0.1, "model": "minimal", "eloss": 0.2,
                             "rcrit": 1.1, "temperature": 1.0, "collisions": 10, "seed": 1,
                             "thermostat": "rescale",
                             "output": {"dir": "elsewhere", "trajectory_every": 5}})
    diffs = config_differences(a, b)
    assert diffs == ["eloss: 0.1 in the run, 0.2 given",
                     "thermostat: false in the run, true given"]
    assert config_differences(a, a) == []
    err = ResumeMismatch("x", diffs, (a.config_hash(), b.config_hash()))
    assert err.name == "eloss" and "thermostat: false in the run" in str(err)


def test_density_time_and_formats_flags(tmp_path):
    from wetgas.runs.config import unit_volume

    # --density is the same run as the --phi it converts to (the box is the same)
    flags = list(FLAGS)
    i = flags.index("--phi")
    by_density = flags[:i] + ["--density", 0.1 / unit_volume(3)] + flags[i + 2:]
    a = json.loads(run(*FLAGS, "--json").stdout)
    b = json.loads(run(*by_density, "--json").stdout)
    assert b["collisions"] == a["collisions"]
    assert b["collision_frequency"] == pytest.approx(a["collision_frequency"], rel=1e-9)
    # --time replaces --collisions (and a file's collisions); both at once is refused
    j = flags.index("--collisions")
    timed = flags[:j] + flags[j + 2:] + ["--time", 2.0]
    res = run(*timed, "--out", tmp_path / "t", "--formats", "h5md,xyz",
              "--trajectory-every", 300, "--json")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "t" / "trajectory.xyz").stat().st_size > 0
    cfg = (tmp_path / "t" / "config.toml").read_text()
    assert "time = 2.0" in cfg and 'formats = ["h5md", "xyz"]' in cfg
    res = run(*FLAGS, "--time", 2.0)
    assert res.exit_code == 2 and "--collisions/--time" in res.stderr
