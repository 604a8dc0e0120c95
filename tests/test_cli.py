"""The CLI: machine-readable output with the documented keys, clear errors on bad input."""

import json
import math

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
        (("theory", "vcrit", "--model", "minimal", "--rcrit", 0.9, "--b", 0.5), "--rcrit"),
        (("theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", 1.2), "--b"),
        (("theory", "vcrit", "--model", "minimal", "--rcrit", 1.5, "--b", -0.1), "--b"),
        (("theory", "vcrit", "--model", "sticky", "--rcrit", 1.5, "--b", 0.5), "--model"),
        (("theory", "vcrit", "--model", "minimal", "--rcrit", "nan", "--b", 0.5), "--rcrit"),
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
    for key in ("A", "B", "B_error", "P_bound", "C_D", "C_bound", "C_tilde_D",
                "h_per_collision", "warnings", "accuracy"):
        assert key in out
    # every choice is named, and the default is the best estimate
    assert {k: out[k] for k in ("convention", "measure", "bound_time", "dimer", "c_eps")} == {
        "convention": "best", "measure": "flux", "bound_time": "kinetic", "dimer": "exact",
        "c_eps": 1.0}
    assert out["accuracy"] == "accurate" and out["warnings"] == [] and res.stderr == ""
    # A = 1/2 + P_bound/2 and h = -A ln(n) + B, from the printed numbers themselves; B is
    # rounded to the decimal of its error estimate
    assert out["A"] == pytest.approx(0.5 + out["P_bound"] / 2, rel=1e-12)
    assert 0 < out["B_error"] < 1e-6
    assert out["h_per_collision"] == pytest.approx(-out["A"] * np.log(0.01) + out["B"],
                                                   abs=10 * out["B_error"])
    decimals = math.ceil(-math.log10(out["B_error"]))
    assert out["B"] == round(out["B"], decimals)
    from wetgas.theory import kse

    exact = float(kse.kse_coefficients(2, 0.2, 1.0, quadrature=kse.refined(kse.ACCURATE)).B)
    assert abs(out["B"] - exact) <= out["B_error"] + 0.5 * 10.0 ** -decimals


def test_kse_paper_convention_and_accuracy():
    paper = json.loads(run("theory", "kse", "--dim", 3, "--eps", 0.4, "--rcrit", 1.1,
                           "--convention", "paper", "--accuracy", "fast", "--json").stdout)
    assert {k: paper[k] for k in ("measure", "bound_time", "dimer", "c_eps")} == {
        "measure": "paper", "bound_time": "paper", "dimer": "paper", "c_eps": 0.5}
    from wetgas.theory import kse

    ref = kse.kse_coefficients(3, 0.4, 1.1, convention="paper", quadrature=kse.FAST)
    assert paper["B"] == pytest.approx(float(ref.B), abs=paper["B_error"])
    assert paper["C_bound"] == pytest.approx(kse.c_tilde_constant(3), rel=1e-14)
    fast_err = paper["B_error"]
    acc = json.loads(run("theory", "kse", "--dim", 3, "--eps", 0.4, "--rcrit", 1.1,
                         "--convention", "paper", "--json").stdout)
    # the accurate rule agrees with the fast one within the fast one's estimated error
    assert abs(acc["B"] - paper["B"]) < 3 * fast_err
    # an explicit choice overrides the convention's
    mixed = json.loads(run("theory", "kse", "--dim", 3, "--eps", 0.4, "--rcrit", 1.1,
                           "--convention", "paper", "--measure", "flux", "--accuracy",
                           "fast", "--json").stdout)
    assert mixed["measure"] == "flux" and mixed["bound_time"] == "paper"


