"""``wetgas ensemble``: the issue's JSON keys, the files under --out, bad input."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from wetgas.analysis.measure import JSON_KEYS
from wetgas.cli.main import app

runner = CliRunner()
BASE = ["ensemble", "--dim", "2", "--n", "64", "--density", "0.02", "--temperature", "1",
        "--collisions", "3000", "--seed", "1"]


def test_json_keys_and_files(tmp_path, warm_engine):
    import xarray as xr

    res = runner.invoke(app, BASE + ["--model", "dry", "--out", str(tmp_path / "o"), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert tuple(doc) == JSON_KEYS
    assert set(doc["paper_prediction"]) == {"mean_xi_over_l", "mean_ln_xi_over_l"}
    assert doc["paper_prediction"]["mean_xi_over_l"] == pytest.approx(0.711959, abs=1e-6)
    assert doc["encounters"] > 2500
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["mean_xi_over_l"] == doc["mean_xi_over_l"]
    ds = xr.open_dataset(tmp_path / "o" / "histograms.nc", engine="h5netcdf")
    dx = float(ds["x_over_l"][1] - ds["x_over_l"][0])
    assert float(ds["pdf_x_over_l"].sum()) * dx == pytest.approx(1.0, abs=0.02)
    assert int(ds["count_b"].sum()) == doc["encounters"]
    ds.close()


def test_wet_summary_has_the_cycle_classes(tmp_path, warm_engine):
    res = runner.invoke(app, BASE + ["--model", "minimal", "--eloss", "0.3", "--rcrit", "1.1",
                                     "--thermostat", "rescale", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    wet = json.loads((tmp_path / "summary.json").read_text())["wet"]
    assert 0 < wet["bound_fraction"] < 1
    assert wet["captures"] >= wet["closed_cycles"] > 0
    # the bound and binding statistics are in --json and the table too (issue 19)
    wet_args = BASE + ["--model", "minimal", "--eloss", "0.3", "--rcrit", "1.1",
                       "--thermostat", "rescale"]
    doc = json.loads(runner.invoke(app, wet_args + ["--json"]).stdout)
    assert tuple(doc) == (*JSON_KEYS, "wet") and doc["wet"] == wet
    table = runner.invoke(app, wet_args).stdout
    assert "wet.bound_fraction" in table and "wet.bind_probability_free" in table


@pytest.mark.parametrize("extra, name", [(["--model", "wet"], "--model"),
                                         (["--model", "dry", "--phi", "0.1"], "--phi/--density"),
                                         (["--model", "minimal"], "--eloss"),
                                         (["--model", "dry", "--thermostat", "hot"],
                                          "--thermostat"),
                                         (["--model", "dry", "--seed", "-1"], "--seed"),
                                         (["--model", "dry", "--n", "-3"], "--n")])
def test_bad_input_exit_2_nothing_written(tmp_path, extra, name):
    res = runner.invoke(app, BASE + extra + ["--out", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert name in res.output
    assert not (tmp_path / "o").exists()
