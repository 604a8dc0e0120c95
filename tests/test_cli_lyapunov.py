"""``wetgas lyapunov``: flags and TOML through one configuration, JSON, table, files,
resume, bad input (exit 2, no traceback, nothing written), Ctrl-C (exit 130)."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from wetgas.cli import lyapunov as cli_lyapunov
from wetgas.cli.main import app
from wetgas.cli.progress import ProgressLine
from wetgas.runs.config import LyapunovConfig
from wetgas.runs.lyapunov import SUMMARY_KEYS, WALL_KEYS, LyapunovFiles, run_lyapunov
from wetgas.runs.simulate import RunInterrupted

pytestmark = pytest.mark.usefixtures("warm_engine")

runner = CliRunner()

FLAGS = ["--dim", 2, "--n", 16, "--density", 0.05, "--model", "minimal", "--eloss", 0.005,
         "--rcrit", 1.1, "--temperature", 1, "--transient", 100, "--collisions", 600,
         "--blocks", 4, "--seed", 3]

TOML = """
dim = 2
n = 16
phi = 0.1
model = "minimal"
eloss = 0.005
rcrit = 1.1
temperature = 1.0
seed = 3

[lyapunov]
transient = 100
collisions = 600
blocks = 4
"""


def run(*args):
    return runner.invoke(app, ["lyapunov", *[str(a) for a in args]])


def physics(d):
    return {k: v for k, v in d.items() if k not in WALL_KEYS}


def reference(**over):
    base = dict(dim=2, n=16, density=0.05, model="minimal", eloss=0.005, rcrit=1.1,
                temperature=1.0, seed=3)
    lyap = {"transient": 100, "collisions": 600, "blocks": 4, **over.pop("lyapunov", {})}
    return run_lyapunov(LyapunovConfig.from_dict({**base, **over, "lyapunov": lyap}))


def test_flags_json_is_exactly_the_summary_of_the_same_run():
    res = run(*FLAGS, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert tuple(out) == SUMMARY_KEYS
    assert physics(out) == physics(reference())
    # not a terminal: at most plain progress lines (a run under a second shows none)
    assert all(line.startswith("lyapunov: ")
               for line in res.stderr.splitlines())
    res = run(*FLAGS, "--thermostat", "andersen", "--andersen-fraction", 0.25,
              "--thermostat-every", 8, "--k", 32, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert (out["thermostat"], out["thermostat_every"], out["andersen_fraction"]) == (
        "andersen", 8, 0.25)
    assert physics(out) == physics(reference(thermostat="andersen", andersen_fraction=0.25,
                                             lyapunov={"reortho_every": 8, "k": 32}))


def test_toml_with_flags_on_top_and_the_readable_table(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(TOML)
    res = run(cfg, "--density", 0.05, "--json")  # --density replaces the file's phi
    assert res.exit_code == 0, res.output
    assert physics(json.loads(res.stdout)) == physics(reference())
    res = run(cfg, "--density", 0.05, "--collisions", 800)
    assert res.exit_code == 0, res.output
    for key in ("exponents", "ks_entropy", "h_per_encounter", "theory (paper)",
                "theory (flux)", "zero_exponents", "thermostat"):
        assert key in res.stdout
    with pytest.raises(json.JSONDecodeError):
        json.loads(res.stdout)


def test_out_and_resume_from_the_directory_alone(tmp_path):
    out = tmp_path / "run"
    res = run(*FLAGS, "--out", out, "--json")
    assert res.exit_code == 0, res.output
    first = json.loads(res.stdout)
    files = LyapunovFiles(out)
    assert json.loads(files.summary.read_text()) == first
    res = run("--out", out, "--resume", "--json")  # config.toml is read back
    assert res.exit_code == 0, res.output
    assert physics(json.loads(res.stdout)) == physics(first)
    res = run(*FLAGS, "--out", out)  # would overwrite the finished run
    assert res.exit_code == 2 and "--resume" in res.stderr
    res = run("--out", out, "--resume", "--eloss", 0.2)  # a flag that changes the run
    assert res.exit_code == 2 and "eloss: 0.005 in the run, 0.2 given" in res.stderr


@pytest.mark.parametrize("args, needle", [
    (["--k", 65], "invalid --k = 65"),        # messages name the flag typed
    (["--thermostat", "hot"], "invalid --thermostat = 'hot'"),
    (["--blocks", 1], "invalid --blocks = 1"),
    (["--phi", 0.1], "--phi/--density"),      # both given
    (["--rcrit", 1.0], "invalid --rcrit = 1"),  # refused by the engine, before any file
    (["--thermostat-every", 5], "invalid --thermostat-every = 5"),
    (["--checkpoint-every", 0], "invalid --checkpoint-every = 0"),
    (["--full-method", "mirror"], "invalid --full-method = 'mirror'"),
    (["--full-method", "halves", "--thermostat", "rescale"],  # the kicks have no inverse
     "invalid --full-method = 'halves'"),
    (["--full-method", "halves", "--k", 32], "k = 2 D N = 64"),
    (["--resume"], "--out"),
])
def test_bad_input_exits_2_without_traceback_or_files(tmp_path, args, needle):
    out = tmp_path / "run"
    extra = [] if "--resume" in args else ["--out", out]
    res = run(*FLAGS, *args, *extra)
    assert res.exit_code == 2, res.output
    assert needle in res.stderr and "Traceback" not in res.output
    assert not out.exists()


def test_unknown_toml_key_names_the_file(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text(TOML.replace("blocks = 4", "blocks = 4\nreortho = 3"))
    res = run(cfg)
    assert res.exit_code == 2
    assert "lyapunov.reortho" in res.stderr and "known keys" in res.stderr
    assert str(cfg) in res.stderr


def test_ctrl_c_exits_130_with_how_to_resume(monkeypatch, tmp_path):
    def interrupted(config, **kw):
        raise RunInterrupted("interrupted at core collision 12; resume with --resume",
                             None, 12, "measure", True)

    monkeypatch.setattr(cli_lyapunov, "_run", interrupted)
    res = run(*FLAGS)
    assert res.exit_code == 130 and "--resume" in res.stderr


def test_progress_line_renders_the_tangent_phases_with_eta():
    stream = io.StringIO()
    bar = ProgressLine(stream=stream, min_interval=0.0, tty=True)
    cfg = LyapunovConfig.from_dict({"dim": 2, "n": 16, "density": 0.05, "model": "dry",
                                    "temperature": 1.0, "seed": 3,
                                    "lyapunov": {"transient": 40, "collisions": 200,
                                                 "blocks": 2, "chunk": 20}})
    run_lyapunov(cfg, progress=bar)
    text = stream.getvalue()
    assert "transient" in text and "measure" in text and "done" in text
    assert "ETA" in text and "100.0%" in text


def test_a_real_ctrl_c_checkpoints_and_exits_130(tmp_path):
    """The CLI in its own process, interrupted by SIGINT while it runs."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    dry = [a for a in FLAGS if a not in ("--eloss", 0.005, "--rcrit", 1.1)]  # (refused)
    args = [str(a) for a in dry] + ["--model", "dry", "--collisions", 2_000_000, "--out", out]
    proc = subprocess.Popen([sys.executable, "-c", "from wetgas.cli.main import app; app()",
                             "lyapunov", *map(str, args)], stderr=subprocess.PIPE)
    files = LyapunovFiles(out)
    try:
        deadline = time.monotonic() + 60
        while not files.config.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)  # past the handler's installation, inside the run
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = err.decode()
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    assert files.checkpoint.exists() and not files.summary.exists()


