"""The ``wetgas`` command line: a thin layer that parses, validates, calls the API, prints.

Every command has ``--json`` for scripts (one JSON document on stdout) and a readable
table otherwise.  Bad input exits with status 2 and a message naming the parameter.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import typer

from wetgas.cli.ensemble import ensemble
from wetgas.cli.errors import handle_errors
from wetgas.cli.lyapunov import lyapunov
from wetgas.cli.simulate import simulate
from wetgas.cli.sweep import sweep_app
from wetgas.errors import ParameterError, check_dimension, check_range
from wetgas.io.text import dumps, key_values, table

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Physics of dilute wet granular gases (Capillary Model).")
theory_app = typer.Typer(no_args_is_help=True,
                         help="Analytic theory: critical velocity, pair ensemble, KS entropy.")
app.add_typer(theory_app, name="theory")
app.command("simulate")(simulate)
app.command("lyapunov")(lyapunov)
app.add_typer(sweep_app, name="sweep")
app.command("ensemble")(ensemble)


def _version(value: bool):
    if value:
        import wetgas

        typer.echo(f"wetgas {wetgas.__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the version and exit")):
    """Physics of dilute wet granular gases (Capillary Model)."""

MEASURES = ("paper", "flux")


def _emit(result, as_json: bool, render):
    if as_json:
        typer.echo(dumps(result))
    else:
        typer.echo(render(result))


def _check_measure(measure: str) -> str:
    if measure not in MEASURES:
        raise ParameterError("measure", measure, "one of " + ", ".join(MEASURES))
    return measure


@theory_app.command("vcrit")
@handle_errors
def theory_vcrit(
    model: str = typer.Option(..., help="minimal | extended | squarewell"),
    rcrit: float = typer.Option(..., help="rupture distance r_crit / sigma (>= 1)"),
    b: float = typer.Option(..., help="impact parameter b / sigma, in [0, 1]"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Critical relative speed v_crit(b) in units of v_loss (bound below, scattered above)."""
    from wetgas.models.bridge import model_from_name
    from wetgas.models.critical import v_crit

    check_range("b", b, 0.0, 1.0)
    mod = model_from_name(model, rcrit)
    value = float(v_crit(mod, b))
    result = {"model": model, "r_crit": rcrit, "b": b, "v_crit": value,
              "units": "v_crit in v_loss, b and r_crit in sigma"}
    _emit(result, as_json, key_values)


@theory_app.command("pair")
@handle_errors
def theory_pair(
    dim: int = typer.Option(..., help="spatial dimension D >= 2"),
    measure: str = typer.Option("paper", help="paper (Maxwell pairs) | flux (collision-weighted)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Moments of the free distance x_i of colliding pairs, in units of the mean free path l."""
    from wetgas.theory import pair

    check_dimension(dim)
    _check_measure(measure)
    stats = pair.free_distance_stats(dim, measure=measure)
    result = {"dim": dim, "measure": measure, "mean_xi_over_l": float(stats.mean),
              "mean_ln_xi_over_l": float(stats.mean_log)}
    _emit(result, as_json, key_values)


@theory_app.command("kse")
@handle_errors
def theory_kse(
    dim: int = typer.Option(..., help="spatial dimension D >= 2"),
    eps: float = typer.Option(..., help="E_loss / T (>= 0)"),
    rcrit: float = typer.Option(..., help="r_crit / sigma (>= 1)"),
    model: str = typer.Option("minimal", help="minimal | extended | squarewell"),
    measure: str = typer.Option("paper", help="paper (Maxwell pairs) | flux (collision-weighted)"),
    density: float | None = typer.Option(None, help="reduced density n sigma^D (> 0)"),
    bound_time: str = typer.Option("paper", help="bound-time average: paper | log-mean | "
                                   "kinetic (see docs/paper-notes.md)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Density-expansion coefficients of the KS entropy: h_KS/(N nu) = -A ln(n s^D) + B."""
    from wetgas.theory.kse import kse_coefficients

    check_dimension(dim)
    check_range("eps", eps, 0.0)
    check_range("rcrit", rcrit, 1.0)
    _check_measure(measure)
    if model not in ("minimal", "extended", "squarewell"):
        raise ParameterError("model", model, "one of minimal, extended, squarewell")
    if density is not None:
        check_range("density", density, 0.0, lo_open=True)
    res = kse_coefficients(dim, eps, rcrit, model=model, measure=measure,
                           bound_time=bound_time)
    a = float(res.A)
    b = None if res.B is None else float(res.B)
    result = {"dim": dim, "eps": eps, "r_crit": rcrit, "model": model, "measure": measure,
              "bound_time": bound_time, "A": a, "B": b, "P_bound": float(res.P_bound),
              "C_D": float(res.C_D), "C_tilde_D": float(res.C_tilde_D)}
    if density is not None:
        result["density"] = density
        result["h_per_collision"] = None if b is None else -a * math.log(density) + b
    _emit(result, as_json, key_values)


@theory_app.command("paper-check")
@handle_errors
def theory_paper_check(as_json: bool = typer.Option(False, "--json", help="print JSON")):
    """Recompute every number the paper states; print paper value, ours, and agreement."""
    from wetgas.theory.paper_check import paper_check

    rows = paper_check()
    _emit(rows, as_json, lambda r: table(r, ["quantity", "paper", "computed", "agrees", "note"]))


@app.command("figures")
@handle_errors
def figures(
    out: Path = typer.Option(Path("figures-out"), help="output directory"),
    only: list[str] | None = typer.Option(None, help="render only these figures"),
):
    """Regenerate every theory figure as PNG and PDF."""
    from wetgas.figures import render

    for path in render(out, only=only, progress=lambda m: typer.echo(m, err=True)):
        typer.echo(str(path))


@app.command("reproduce")
@handle_errors
def reproduce(
    quick: bool = typer.Option(False, "--quick", help="the fast subset (minutes on a laptop)"),
    out: Path = typer.Option(Path("out"), help="output directory"),
):
    """The main job: figures, paper check, theory tables and two small simulations, into OUT."""
    from wetgas.reproduce import reproduce as run

    for path in run(out, quick=quick, progress=lambda m: typer.echo(m, err=True)):
        typer.echo(str(path))


def main():  # pragma: no cover - console entry point
    sys.exit(app())
