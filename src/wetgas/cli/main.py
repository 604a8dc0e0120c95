"""The ``wetgas`` command line: a thin layer that parses, validates, calls the API, prints.

Every command has ``--json`` for scripts (one JSON document on stdout) and a readable
table otherwise.  Bad input exits with status 2 and a message naming the parameter.
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import typer

from wetgas.cli.ensemble import ensemble
from wetgas.cli.errors import flags_named, handle_errors, set_debug
from wetgas.cli.lyapunov import lyapunov
from wetgas.cli.progress import ProgressLine
from wetgas.cli.simulate import simulate
from wetgas.cli.sweep import sweep_app
from wetgas.cli.tables import fitted_table
from wetgas.cli.transport import theory_transport, transport
from wetgas.errors import ParameterError, check_dimension, check_range
from wetgas.io.text import dumps, key_values
from wetgas.runs.config import MAX_COLLISIONS, MAX_SEED

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Physics of dilute wet granular gases (Capillary Model).")
theory_app = typer.Typer(no_args_is_help=True,
                         help="Analytic theory: critical velocity, pair ensemble, KS entropy.")
app.add_typer(theory_app, name="theory")
app.command("simulate")(simulate)
app.command("lyapunov")(lyapunov)
app.add_typer(sweep_app, name="sweep")
app.command("ensemble")(ensemble)
# transport of the wet gas (issue 17): the measurement and its dilute theory
app.command("transport")(transport)
theory_app.command("transport")(theory_transport)


def _version(value: bool):
    if value:
        import wetgas

        typer.echo(f"wetgas {wetgas.__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the version and exit"),
          debug: bool = typer.Option(False, "--debug", help="show the traceback of an "
                                     "error (wetgas --debug COMMAND ...)")):
    """Physics of dilute wet granular gases (Capillary Model)."""
    set_debug(debug)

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

    with flags_named({"b": "--b", "model": "--model", "r_crit": "--rcrit",
                      "rcrit": "--rcrit"}):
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
    measure: str = typer.Option("flux", help="flux (collision-weighted, as in a gas; the "
                                "default, as for theory kse) | paper (Maxwell pairs)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Moments of the free distance x_i of colliding pairs, in units of the mean free path l."""
    from wetgas.theory import pair

    with flags_named({"dim": "--dim", "measure": "--measure"}):
        check_dimension(dim)
        _check_measure(measure)
        stats = pair.free_distance_stats(dim, measure=measure)
    result = {"dim": dim, "measure": measure, "mean_xi_over_l": float(stats.mean),
              "mean_ln_xi_over_l": float(stats.mean_log)}
    _emit(result, as_json, key_values)


#: The dilute expansion is refused above this n sigma^D and warned about above the next.
DENSITY_REFUSED = 0.3
DENSITY_WARNED = 0.1
#: E_loss / T above which the theory's T >> E_loss is warned about.
EPS_WARNED = 0.5
_KSE_FLAGS = {"dim": "--dim", "eps": "--eps", "r_crit": "--rcrit", "rcrit": "--rcrit",
              "model": "--model", "convention": "--convention", "measure": "--measure",
              "bound_time": "--bound-time", "dimer": "--dimer", "c_eps": "--c-eps",
              "density": "--density", "accuracy": "--accuracy",
              "stretching": "--stretching", "n": "--kac-n", "kac_n": "--kac-n",
              "collisions": "--kac-collisions", "kac_collisions": "--kac-collisions",
              "seed": "--seed", "thermostat": "--thermostat", "clusters": "--clusters"}
#: Largest E_loss/T at which the kinetic prediction was tested within 3 % (docs/kse-map.md).
KINETIC_EPS_TESTED = 0.1
#: Below this n sigma^2 (D = 2, E_loss/T = 0.1) it measured 3-5 % low with compact
#: clusters, 5-7 % with trees (docs/kse-map.md).
KINETIC_RATTLING_DENSITY = 0.005
#: Reduced density of the Kac runs behind --stretching kac: its own O(n ln n) terms are
#: below 0.002 in B there (docs/assumptions.md), the flights still far longer than sigma.
KAC_DENSITY = 1e-3


