"""The tangent-run driver: configuration, summary against independent paths, files, Ctrl-C,
kill -9 and bitwise resume."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from wetgas.errors import ParameterError
from wetgas.io.checkpoint import CheckpointCorruptError, read_checkpoint
from wetgas.runs.config import ConfigError, LyapunovConfig, RunConfig, load_config
from wetgas.runs.lyapunov import (
    SUMMARY_KEYS,
    WALL_KEYS,
    LyapunovFiles,
    _summary,
    run_lyapunov,
    theory_prediction,
)
from wetgas.runs.simulate import RunInterrupted, run_config
from wetgas.sim.initial import random_state
from wetgas.tangent.spectrum import lyapunov_spectrum
from wetgas.theory.kse import kse_coefficients

pytestmark = pytest.mark.usefixtures("warm_engine")

BASE = dict(dim=2, n=16, density=0.05, model="minimal", eloss=0.1, rcrit=1.1,
            temperature=1.0, seed=3)


def make(lyap=None, **over):
    d = {**BASE, **over}
    d["lyapunov"] = {"transient": 100, "collisions": 600, "blocks": 4, **(lyap or {})}
    return LyapunovConfig.from_dict(d)


def physics(summary):
    return {k: v for k, v in summary.items() if k not in WALL_KEYS}


# -- configuration -------------------------------------------------------------------------
def test_defaults_are_filled_into_the_hash_and_toml_round_trips(tmp_path):
    a = make()
    assert a.lyapunov.k == 2 * 2 * 16 and a.lyapunov.reortho_every is None  # adaptive
    assert a.lyapunov.chunk == 10000
    b = make({"k": 64, "blocks": 4, "chunk": 10000})
    assert a.config_hash() == b.config_hash()
    assert make({"reortho_every": 4}).config_hash() != a.config_hash()
    assert make(thermostat="rescale").kick_every == 4 and a.kick_every is None
    assert make(thermostat="rescale").config_hash() == make(thermostat=True).config_hash()
    assert make(thermostat="none").config_hash() == a.config_hash()
    # thermostat_every is the re-orthonormalisation interval of the tangent driver
    t = make(thermostat="andersen", thermostat_every=8)
    assert t.lyapunov.reortho_every == 8 and t.thermostat_every is None
    assert t.andersen_fraction == 0.1 and t.kick_every == 8
    assert t.config_hash() == make({"reortho_every": 8}, thermostat="andersen",
                                   andersen_fraction=0.1).config_hash()
    path = tmp_path / "run.toml"
    path.write_text(t.to_toml())
    back = load_config(path, kind=LyapunovConfig)
    assert back == t and back.config_hash() == t.config_hash()
    assert make(eloss=0.2).config_hash() != a.config_hash()
    assert make({"collisions": 700}).config_hash() != a.config_hash()


@pytest.mark.parametrize("over, lyap, key, allowed", [
    ({}, {"kk": 3}, "lyapunov.kk",
     "known keys: blocks, chunk, collisions, full_method, h_by_event, k, max_spread,"
     " reortho_every"),
    ({"warmup_collisions": 3}, {}, "warmup_collisions", "known keys: andersen_fraction"),
    ({}, {"k": 65}, "lyapunov.k", "2 D N = 64"),
    ({}, {"k": 0}, "lyapunov.k", ">= 1"),
    ({}, {"blocks": 1}, "lyapunov.blocks", ">= 2"),
    ({}, {"collisions": 3}, "lyapunov.collisions", ">= lyapunov.blocks = 4"),
    ({}, {"transient": -1}, "lyapunov.transient", ">= 0"),
    ({}, {"reortho_every": 0}, "lyapunov.reortho_every", ">= 1"),
    ({}, {"chunk": 0}, "lyapunov.chunk", ">= 1"),
    ({}, {"collisions": 10**16}, "lyapunov.collisions", "<= 1e+15"),
    ({}, {"transient": 10**16}, "lyapunov.transient", "<= 1e+15"),
    ({}, {"blocks": 10**6}, "lyapunov.blocks", "<= 100000"),
    ({}, {"collisions": 1.5}, "lyapunov.collisions", "an integer"),
    ({"thermostat": "hot"}, {}, "thermostat", '"andersen"'),
    ({"thermostat": 1}, {}, "thermostat", "true or false"),
    ({"thermostat_every": 5}, {}, "thermostat_every", "only with a thermostat"),
    ({"thermostat": True, "thermostat_every": 5}, {"reortho_every": 4},
     "thermostat_every", "lyapunov.reortho_every = 4"),
    ({"andersen_fraction": 0.2}, {}, "andersen_fraction", "only for thermostat"),
    ({"thermostat": "andersen", "andersen_fraction": 0.0}, {}, "andersen_fraction",
     "(0, 1]"),
])
def test_rejections_name_the_key(over, lyap, key, allowed):
    with pytest.raises(ConfigError) as info:
        make(lyap, **over)
    assert info.value.name == key and allowed in info.value.allowed


def test_the_lyapunov_table_is_required():
    with pytest.raises(ConfigError) as info:
        LyapunovConfig.from_dict(dict(BASE))
    assert info.value.name == "lyapunov"
    with pytest.raises(ConfigError) as info:
        LyapunovConfig.from_dict({**BASE, "lyapunov": {"collisions": 100}})
    assert info.value.name == "lyapunov.transient"


# -- the summary against independent paths ---------------------------------------------------
def test_summary_is_the_spectrum_of_the_same_run_and_the_theory_of_the_same_gas():
    cfg = make()
    got = run_lyapunov(cfg)
    assert tuple(got) == SUMMARY_KEYS
    json.dumps(got, allow_nan=False)  # JSON-able as it is
    # the one-call API on a state built by hand: the driver passes the configuration on
    st = random_state(2, 16, 0.05 * math.pi / 4, temperature=1.0, seed=3, rcrit=1.1)
    ref = lyapunov_spectrum(st, model="minimal", eloss=0.1, rcrit=1.1, collisions=600,
                            blocks=4, transient=100, seed=3)
    assert got["exponents"] == ref.exponents.tolist()
    assert got["h_per_encounter"] == ref.h_per_encounter
    assert got["ks_entropy"] == ref.ks_entropy and got["collisions"] == ref.collisions
    assert got["lambda_max"] == max(got["exponents"])
    assert got["exponents"] == sorted(got["exponents"], reverse=True)
    # the engine's 'minimal' is the hysteretic square well: its theory, -A ln n + B
    th = got["theory"]
    assert th["model"] == "squarewell" and th["eps"] == 0.1 and th["r_crit"] == 1.1
    for measure, convention in (("paper", "paper"), ("flux", "best")):
        k = kse_coefficients(2, 0.1, 1.1, model="squarewell", convention=convention)
        assert th[measure]["choices"]["measure"] == measure
        assert th[measure]["A"] == float(k.A) and th[measure]["B"] == float(k.B)
        assert th[measure]["h_per_collision"] == pytest.approx(
            -float(k.A) * math.log(0.05) + float(k.B), rel=1e-14)
    assert th["paper"]["P_bound"] > th["flux"]["P_bound"] > 0  # slow pairs bind
    assert got["config"] == cfg.normalized() and got["config_hash"] == cfg.config_hash()
    assert got["thermostat"] == "none" and got["thermostat_every"] is None
    assert max(got["replay_mismatch"]) < 1e-10


def test_dry_gas_pairing_and_zero_exponents():
    """Elastic hard disks are symplectic: the spectrum pairs to zero, and 2D + 2 = 6
    exponents vanish (energy, time, D momenta, D translations)."""
    got = run_lyapunov(make({"collisions": 2000}, model="dry"))
    assert got["theory"]["model"] == "dry" and got["theory"]["eps"] == 0.0
    assert got["theory"]["paper"]["A"] == 0.5  # the dry A_2
    assert got["zero_exponents"] == 6
    assert got["pair_sum_max"] < 0.02 * got["lambda_max"]
    assert got["h_per_encounter"] == got["h_per_collision"]  # dry: every collision


def test_thermostat_spectrum_has_no_pairing_and_null_for_minus_infinity():
    got = run_lyapunov(make(thermostat="rescale"))
    assert got["pair_sum_max"] is None and got["thermostat"] == "rescale"
    assert got["thermostat_every"] == 4 and got["andersen_fraction"] is None
    # the kick annihilates the kinetic-energy direction: -inf, null in the summary
    assert got["exponents"][-1] is None and got["errors"][-1] is None
    assert all(x is not None for x in got["exponents"][:-1])
    a = run_lyapunov(make(thermostat="andersen", andersen_fraction=0.25))
    assert a["thermostat"] == "andersen" and a["andersen_fraction"] == 0.25
    assert a["temperature_end"] == pytest.approx(1.0, rel=1e-12)  # kicked back to T0


def test_minus_infinity_is_null_in_the_summary():
    cfg = make(thermostat="rescale")
    st = random_state(2, 16, 0.05 * math.pi / 4, temperature=1.0, seed=3, rcrit=1.1)
    res = lyapunov_spectrum(st, model="minimal", eloss=0.1, rcrit=1.1, collisions=600,
                            blocks=4, transient=100, seed=3, thermostat="rescale")
    lam = res.exponents.copy()
    lam[-1] = -math.inf
    err = res.errors.copy()
    err[-1] = math.nan
    got = _summary(dataclasses.replace(res, exponents=lam, errors=err), cfg, 1.0, 700)
    assert got["exponents"][-1] is None and got["errors"][-1] is None
    assert got["exponents"][:-1] == lam[:-1].tolist()
    json.dumps(got, allow_nan=False)


def test_k_below_the_full_spectrum_has_no_pair_sum():
    got = run_lyapunov(make({"k": 32}))
    assert len(got["exponents"]) == 32 and got["pair_sum_max"] is None


# -- files -----------------------------------------------------------------------------------
def test_files_summary_spectrum_config(tmp_path):
    cfg = make()
    got = run_lyapunov(cfg, out=tmp_path / "run")
    files = LyapunovFiles(tmp_path / "run")
    assert json.loads(files.summary.read_text()) == got
    assert load_config(files.config, kind=LyapunovConfig).config_hash() == cfg.config_hash()
    rows = np.loadtxt(files.spectrum, delimiter=",", skiprows=1)
    assert rows.shape == (64, 3 + 4)
    assert rows[:, 1].tolist() == got["exponents"] and rows[:, 2].tolist() == got["errors"]
    # the error bar is the standard error of the block exponents the file holds
    assert np.allclose(rows[:, 3:].std(axis=1, ddof=1) / 2.0, rows[:, 2], rtol=1e-12)
    assert files.checkpoint.exists()
    with pytest.raises(ParameterError) as e:  # a second run would overwrite the first
        run_lyapunov(cfg, out=tmp_path / "run")
    assert e.value.name == "out"
    again = run_lyapunov(cfg, out=tmp_path / "run", resume=True)  # finished: same summary
    assert physics(again) == physics(got)


def test_bad_input_writes_nothing(tmp_path):
    # valid as a configuration, refused by the engine (r_crit = sigma is a sticky contact)
    with pytest.raises(ParameterError) as e:
        run_lyapunov(make(rcrit=1.0), out=tmp_path / "run")
    assert e.value.name == "rcrit" and not (tmp_path / "run").exists()
    with pytest.raises(ParameterError) as e:
        run_lyapunov(make(), out=tmp_path / "r2", checkpoint_seconds=0)
    assert e.value.name == "checkpoint_seconds" and not (tmp_path / "r2").exists()
    with pytest.raises(ParameterError) as e:
        run_lyapunov(make(), resume=True)
    assert e.value.name == "out"
    with pytest.raises(ParameterError) as e:
        run_lyapunov({"dim": 2})
    assert e.value.name == "config"
    (tmp_path / "afile").write_text("x")
    with pytest.raises(ParameterError) as e:
        run_lyapunov(make(), out=tmp_path / "afile")
    assert e.value.name == "out"


# -- interrupted and resumed runs ------------------------------------------------------------
def stop_after(collisions):
    def progress(info):
        return info["collisions"] >= collisions
    return progress


@pytest.mark.parametrize("over", [{}, {"thermostat": "andersen"}, {"model": "dry"}])
def test_stop_and_resume_is_bitwise(tmp_path, over):
    cfg = make({"chunk": 100}, **over)  # pieces of at most 100 collisions
    full = run_lyapunov(cfg)
    with pytest.raises(RunInterrupted) as ri:
        run_lyapunov(cfg, out=tmp_path / "run", progress=stop_after(300))
    files = LyapunovFiles(tmp_path / "run")
    assert ri.value.exact and ri.value.checkpoint == files.checkpoint
    assert "--resume" in str(ri.value) and str(files.dir) in str(ri.value)
    assert 300 <= ri.value.collisions < 400
    assert not files.summary.exists()
    resumed = run_lyapunov(cfg, out=tmp_path / "run", resume=True)
    assert physics(resumed) == physics(full)


def test_resume_refuses_another_configuration_and_a_damaged_checkpoint(tmp_path):
    cfg = make({"chunk": 100})
    with pytest.raises(RunInterrupted):
        run_lyapunov(cfg, out=tmp_path / "run", progress=stop_after(200))
    with pytest.raises(ParameterError) as e:
        run_lyapunov(make({"chunk": 100}, eloss=0.2), out=tmp_path / "run", resume=True)
    assert e.value.name == "config" and "eloss: 0.1 in the run, 0.2 given" in str(e.value)
    sim_dir = tmp_path / "simulate"  # a directory holding another command's run
    run_config(RunConfig.from_dict({**{k: BASE[k] for k in ("dim", "n", "density", "model",
                                                           "eloss", "rcrit", "temperature",
                                                           "seed")},
                                    "collisions": 100, "output": {"dir": str(sim_dir)}}))
    with pytest.raises(ParameterError) as e:
        run_lyapunov(cfg, out=sim_dir, resume=True)
    assert "not a tangent run's: lyapunov: a required key" in str(e.value)
    ck = LyapunovFiles(tmp_path / "run").checkpoint
    raw = bytearray(ck.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    ck.write_bytes(bytes(raw))
    with pytest.raises(CheckpointCorruptError):
        run_lyapunov(cfg, out=tmp_path / "run", resume=True)


@pytest.mark.skipif(signal.getsignal(signal.SIGINT) is not signal.default_int_handler,
                    reason="SIGINT is not Python's default handler here")
def test_ctrl_c_checkpoints_at_a_piece_boundary(tmp_path):
    cfg = make({"chunk": 50})
    full = run_lyapunov(cfg)
    sent = []

    def progress(info):
        if info["collisions"] >= 250 and not sent:
            sent.append(info["collisions"])
            os.kill(os.getpid(), signal.SIGINT)  # a real Ctrl-C

    with pytest.raises(RunInterrupted) as ri:
        run_lyapunov(cfg, out=tmp_path / "run", progress=progress)
    assert ri.value.collisions == sent[0]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert read_checkpoint(ri.value.checkpoint, as_arrays=True)["done"] == sent[0]
    assert physics(run_lyapunov(cfg, out=tmp_path / "run", resume=True)) == physics(full)


KILLED = textwrap.dedent("""
    import sys, time
    from wetgas.runs.config import LyapunovConfig, read_toml
    from wetgas.runs.lyapunov import run_lyapunov
    cfg = LyapunovConfig.from_dict(read_toml(sys.argv[1]))
    def slow(info):  # the test harness slows the run down so that it can be killed
        time.sleep(0.003)
    run_lyapunov(cfg, out=sys.argv[2], progress=slow, checkpoint_every=100)
