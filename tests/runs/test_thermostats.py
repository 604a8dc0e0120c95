"""Thermostats named everywhere (issue 9 section 2): the TOML keys and their hashes, the
simulate driver and CLI passing them to the engine, the summaries reporting them, and
what the kicks do to the velocity distribution."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from wetgas.cli.main import app
from wetgas.errors import ParameterError
from wetgas.runs.config import ConfigError, RunConfig
from wetgas.runs.simulate import run_config
from wetgas.sim.engine import Simulation
from wetgas.sim.initial import random_state

pytestmark = pytest.mark.usefixtures("warm_engine")

BASE = dict(dim=2, n=64, phi=0.1, model="minimal", eloss=0.5, rcrit=1.1, temperature=1.0,
            collisions=1000, seed=5)
WALL = {"wall_s", "collisions_per_s", "events_per_s"}


def make(**over):
    return RunConfig.from_dict({**BASE, **over})


def physics(d):
    return {k: v for k, v in d.items() if k not in WALL}


def test_true_and_rescale_are_one_configuration_with_the_old_hash():
    old = {**BASE, "restitution": 1.0, "thermostat": True, "warmup_collisions": 0,
           "output": None}
    old.pop("output")  # the hash leaves the [output] table out
    # the hash a thermostatted configuration had before the thermostat had names
    canonical = json.dumps(old, sort_keys=True, separators=(",", ":"))
    expected = hashlib.sha256(canonical.encode()).hexdigest()
    for spelling in (True, "rescale"):
        c = make(thermostat=spelling)
        assert c.thermostat is True and c.thermostat_kind == "rescale"
        assert c.config_hash() == expected
    assert make(thermostat="rescale", thermostat_every=64).config_hash() == expected
    assert make(thermostat="rescale", thermostat_every=32).config_hash() != expected
    assert make(thermostat="none").config_hash() == make().config_hash()
    assert make(thermostat="none").thermostat is False


def test_andersen_fraction_default_is_part_of_the_normal_form():
    a = make(thermostat="andersen")
    assert a.andersen_fraction == 0.1 and a.thermostat_kind == "andersen"
    assert a.config_hash() == make(thermostat="andersen", andersen_fraction=0.1).config_hash()
    assert a.config_hash() != make(thermostat="andersen", andersen_fraction=0.2).config_hash()
    back = RunConfig.from_dict(__import__("tomllib").loads(a.to_toml()))
    assert back == a


@pytest.mark.parametrize("over, key", [
    ({"thermostat": "Andersen"}, "thermostat"),
    ({"thermostat": 0}, "thermostat"),
    ({"thermostat_every": 10}, "thermostat_every"),
    ({"thermostat": True, "thermostat_every": 0}, "thermostat_every"),
    ({"andersen_fraction": 0.5}, "andersen_fraction"),
    ({"thermostat": "rescale", "andersen_fraction": 0.5}, "andersen_fraction"),
    ({"thermostat": "andersen", "andersen_fraction": 1.5}, "andersen_fraction"),
    ({"thermostat": "andersen", "andersen_fraction": float("nan")}, "andersen_fraction"),
])
def test_thermostat_rejections(over, key):
    with pytest.raises(ConfigError) as e:
        make(**over)
    assert e.value.name == key


def test_simulate_passes_the_thermostat_to_the_engine_and_reports_it():
    """The driver's run equals the engine's own, built by hand with the same kicks."""
    st = random_state(2, 64, 0.1, temperature=1.0, seed=5, rcrit=1.1)
    for over, engine_kw in [
        ({"thermostat": "rescale", "thermostat_every": 16},
         {"thermostat": "rescale", "thermostat_every": 16}),
        ({"thermostat": "andersen", "thermostat_every": 50, "andersen_fraction": 0.25},
         {"thermostat": "andersen", "chunk": 50, "andersen_fraction": 0.25}),
    ]:
        got = run_config(make(**over))
        sim = Simulation(st.copy(), model="minimal", eloss=0.5, rcrit=1.1, temperature=1.0,
                         seed=5, **engine_kw)
        sim.mark()
        sim.run(collisions=1000)
        assert physics(got) == physics(sim.summary())
        assert got["thermostat"] == over["thermostat"]
        assert got["thermostat_every"] == over["thermostat_every"]
    plain = run_config(make())
    assert (plain["thermostat"], plain["thermostat_every"], plain["andersen_fraction"]) == (
        "none", None, None)
    default = run_config(make(thermostat=True))
    assert default["thermostat"] == "rescale" and default["thermostat_every"] == 64


def test_andersen_every_is_the_chunk_and_a_different_chunk_is_refused():
    cfg = make(thermostat="andersen", thermostat_every=50)
    assert physics(run_config(cfg)) == physics(
        run_config(make(thermostat="andersen"), chunk=50))
    assert physics(run_config(cfg, chunk=50)) == physics(run_config(cfg))
    with pytest.raises(ParameterError) as e:
        run_config(cfg, chunk=64)
    assert e.value.name == "chunk" and "thermostat_every = 50" in e.value.allowed


def test_cli_flags():
    runner = CliRunner()
    args = ["simulate", "--dim", "2", "--n", "64", "--phi", "0.1", "--model", "minimal",
            "--eloss", "0.5", "--rcrit", "1.1", "--temperature", "1", "--collisions",
            "1000", "--seed", "5", "--json"]
    res = runner.invoke(app, [*args, "--thermostat", "andersen", "--thermostat-every", "50",
                              "--andersen-fraction", "0.25"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert (out["thermostat"], out["thermostat_every"], out["andersen_fraction"]) == (
        "andersen", 50, 0.25)
    assert physics(out) == physics(run_config(make(thermostat="andersen",
                                                   thermostat_every=50,
                                                   andersen_fraction=0.25)))
    res = runner.invoke(app, [*args, "--thermostat", "warm"])
    assert res.exit_code == 2 and "thermostat" in res.stderr


def _kurtosis_blocks(sim, blocks=8, per_block=5, every=200):
    """Block means of <v^4> / <v^2>^2 over D (D + 2) / D^2 = 2 in 2-D (1 for Maxwell),
    from snapshots every ``every`` collisions."""
    k = []
    for _ in range(blocks * per_block):
        sim.run(collisions=every)
        v2 = np.sum(sim.state().vel ** 2, axis=1)
        k.append(float(np.mean(v2 * v2) / np.mean(v2) ** 2) / 2.0)
    b = np.array(k).reshape(blocks, per_block).mean(axis=1)
    return b.mean(), b.std(ddof=1) / np.sqrt(blocks)


def test_andersen_restores_maxwell_where_rescaling_keeps_the_bridges_shape():
    """A wet 2-D gas at E_loss/T = 0.5, kicks every 100 collisions: the rescaled gas's
    single-grain distribution moves away from Maxwell's (slow grains held in bridges),
    the Andersen-kicked one (every grain re-drawn about once per two of its collisions,
    as docs/user-guide.md advises) stays at it within its error bar.

    The reference is Maxwell's normalised kurtosis, 1; both runs start from the same
    Maxwell state; error bars from 8 blocks of 5 snapshots.
    """
    st = random_state(2, 400, 0.1, temperature=1.0, seed=2, rcrit=1.1)
    common = dict(model="minimal", eloss=0.5, rcrit=1.1, temperature=1.0, seed=2)
    resc = Simulation(st.copy(), thermostat="rescale", thermostat_every=100, **common)
    ander = Simulation(st.copy(), thermostat="andersen", chunk=100, andersen_fraction=0.25,
                       **common)
    resc.run(collisions=20_000)
    ander.run(collisions=20_000)
    kr, er = _kurtosis_blocks(resc)
    ka, ea = _kurtosis_blocks(ander)
    assert kr - 1.0 > 5 * er        # rescaling: Maxwell excluded
    assert abs(ka - 1.0) < 3 * ea   # Andersen: consistent with Maxwell