def _earned(x: float, err: float) -> float:
    """x rounded to the decimal of its error's first digit (the digits it earns)."""
    if not (math.isfinite(err) and err > 0):
        return x
    return round(x, min(15, max(0, math.ceil(-math.log10(err)))))


def _kse_warnings(dim: int, eps: float, density, h) -> list[str]:
    """Where the dilute expansion is used outside its domain; refuses nonsense."""
    warnings = []
    if density is not None:
        if h is not None and h < 0:
            raise ParameterError("--density", density, "a density where the dilute "
                                 f"expansion is positive: it gives h_KS/(N nu) = {h:.3g} "
                                 "< 0 here (a KS entropy is >= 0); lower the density")
        if density > DENSITY_WARNED:
            warnings.append(f"n sigma^{dim} = {density:g} > {DENSITY_WARNED:g}: the "
                            "O(n sigma^D) terms the expansion drops are not small")
    if eps > EPS_WARNED:
        warnings.append(f"E_loss/T = {eps:g} > {EPS_WARNED:g}: the theory assumes "
                        "T >> E_loss (binary encounters); simulations at E_loss/T = 0.5 "
                        "already show clusters of three and more (docs/paper-notes.md 22)")
    return warnings


def _kac_stretching(dim, rcrit, q, kw, b, b_err, n, collisions, seed):
    """B with the dry stretching from the Kac process' tangent dynamics: B_kac + (B(eps) -
    B(0)), the wet increment the analytic theory's.  Returns (B, error, details)."""
    from wetgas.analysis.kac_lyapunov import kac_lyapunov
    from wetgas.theory import kse

    dry = float(kse.kse_coefficients(dim, 0.0, rcrit, quadrature=q, **kw).B)
    C = 1500 * n if collisions is None else int(collisions)
    bar = ProgressLine(label="kac")
    bar.say(f"kac: N = {n}, n sigma^{dim} = {KAC_DENSITY:g}, {C} collisions measured "
            "after a transient")
    try:
        r = kac_lyapunov(dim, n, KAC_DENSITY, collisions=C, seed=seed, repeat_pairs=False,
                         progress=bar)
    finally:
        bar.close()
    details = {"kac_n": n, "kac_density": KAC_DENSITY, "kac_collisions": C, "kac_seed": seed,
               "B_dry_kac": r.b_estimate, "B_dry_kac_error": r.h_per_collision_error,
               "B_dry_analytic": dry, "wet_increment_analytic": b - dry,
               "kac_lambda_1": float(r.exponents[0])}
    return (r.b_estimate + b - dry, math.hypot(r.h_per_collision_error, b_err), details)


def _kac_wet(dim, eps, rcrit, density, n, collisions, seed) -> dict:
    """h/(N nu_enc) of the wet Kac process at ``density``: exact square-well cycles between
    uncorrelated partners (the rescaling thermostat's term E_loss/2T removed)."""
    from wetgas.analysis.kac_wet import kac_wet_lyapunov

    C = 1500 * n if collisions is None else int(collisions)
    bar = ProgressLine(label="kac (wet)")
    bar.say(f"kac (wet): N = {n}, n sigma^{dim} = {density:g}, {C} collisions measured "
            "after a transient")
    try:
        r = kac_wet_lyapunov(dim, n, density, eps, rcrit, collisions=C, seed=seed,
                             progress=bar)
    finally:
        bar.close()
    return {"h_per_collision_kac_wet": r.h_enc - r.kick_term,
            "h_per_collision_kac_wet_error": r.h_enc_error,
            "kac_wet_bound_fraction": r.bound_fraction}


