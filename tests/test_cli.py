"""The CLI: machine-readable output with the documented keys, clear errors on bad input."""

import json

import numpy as np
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


def test_kse_json_keys_and_density():
    res = run("theory", "kse", "--dim", 2, "--eps", 0.2, "--rcrit", 1.0, "--density", 0.01,
              "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    for key in ("A", "B", "P_bound", "C_D", "C_tilde_D", "h_per_collision"):
        assert key in out
    # A = 1/2 + P_bound/2 and h = -A ln(n) + B, from the printed numbers themselves
    assert out["A"] == pytest.approx(0.5 + out["P_bound"] / 2, rel=1e-12)
    assert out["h_per_collision"] == pytest.approx(-out["A"] * np.log(0.01) + out["B"])


def test_kse_flux_measure_capture_probability_at_short_bridges():
    # Collision-weighted pairs at r_crit = sigma are captured iff their normal relative
    # speed is below v_loss; the normal speed of a flux-weighted collision has density
    # propto g_n exp(-m g_n^2/4T) in any D, so P_bound = 1 - exp(-E_loss/T).
    for dim in (2, 3):
        res = run("theory", "kse", "--dim", dim, "--eps", 0.7, "--rcrit", 1.0,
                  "--measure", "flux", "--json")
        assert json.loads(res.stdout)["P_bound"] == pytest.approx(1 - np.exp(-0.7), rel=1e-9)


def test_pair_json():
    res = run("theory", "pair", "--dim", 2, "--json")
    out = json.loads(res.stdout)
    assert out["mean_xi_over_l"] == pytest.approx(0.71, abs=0.005)
    assert out["mean_ln_xi_over_l"] == pytest.approx(-1.016, abs=0.001)


@pytest.mark.parametrize(
    "args, name",
    [
        (("theory", "kse", "--dim", 2, "--eps", -0.1, "--rcrit", 1.0), "eps"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 0.99), "rcrit"),
        (("theory", "kse", "--dim", 1, "--eps", 0.1, "--rcrit", 1.0), "dim"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--model", "wet"),
         "model"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--measure", "x"),
         "measure"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--density", 0),
         "density"),
        (("theory", "pair", "--dim", 0), "dim"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--bound-time", "x"),
         "bound_time"),
    ],
)
def test_theory_bad_input(args, name):
    res = run(*args)
    assert res.exit_code == 2
    assert f"invalid {name}" in res.stderr


def test_paper_check_json():
    res = run("theory", "paper-check", "--json")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)
    assert all(set(r) == {"quantity", "paper", "computed", "agrees", "note"} for r in rows)
    by_name = {r["quantity"]: r for r in rows}
    # the paper's small-eps constant is wrong; its dry B_2 is right
    assert by_name["small eps: constant C in A_2 = 1/2 + eps(C - ln(eps)/4)"]["agrees"] is False
    assert by_name["B_2, dry limit, this method"]["agrees"] is True


def test_kse_bound_time_shifts_only_b():
    base = json.loads(run("theory", "kse", "--dim", 3, "--eps", 1, "--rcrit", 1.1,
                          "--json").stdout)
    logm = json.loads(run("theory", "kse", "--dim", 3, "--eps", 1, "--rcrit", 1.1,
                          "--bound-time", "log-mean", "--json").stdout)
    assert logm["A"] == base["A"]
    # <ln t3> of an exponential is ln<t3> - gamma_Euler: B shifts by -gamma_E P_bound / 2
    assert logm["B"] - base["B"] == pytest.approx(-np.euler_gamma * base["P_bound"] / 2,
                                                  rel=1e-9)