def test_a_gas_that_cooled_away_is_flagged_on_stderr():
    """E_loss/T0 = 0.5 without a thermostat: the captures drain the kinetic energy."""
    res = run(*FLAGS, "--eloss", 0.5, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)  # stdout stays the JSON alone
    assert out["temperature_end"] < 0.5
    assert "warning: the gas cooled" in res.stderr
    res = run(*FLAGS, "--eloss", 0.5, "--thermostat", "rescale", "--json")
    assert res.exit_code == 0 and "warning" not in res.stderr


def test_max_spread_flag_named_when_out_of_range():
    from typer.testing import CliRunner

    from wetgas.cli.main import app

    res = CliRunner().invoke(app, ["lyapunov", "--dim", "2", "--n", "16", "--density", "0.05",
                                   "--model", "dry", "--temperature", "1", "--transient",
                                   "10", "--collisions", "100", "--seed", "1",
                                   "--max-spread", "50"])
    assert res.exit_code == 2 and "invalid --max-spread = 50" in res.output


def test_full_method_halves_and_direct_agree_and_the_summary_says_which(tmp_path):
    """The same gas, the full spectrum both ways: the upper half is one computation, the
    lower half agrees within 3 sigma of the block errors; the default is the halves."""
    got = {}
    for method in ("halves", "direct", None):
        res = run(*FLAGS, *(["--full-method", method] if method else []), "--json")
        assert res.exit_code == 0, res.output
        got[method] = json.loads(res.stdout)
    h, d, auto = got["halves"], got["direct"], got[None]
    assert (h["full_method"], d["full_method"], auto["full_method"]) == (
        "halves", "direct", "halves")
    assert auto["exponents"] == h["exponents"] and "full_method" not in auto["config"][
        "lyapunov"]
    assert d["config"]["lyapunov"]["full_method"] == "direct"
    lh, ld = np.array(h["exponents"]), np.array(d["exponents"])
    assert np.allclose(lh[:32], ld[:32], rtol=0, atol=1e-6 * ld[0])
    assert np.all(np.abs(lh - ld) <= 3.0 * np.hypot(h["errors"], d["errors"]))
    # with a thermostat the halves do not apply: the default is direct, and the message
    # of an explicit --full-method halves says why (from a file too)
    res = run(*FLAGS, "--thermostat", "rescale", "--json")
    assert res.exit_code == 0 and json.loads(res.stdout)["full_method"] == "direct"
    cfg = tmp_path / "run.toml"
    cfg.write_text(TOML.replace("seed = 3", 'seed = 3\nthermostat = "rescale"'))
    res = run(cfg, "--full-method", "halves", "--out", tmp_path / "run")
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "invalid --full-method = 'halves'" in res.stderr
    assert "no thermostat (its kicks are singular" in res.stderr
    assert not (tmp_path / "run").exists()