def _kinetic(dim, eps, rcrit, density, n, collisions, seed, thermostat, clusters) -> dict:
    """The kinetic prediction of h/(N nu_enc) (docs/kse-map.md, "The kinetic prediction"):
    the wet increment of the wet Kac process with the bridge partners' shadow (no
    immediate repeat of a pair), wet minus dry at the same seed, on the dry gas of the
    simulations (:mod:`wetgas.theory.dry_reference`).  With the rescaling thermostat its
    kick term stays in, as in a `wetgas lyapunov` run."""
    from wetgas.analysis.kac_wet import kac_wet_lyapunov
    from wetgas.theory.dry_reference import dry_reference

    dry_h, dry_err = dry_reference(dim, density)
    C = 1500 * n if collisions is None else int(collisions)
    runs = {}
    for name, e in (("dry", 0.0), ("wet", eps)) if eps > 0 else (("dry", 0.0),):
        bar = ProgressLine(label=f"kinetic ({name})")
        bar.say(f"kinetic ({name}): wet Kac process with shadow, {clusters} clusters, "
                f"E_loss/T = {e:g}, N = {n}, n sigma^{dim} = {density:g}, {C} collisions "
                "measured after a transient")
        try:
            runs[name] = kac_wet_lyapunov(dim, n, density, e, rcrit, collisions=C, seed=seed,
                                          shielding=True, repeat_pairs=False,
                                          clusters=clusters, progress=bar)
        finally:
            bar.close()
    dry = runs["dry"]
    wet = runs.get("wet", dry)
    kin = wet.h_enc if thermostat == "rescale" else wet.h_enc - wet.kick_term
    inc = kin - dry.h_enc if eps > 0 else 0.0
    inc_err = math.hypot(wet.h_enc_error, dry.h_enc_error) if eps > 0 else 0.0
    return {"h_per_encounter": dry_h + inc,
            "h_per_encounter_error": math.hypot(dry_err, inc_err),
            "h_per_encounter_kinetic": kin, "h_per_encounter_kinetic_error": wet.h_enc_error,
            "kinetic_wet_increment": inc, "kinetic_wet_increment_error": inc_err,
            "h_dry_reference": dry_h, "h_dry_reference_error": dry_err,
            "kinetic_thermostat": thermostat, "kinetic_thermostat_term": wet.kick_term,
            "kinetic_n": n, "kinetic_collisions": C, "kinetic_seed": seed,
            "kinetic_clusters": clusters,
            "kinetic_collisions_per_capture": 1.0 + wet.cores_per_capture,
            "kinetic_bound_fraction": wet.bound_fraction,
            "kinetic_shielded_fraction": wet.shielded_fraction}