def test_kse_outside_the_dilute_domain_warns_or_refuses():
    base = ("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1, "--accuracy", "fast")
    res = run(*base, "--density", 5, "--json")  # the h = -1.75
    assert res.exit_code == 2 and "invalid --density = 5.0" in res.stderr
    assert res.stdout == ""
    res = run(*base, "--density", 0.28, "--json")  # h < 0 below the refusal density
    out = None if res.exit_code else json.loads(res.stdout)
    assert res.exit_code == 2 or out["h_per_collision"] >= 0
    res = run(*base, "--density", 0.2, "--json")
    assert res.exit_code == 0
    out = json.loads(res.stdout)
    assert len(out["warnings"]) == 1 and "0.2" in out["warnings"][0]
    assert "warning:" in res.stderr
    res = run("theory", "kse", "--dim", 2, "--eps", 2, "--rcrit", 1, "--accuracy", "fast",
              "--json")
    assert res.exit_code == 0 and "T >> E_loss" in json.loads(res.stdout)["warnings"][0]


def test_kse_flux_measure_capture_probability_at_short_bridges():
    # Collision-weighted pairs at r_crit = sigma are captured iff their normal relative
    # speed is below v_loss; the normal speed of a flux-weighted collision has density
    # propto g_n exp(-m g_n^2/4T) in any D, so P_bound = 1 - exp(-E_loss/T).
    for dim in (2, 3):
        res = run("theory", "kse", "--dim", dim, "--eps", 0.7, "--rcrit", 1.0,
                  "--accuracy", "fast", "--json")
        assert json.loads(res.stdout)["P_bound"] == pytest.approx(1 - np.exp(-0.7), rel=1e-9)


def test_pair_json():
    res = run("theory", "pair", "--dim", 2, "--measure", "paper", "--json")
    out = json.loads(res.stdout)
    assert out["mean_xi_over_l"] == pytest.approx(0.71, abs=0.005)
    assert out["mean_ln_xi_over_l"] == pytest.approx(-1.016, abs=0.001)
    out = json.loads(run("theory", "pair", "--dim", 2, "--json").stdout)  # flux default
    assert out["measure"] == "flux" and out["mean_xi_over_l"] == pytest.approx(0.7993,
                                                                              abs=1e-4)


@pytest.mark.parametrize(
    "args, name",
    [
        (("theory", "kse", "--dim", 2, "--eps", -0.1, "--rcrit", 1.0), "--eps"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 0.99), "--rcrit"),
        (("theory", "kse", "--dim", 1, "--eps", 0.1, "--rcrit", 1.0), "--dim"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--model", "wet"),
         "--model"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--measure", "x"),
         "--measure"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--density", 0),
         "--density"),
        (("theory", "pair", "--dim", 0), "--dim"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--bound-time", "x"),
         "--bound-time"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--convention", "x"),
         "--convention"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--dimer", "x"),
         "--dimer"),
        (("theory", "kse", "--dim", 2, "--eps", 0.1, "--rcrit", 1.0, "--accuracy", "x"),
         "--accuracy"),
        (("theory", "kse", "--dim", 4, "--eps", 0.1, "--rcrit", 1.0), "--dim"),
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
    args = ("theory", "kse", "--dim", 3, "--eps", 1, "--rcrit", 1.1, "--convention", "paper",
            "--accuracy", "fast", "--json")
    base = json.loads(run(*args).stdout)
    logm = json.loads(run(*args, "--bound-time", "log-mean").stdout)
    assert logm["A"] == base["A"]
    # <ln t3> of an exponential is ln<t3> - gamma_Euler: B shifts by -gamma_E P_bound / 2
    # (each B is rounded to the decimal of its error estimate)
    assert logm["B"] - base["B"] == pytest.approx(-np.euler_gamma * base["P_bound"] / 2,
                                                  abs=2 * base["B_error"])


def test_paper_check_fits_the_terminal():
    res = runner.invoke(app, ["theory", "paper-check"], env={"COLUMNS": "80"})
    assert res.exit_code == 0, res.output
    assert max(len(x) for x in res.stdout.splitlines()) <= 80
    from wetgas.cli.tables import fitted_table
    from wetgas.theory.paper_check import two_body_rows

    rows = two_body_rows()
    cols = ["quantity", "paper", "computed", "agrees", "note"]
    for width in (40, 60, 100, 400):
        text = fitted_table(rows, cols, width, wrap_first=("note", "quantity"))
        assert max(len(x) for x in text.splitlines()) <= width
        # nothing is lost: every word of every quantity and note is still there
        words = set(text.split())
        for row in rows:
            assert set(row["quantity"].split()) <= words
            assert set(row["note"].split()) <= words


def test_figures_render_and_the_kse_figure_names_its_offset(tmp_path, figure_problems):
    res = run("figures", "--out", tmp_path, "--only", "fig2_effective_potential",
              "--only", "fig_relative_motion", "--only", "fig_delta_A")
    assert res.exit_code == 0, res.output
    assert len(list(tmp_path.glob("*.png"))) == 3 and len(list(tmp_path.glob("*.pdf"))) == 3
    # fig_kse_measured on synthetic data 1.2 above the theory: the note says +1.20 and the
    # grey line is labelled as the literature's, not these data
    from wetgas.figures.simulation import kse_measured

    x = np.log(1 / np.array([0.03, 0.1]))
    theory = {m: {"A": [0.5, 0.55], "B": [-0.5, -0.6]} for m in ("paper", "flux")}
    h = [list(0.5 * x - 0.5 + 1.2), list(0.55 * x - 0.6 + 1.3)]
    fig = kse_measured({"eps": [0.0, 0.1], "density": [0.03, 0.1], "h": h,
                        "h_err": [[0.01, 0.01]] * 2, "theory": theory,
                        "dry_literature": {"A": 0.5, "B": 0.679},
                        "params": {"dim": 2, "n": 36, "rcrit": 1.1, "model": "square well",
                                   "thermostat": "rescale", "collisions": 800,
                                   "transient": 80, "blocks": 4, "seed": 3}})
    notes = [t.get_text() for t in fig.axes[0].texts if t.get_gid() == "conclusion"]
    assert any("+1.20 above the theory" in t for t in notes)
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert any("literature" in t and "not these data" in t for t in texts)
    assert figure_problems(fig) == []
    assert "wet" in fig.axes[1].get_ylabel() and "h_" in fig.axes[1].get_ylabel()
