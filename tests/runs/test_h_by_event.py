"""``lyapunov.h_by_event`` in the run layer and ``wetgas lyapunov --h-by-event``: the
hash of configurations without it, the summary keys, the table, resume."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from wetgas.cli.main import app
from wetgas.runs.config import ConfigError, LyapunovConfig
from wetgas.runs.lyapunov import WALL_KEYS, run_lyapunov
from wetgas.runs.simulate import RunInterrupted
from wetgas.tangent.spectrum import H_CLASSES

pytestmark = pytest.mark.usefixtures("warm_engine")

BASE = dict(dim=2, n=16, density=0.05, model="minimal", eloss=0.3, rcrit=1.1,
            temperature=1.0, seed=3)
#: The hash of BASE with this table before the key existed (tests/runs/test_full_method)
OLD = "19495ba12f5da59e7da356f252a7ccd141bed9aa615db3a040f347ef7ad9640b"


def make(**lyap):
    return LyapunovConfig.from_dict({**BASE, "eloss": 0.1, "lyapunov": {
        "transient": 100, "collisions": 600, "blocks": 4, **lyap}})


def test_false_keeps_the_old_hash_and_true_is_another_run():
    assert make().config_hash() == OLD
    assert make(h_by_event=False).config_hash() == OLD
    assert "h_by_event" not in make(h_by_event=False).normalized()["lyapunov"]
    assert make(h_by_event=True).config_hash() != OLD
    with pytest.raises(ConfigError, match="h_by_event"):
        make(h_by_event="yes")


def test_the_summary_splits_ks_entropy_and_keeps_the_spectrum(tmp_path):
    plain = run_lyapunov(make())
    assert plain["h_by_event"] is None and plain["h_by_event_check"] is None
    split = run_lyapunov(make(h_by_event=True))
    assert split["exponents"] == plain["exponents"]
    parts, errs = split["h_by_event"], split["h_by_event_error"]
    assert list(parts) == list(H_CLASSES) == list(errs)
    assert abs(sum(parts.values()) - split["ks_entropy"]) < 1e-6 * split["ks_entropy"]
    assert abs(split["h_by_event_check"]["residual"]) < 1e-8 * split["ks_entropy"]
    # interrupted after the first piece and resumed: the same split
    out = tmp_path / "run"
    cfg = make(h_by_event=True, chunk=200)
    whole = run_lyapunov(cfg)
    with pytest.raises(RunInterrupted):
        run_lyapunov(cfg, out=out, progress=lambda info: True)
    back = run_lyapunov(cfg, out=out, resume=True)
    assert {k: v for k, v in back.items() if k not in WALL_KEYS} == {
        k: v for k, v in whole.items() if k not in WALL_KEYS}


def test_the_flag_reaches_json_and_the_table():
    flags = ["lyapunov", "--dim", "2", "--n", "16", "--density", "0.05", "--model",
             "minimal", "--eloss", "0.3", "--rcrit", "1.1", "--temperature", "1",
             "--transient", "100", "--collisions", "600", "--blocks", "4", "--seed", "3",
             "--h-by-event"]
    res = CliRunner().invoke(app, [*flags, "--json"])
    assert res.exit_code == 0, res.output
    got = json.loads(res.stdout)
    assert got["config"]["lyapunov"]["h_by_event"] is True
    assert abs(sum(got["h_by_event"].values()) - got["ks_entropy"]) < 1e-6 * got["ks_entropy"]
    table = CliRunner().invoke(app, flags)
    assert table.exit_code == 0 and "h_by_event flight_free" in table.stdout
    assert "h_by_event check" in table.stdout