@theory_app.command("kse")
@handle_errors
def theory_kse(
    dim: int = typer.Option(..., help="spatial dimension D >= 2"),
    eps: float = typer.Option(..., help="E_loss / T (>= 0)"),
    rcrit: float = typer.Option(..., help="r_crit / sigma (>= 1)"),
    model: str = typer.Option("minimal", help="minimal | extended | squarewell"),
    convention: str = typer.Option(
        "best", help="best (our best estimate: flux measure, kinetic bound time, exact "
        "dimer cross-section, c_eps = 1) | paper (the paper's published choices: Maxwell "
        "pairs, t3 -> its mean, (5/4)^(D-1), c_eps = 1/2); see docs/paper-notes.md"),
    measure: str | None = typer.Option(None, help="override the convention's measure: "
                                       "paper (Maxwell pairs) | flux (collision-weighted)"),
    bound_time: str | None = typer.Option(None, help="override the convention's bound-time "
                                          "average: paper | log-mean | kinetic"),
    dimer: str | None = typer.Option(None, help="override the convention's dimer "
                                     "cross-section: exact | paper"),
    c_eps: float | None = typer.Option(None, "--c-eps", help="override the convention's "
                                       "coefficient of (D-2)<ln eps_v>: 1 | 0.5"),
    density: float | None = typer.Option(None, help=f"reduced density n sigma^D, in (0, "
                                         f"{DENSITY_REFUSED:g}]: adds h_per_collision"),
    accuracy: str = typer.Option("accurate", help="quadrature of B: fast | medium | "
                                 "accurate (B printed to the digits it earns, B_error "
                                 "estimated from a finer rule)"),
    stretching: str = typer.Option(
        "analytic", help="analytic (the paper's velocity-space ln|det M| per cycle) | kac "
        "(the dry stretching measured on the tangent dynamics of the Kac molecular-chaos "
        "process, no assumption on the unstable manifold; a Monte Carlo, D = 2 or 3; the "
        "wet increment of B stays the analytic one; with --eps > 0 and --density also "
        "h_per_collision_kac_wet, the wet Kac process at that density; "
        "docs/assumptions.md) | kinetic (needs --density in [0.001, 0.1]: h_per_encounter "
        "predicted for the gas `wetgas lyapunov` measures: the wet increment of the wet Kac "
        "process (bridge partners' shadow, compact clusters; --clusters) on the dry gas of "
        "the simulations; two Monte Carlo runs, D = 2 or 3, minimal or squarewell; within "
        "3 % of the measured maps up to E_loss/T = 0.1 except at the lowest 2-D "
        "densities, 3-5 % low there; at 0.3 within 10 % from n sigma^2 = 0.016 on in "
        "2-D, far low below; docs/kse-map.md)"),
    kac_n: int | None = typer.Option(None, "--kac-n", help="grains of the Kac process "
                                     "(--stretching kac; default 36; no pair collides "
                                     "twice in a row, which leaves its B flat in N within "
                                     "0.005 from N = 8)"),
    kac_collisions: int | None = typer.Option(None, "--kac-collisions", help="measured "
                                              "collisions of the Kac run (default 1500 N)"),
    seed: int | None = typer.Option(None, help="seed of the Kac run (--stretching kac or "
                                    "kinetic; default 1)"),
    thermostat: str | None = typer.Option(None, help="the measured gas's thermostat "
                                          "(--stretching kinetic): rescale (default; its "
                                          "term, about E_loss/2T per encounter, stays in) | "
                                          "none (the term removed)"),
    clusters: str | None = typer.Option(None, help="the kinetic process's clusters "
                                        "(--stretching kinetic): compact (default; grains "
                                        "carry positions, every pair of a cluster "
                                        "interacts) | tree (each bridge its own relative "
                                        "position, the process before; docs/kse-map.md)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Density-expansion coefficients of the KS entropy: h_KS/(N nu) = -A ln(n s^D) + B."""
    from wetgas.theory import kse

    with flags_named(_KSE_FLAGS):
        check_dimension(dim)
        check_range("eps", eps, 0.0)
        check_range("rcrit", rcrit, 1.0)
        if model not in ("minimal", "extended", "squarewell"):
            raise ParameterError("model", model, "one of minimal, extended, squarewell")
        if density is not None:
            check_range("density", density, 0.0, lo_open=True)
            if density > DENSITY_REFUSED:
                raise ParameterError("density", density, f"n sigma^D <= {DENSITY_REFUSED:g}"
                                     ": the dilute expansion -A ln(n sigma^D) + B drops "
                                     "O(n sigma^D) terms and means nothing here")
        if accuracy not in kse.QUADRATURES:
            raise ParameterError("accuracy", accuracy, "one of " + ", ".join(kse.QUADRATURES))
        if stretching not in ("analytic", "kac", "kinetic"):
            raise ParameterError("stretching", stretching, "analytic, kac or kinetic")
        if stretching == "analytic":  # the Kac run's flags cannot act: refused, not ignored
            for name, value in (("kac_n", kac_n), ("kac_collisions", kac_collisions),
                                ("seed", seed)):
                if value is not None:
                    raise ParameterError(name, value, "only with --stretching kac or "
                                         "kinetic (the analytic stretching has no Monte "
                                         "Carlo run)")
        if thermostat is not None and stretching != "kinetic":
            raise ParameterError("thermostat", thermostat, "only with --stretching kinetic "
                                 "(the other stretchings describe no thermostat)")
        if clusters is not None and stretching != "kinetic":
            raise ParameterError("clusters", clusters, "only with --stretching kinetic")
        if clusters is None:
            from wetgas.analysis.kac_wet import PREDICTION_CLUSTERS as clusters
        if clusters not in ("tree", "compact"):
            raise ParameterError("clusters", clusters, "tree or compact")
        thermostat = "rescale" if thermostat is None else thermostat
        if thermostat not in ("rescale", "none"):
            raise ParameterError("thermostat", thermostat, "rescale or none (the kinetic "
                                 "process has no Andersen thermostat)")
        kac_n = 36 if kac_n is None else kac_n
        seed = 1 if seed is None else seed
        if stretching == "kinetic":
            if density is None:
                raise ParameterError("density", density, "a density with --stretching "
                                     "kinetic (it predicts h at one state)")
            if model == "extended":
                raise ParameterError("model", model, "minimal or squarewell with "
                                     "--stretching kinetic: the wet Kac process runs the "
                                     "square well")
            if rcrit <= 1.0:
                raise ParameterError("rcrit", rcrit, "r_crit > 1 with --stretching kinetic")
            if not 1e-3 <= density <= 0.1:
                raise ParameterError("density", density, "n sigma^D in [0.001, 0.1] with "
                                     "--stretching kinetic (the range of its dry reference, "
                                     "docs/kse-map.md)")
        if stretching == "kac" and eps > 0 and density is not None and model == "extended":
            raise ParameterError("model", model, "minimal or squarewell with "
                                 "--stretching kac, --eps > 0 and --density: the wet "
                                 "Kac process runs the square well")
        if stretching != "analytic":  # the Kac runs' bounds, the same for both
            if dim not in (2, 3):
                raise ParameterError("dim", dim, f"2 or 3 with --stretching {stretching}")
            # the tangent matrix holds 2 D N x (D N - D - 1) doubles: 0.3 GB at N = 1000
            check_range("kac_n", kac_n, 4, 1000)
            check_range("seed", seed, 0, MAX_SEED)
            if kac_collisions is not None:
                check_range("kac_collisions", kac_collisions, 1000, MAX_COLLISIONS)
        q = kse.QUADRATURES[accuracy]
        kw = {"model": model, "measure": measure, "bound_time": bound_time, "dimer": dimer,
              "c_eps": c_eps, "convention": convention}
        res = kse.kse_coefficients(dim, eps, rcrit, quadrature=q, **kw)
        finer = kse.kse_coefficients(dim, eps, rcrit, quadrature=kse.refined(q), **kw)
    a, b = float(res.A), float(res.B)
    b_err = abs(float(finer.B) - b)
    kac = None
    if stretching == "kac":
        b, b_err, kac = _kac_stretching(dim, rcrit, q, kw, b, b_err, kac_n, kac_collisions,
                                        seed)
        if eps > 0 and density is not None:
            kac |= _kac_wet(dim, eps, rcrit, density, kac_n, kac_collisions, seed)
    elif stretching == "kinetic":
        kac = _kinetic(dim, eps, rcrit, density, kac_n, kac_collisions, seed, thermostat,
                       clusters)
    result = {"dim": dim, "eps": eps, "r_crit": rcrit, "model": model, **res.choices,
              "stretching": stretching, **(kac or {}),
              "accuracy": accuracy, "A": a, "B": _earned(b, b_err), "B_error": b_err,
              "P_bound": float(res.P_bound), "C_D": float(res.C_D),
              "C_bound": kse.bound_constant(dim, res.bound_time, res.dimer),
              "C_tilde_D": float(res.C_tilde_D)}
    h = None
    if density is not None:
        h = -a * math.log(density) + b
        result["density"] = density
        result["h_per_collision"] = _earned(h, b_err)
    warnings = _kse_warnings(dim, eps, density, h)
    if (stretching == "kinetic" and dim == 2 and eps >= KINETIC_EPS_TESTED
            and density < KINETIC_RATTLING_DENSITY):
        warnings.append(f"D = 2, E_loss/T >= {KINETIC_EPS_TESTED:g}, n sigma^2 < "
                        f"{KINETIC_RATTLING_DENSITY:g}: the kinetic prediction measured 3-5 % "
                        "(compact clusters; 5-7 % with tree clusters) low here (its bound "
                        "pairs live about 10 % too briefly; docs/kse-map.md)")
    if stretching == "kinetic" and eps > KINETIC_EPS_TESTED:
        warnings.append(f"E_loss/T = {eps:g} > {KINETIC_EPS_TESTED:g}: at 0.3 the kinetic "
                        "prediction came within 10 % of the measured 2-D map only from n "
                        "sigma^2 = 0.016 on; below, clusters of tens of grains carry h and it "
                        "fell 24-64 % short at --kac-n 36 (at the gas's N = 100: 4 % short at "
                        "0.0063, 42-57 % below); in 3-D within 1.1 % from n sigma^3 = 0.03 "
                        "on, off by -41 to +23 % at 0.01; docs/kse-map.md, 'Compact "
                        "clusters'")
    for w in warnings:
        typer.echo(f"warning: {w}", err=True)
    if as_json:
        typer.echo(dumps({**result, "warnings": warnings}))
    else:
        typer.echo(key_values(result))


@theory_app.command("paper-check")
@handle_errors
def theory_paper_check(as_json: bool = typer.Option(False, "--json", help="print JSON")):
    """Recompute every number the paper states; print paper value, ours, and agreement.

    The table fits the terminal's width (long notes are wrapped); --json prints every
    field in full.  The comparison uses the paper's conventions.
    """
    from wetgas.theory.paper_check import paper_check

    rows = paper_check()
    if as_json:
        typer.echo(dumps(rows))
        return
    width = shutil.get_terminal_size((100, 24)).columns
    typer.echo(fitted_table(rows, ["quantity", "paper", "computed", "agrees", "note"],
                            width=width, wrap_first=("note", "quantity")))


@app.command("figures")
@handle_errors
def figures(
    out: Path = typer.Option(Path("figures-out"), help="output directory"),
    only: list[str] | None = typer.Option(None, help="render only these figures"),
):
    """Regenerate every theory figure as PNG and PDF."""
    from wetgas.figures import figure_function, render

    for name in only or ():
        figure_function(name)  # every name checked before anything is written
    out.mkdir(parents=True, exist_ok=True)  # an unusable --out fails before any drawing
    for path in render(out, only=only, progress=lambda m: typer.echo(m, err=True)):
        typer.echo(str(path))


@app.command("reproduce")
@handle_errors
def reproduce(
    quick: bool = typer.Option(False, "--quick", help="every figure, the paper check, the "
                               "theory tables, the small simulations, dilute transport "
                               "and the quick KSE map: about 105 s the first time on a "
                               "2-core machine (numba compiles its kernels), about 70 s "
                               "afterwards"),
    full: bool = typer.Option(False, "--full", help="finer tables, longer simulations and "
                              "the full KSE maps (hours here: use --executor / --scheduler; "
                              "run again to continue an interrupted one)"),
    out: Path = typer.Option(Path("out"), help="output directory"),
    executor: str = typer.Option("serial", "--executor", help="where the KSE map's tasks "
                                 "run: serial | processes | dask"),
    workers: int | None = typer.Option(None, "--workers", help="worker processes "
                                       "(processes / dask; default: the CPU count)"),
    scheduler: str | None = typer.Option(None, "--scheduler", help="a running dask "
                                         "scheduler, tcp://HOST:PORT (implies dask)"),
):
    """The main job into OUT: figures, paper check, theory tables, simulations, KSE map.

    Every phase is reported on stderr as it starts; stdout gets what was found (OUT/
    summary.txt); OUT/manifest.json lists the files.
    """
    from wetgas.reproduce import reproduce as run

    if quick == full:
        raise ParameterError("--quick/--full", "both" if quick else "neither",
                             "exactly one: --quick (a minute or two) or --full (hours)")
    if scheduler is not None and executor == "serial":
        executor = "dask"
    try:
        res = run(out, quick=quick, executor=executor, workers=workers, scheduler=scheduler,
                  progress=lambda m: typer.echo(m, err=True))
    except KeyboardInterrupt:
        typer.echo(f"wetgas: reproduce interrupted; run the same command again: the KSE "
                   f"maps continue from the tasks kept in {out / 'sweeps'}", err=True)
        raise typer.Exit(code=130) from None
    for line in res["summary"]:
        typer.echo(line)
    typer.echo(f"{len(res['files'])} files in {out} ({res['wall_s']:.0f} s; "
               "manifest.json lists them)")


def main():  # pragma: no cover - console entry point
    sys.exit(app())
