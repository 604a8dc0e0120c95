"""The CLI: machine-readable output with the documented keys, clear errors on bad input."""

import json

import pytest
from typer.testing import CliRunner

from wetgas.cli.main import app

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_vcrit_json_minimal_is_the_closed_form():
    res = run("theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", 0.6, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    # b = 0.6, r_c = 1.5: 1/sqrt(1 - 0.16) computed by hand
    assert out["v_crit"] == pytest.approx(1.0 / 0.916515138991168, rel=1e-12)


def test_vcrit_readable_table():
    res = run("theory", "vcrit", "--model", "extended", "--rcrit", 2, "--b", 0.5)
    assert res.exit_code == 0
    assert "v_crit" in res.stdout


@pytest.mark.parametrize(
    "args, name",
    [
        (("theory", "vcrit", "--model", "minimal", "--rcrit", 0.9, "--b", 0.5), "r_crit"),
        (("theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", 1.2), "b"),
        (("theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", -0.1), "b"),
        (("theory", "vcrit", "--model", "sticky", "--rcrit", 1.5, "--b", 0.5), "model"),
        (("theory", "vcrit", "--model", "minimal", "--rcrit", "nan", "--b", 0.5), "r_crit"),
    ],
)
def test_vcrit_bad_input_names_the_parameter(args, name):
    res = run(*args)
    assert res.exit_code == 2
    assert f"invalid {name}" in res.stderr
    assert res.stdout == ""