""")


def test_kill_minus_9_then_resume_is_bitwise(tmp_path):
    cfg = make({"collisions": 1500, "chunk": 20}, thermostat="andersen")
    full = run_lyapunov(cfg)
    (tmp_path / "cfg.toml").write_text(cfg.to_toml())
    out = tmp_path / "run"
    files = LyapunovFiles(out)
    proc = subprocess.Popen([sys.executable, "-c", KILLED, str(tmp_path / "cfg.toml"),
                             str(out)], stderr=subprocess.PIPE)
    done = 0
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if files.checkpoint.exists():
                try:
                    done = int(read_checkpoint(files.checkpoint, as_arrays=True)["done"])
                except (CheckpointCorruptError, OSError, KeyError):
                    done = 0  # caught between two writes: never, but do not fail on it
                if done >= 200:
                    break
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL, err.decode()
    assert 200 <= done < 1600 and not files.summary.exists()
    resumed = run_lyapunov(cfg, out=out, resume=True)
    assert physics(resumed) == physics(full)


def test_progress_reports_phases_and_eta():
    seen = []
    run_lyapunov(make({"chunk": 50}), progress=seen.append)
    phases = [i["phase"] for i in seen]
    assert phases[0] == "transient" and "measure" in phases and phases[-1] == "done"
    assert seen[-1]["fraction"] == 1.0 and seen[-1]["collisions"] == 700
    assert seen[-1]["target_collisions"] == 700
    assert all(i["eta_s"] is not None and i["eta_s"] >= 0 for i in seen[1:])


def test_theory_prediction_models():
    assert theory_prediction(make(model="extended", steps=4))["model"] == "extended"
    dry = theory_prediction(make(model="dry"))
    assert dry["paper"]["P_bound"] == 0.0 and dry["flux"]["A"] == 0.5


def test_max_spread_is_a_key_of_the_table_and_reaches_the_driver():
    """The precision guard's message names max_spread: a user can set it (the driver's
    trajectory does not depend on the QR schedule, so h barely moves), and a config
    without it keeps its hash."""
    plain, tight = make(), make({"max_spread": 8.0})
    assert "max_spread" not in plain.normalized()["lyapunov"]
    assert tight.normalized()["lyapunov"]["max_spread"] == 8.0
    assert tight.config_hash() != plain.config_hash()
    a, b = run_lyapunov(plain), run_lyapunov(tight)
    assert b["ks_entropy"] == pytest.approx(a["ks_entropy"], rel=1e-9)
    for bad in (0.5, 40.0, math.nan):
        with pytest.raises(ParameterError) as e:
            make({"max_spread": bad})
        assert e.value.name == "lyapunov.max_spread"
