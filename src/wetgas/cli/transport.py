"""``wetgas transport``: self-diffusion, viscosities and heat conduction from TOML/flags,
and ``wetgas theory transport``: the dilute Chapman–Enskog coefficients.

The flags build (or override the keys of) a :class:`~wetgas.runs.config.TransportConfig`
and go through :func:`wetgas.runs.transport.run_transport`.  ``--json`` prints the summary
only; otherwise a readable table.  A progress line goes to stderr when it is a terminal.
Bad input exits with status 2 naming the flag, before anything is written; Ctrl-C writes a
checkpoint and says how to resume.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from wetgas.cli.errors import flags_named, handle_errors, rename_parameters
from wetgas.cli.simulate import FLAGS as SIMULATE_FLAGS
from wetgas.cli.simulate import ProgressLine, layer_flags
from wetgas.io.text import dumps, key_values

__all__ = ["transport", "theory_transport", "build_config"]

#: Flags that set keys of the ``[transport]`` table.
TABLE_KEYS = ("warmup", "collisions", "sample_interval", "lags", "blocks", "fit_from",
              "chunk")

FLAGS = {**{k: f for k, f in SIMULATE_FLAGS.items()
            if k not in ("warmup_collisions", "collisions", "time", "collisions/time")
            and not k.startswith("output.") and k != "initial"},
         **{f"transport.{k}": "--" + k.replace("_", "-") for k in TABLE_KEYS},
         "out": "--out", "checkpoint_seconds": "--checkpoint-seconds",
         "checkpoint_every": "--checkpoint-every"}


def build_config(config_file: Path | None, overrides: dict):
    """The TransportConfig of a call: file keys, then the flags on top."""
    from wetgas.runs.config import ConfigError, TransportConfig, read_toml

    gas = {k: v for k, v in overrides.items() if k not in TABLE_KEYS}
    table = {k: overrides[k] for k in TABLE_KEYS if k in overrides}
    data = layer_flags({} if config_file is None else read_toml(config_file), gas,
                       (("phi", "density"),), "transport", table)
    try:
        return TransportConfig.from_dict(data)
    except ConfigError as exc:
        if config_file is not None:
            exc.args = (f"{exc.args[0]} [in {os.fspath(config_file)}]",)
        raise


def _render(summary: dict, files=None) -> str:
    shown = {k: v for k, v in summary.items() if k not in ("config", "provenance")}
    if files is not None:
        shown["files"] = os.fspath(files)
    return key_values(shown)


@handle_errors
def transport(
    config_file: Path | None = typer.Argument(
        None, metavar="CONFIG.toml", exists=True, dir_okay=False,
        help="configuration (TOML with a transport table); flags override it"),
    dim: int | None = typer.Option(None, "--dim", help="spatial dimension D: 2 or 3"),
    n: int | None = typer.Option(None, "--n", help="number of particles N >= 2"),
    phi: float | None = typer.Option(None, "--phi", help="packing fraction"),
    density: float | None = typer.Option(None, "--density", help="n sigma^D (or --phi)"),
    model: str | None = typer.Option(None, "--model", help="dry | minimal | extended"),
    steps: int | None = typer.Option(None, "--steps", help="staircase steps (extended)"),
    eloss: float | None = typer.Option(None, "--eloss", help="E_loss >= 0"),
    rcrit: float | None = typer.Option(None, "--rcrit", help="r_crit in sigma"),
    temperature: float | None = typer.Option(None, "--temperature", help="T0 > 0"),
    restitution: float | None = typer.Option(None, "--restitution", help="e in (0, 1]"),
    elastic_speed: float | None = typer.Option(None, "--elastic-speed",
                                               help="impacts slower bounce elastically"),
    thermostat: str | None = typer.Option(None, "--thermostat", metavar="KIND",
                                          help="none (default) | rescale | andersen"),
    thermostat_every: int | None = typer.Option(None, "--thermostat-every",
                                                help="collisions between kicks (default N)"),
    andersen_fraction: float | None = typer.Option(None, "--andersen-fraction",
                                                   help="fraction re-drawn per kick"),
    warmup: int | None = typer.Option(None, "--warmup", help="core collisions before "
                                      "measuring (default 0)"),
    collisions: int | None = typer.Option(None, "--collisions",
                                          help="core collisions measured"),
    sample_interval: float | None = typer.Option(
        None, "--sample-interval", help="time between samples (default: half the Enskog "
        "mean free time)"),
    lags: int | None = typer.Option(None, "--lags", help="lags per curve (default 200)"),
    blocks: int | None = typer.Option(None, "--blocks", help="error blocks (default 10)"),
    fit_from: float | None = typer.Option(None, "--fit-from", help="fit window starts "
                                          "at this fraction of t_max (default 0.5)"),
    chunk: int | None = typer.Option(None, "--chunk", help="collisions between the "
                                     "engine's synchronisation points"),
    seed: int | None = typer.Option(None, "--seed", help="root seed >= 0"),
    out: Path | None = typer.Option(None, "--out", help="output directory"),
    resume: bool = typer.Option(False, "--resume", help="continue the run in --out DIR"),
    checkpoint_seconds: float = typer.Option(60.0, "--checkpoint-seconds",
                                             help="wall seconds between checkpoints"),
    checkpoint_every: int | None = typer.Option(None, "--checkpoint-every",
                                                help="core collisions between checkpoints"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as JSON only"),
):
    """Transport coefficients D, eta, zeta, kappa of the (wet) gas, Enskog's beside.

    Example: wetgas transport --dim 3 --n 500 --density 0.5 --model dry
    --temperature 1 --warmup 50000 --collisions 4000000 --seed 1 --json
    """
    from wetgas.errors import ParameterError, WetgasError
    from wetgas.runs.transport import TransportFiles, run_transport

    overrides = {"dim": dim, "n": n, "phi": phi, "density": density, "model": model,
                 "steps": steps, "eloss": eloss, "rcrit": rcrit, "temperature": temperature,
                 "restitution": restitution, "elastic_speed": elastic_speed,
                 "thermostat": thermostat, "thermostat_every": thermostat_every,
                 "andersen_fraction": andersen_fraction, "warmup": warmup,
                 "collisions": collisions, "sample_interval": sample_interval,
                 "lags": lags, "blocks": blocks, "fit_from": fit_from,
                 "chunk": chunk, "seed": seed}
    typed = {("transport." + k if k in TABLE_KEYS else k) for k, v in overrides.items()
             if v is not None} | {"checkpoint_seconds", "checkpoint_every", "out"}
    try:
        if resume and out is None:
            raise ParameterError("--out", None, "the directory of the run to resume")
        source = config_file
        if resume and config_file is None:
            source = TransportFiles(out).config
            if not source.is_file():
                if all(v is None for v in overrides.values()):
                    raise ParameterError("--out", os.fspath(out), "the directory of an "
                                         "earlier run (with config.toml)")
                source = None
        config = build_config(source, overrides)
        bar = ProgressLine()
        try:
            summary = run_transport(config, out=out, progress=bar if bar.enabled else None,
                                    resume=resume, checkpoint_seconds=checkpoint_seconds,
                                    checkpoint_every=checkpoint_every)
        finally:
            bar.close()
    except WetgasError as exc:
        rename_parameters(exc, {k: f for k, f in FLAGS.items()
                                if (config_file is None and not resume) or k in typed})
        raise
    typer.echo(dumps(summary) if as_json else _render(summary, files=out))


#: Flags of ``wetgas theory transport`` named in its error messages.
_THEORY_FLAGS = {"dim": "--dim", "eps": "--eps", "rcrit": "--rcrit", "model": "--model",
                 "density": "--density", "order": "--order", "kinetic_n": "--kinetic-n",
                 "n": "--kinetic-n", "kinetic_collisions": "--kinetic-collisions",
                 "collisions": "--kinetic-collisions", "seed": "--seed",
                 "no_shadow": "--no-shadow"}
#: Above this n sigma^D the kinetic (Boltzmann-level) process is refused: it has no
#: excluded volume, so its D is no prediction for a dense gas.
KINETIC_DENSITY_MAX = 0.3


@handle_errors
def theory_transport(
    dim: int = typer.Option(3, "--dim", help="spatial dimension D: 2 or 3"),
    eps: float = typer.Option(0.0, "--eps", help="E_loss / T >= 0 (0: dry)"),
    rcrit: float = typer.Option(1.1, "--rcrit", help="r_crit in sigma (wet)"),
    model: str = typer.Option("squarewell", "--model",
                              help="squarewell (the engine's minimal) | extended"),
    density: float | None = typer.Option(None, "--density", help="n sigma^D: also the "
                                         "dense (Enskog) dry values"),
    order: int = typer.Option(2, "--order", help="Sonine order 1..4"),
    kinetic: bool = typer.Option(
        False, "--kinetic", help="also self_diffusion_kinetic (and shear_viscosity_kinetic "
        "and thermal_conductivity_kinetic, the kinetic parts, noisier and short of the "
        "Boltzmann values by O(1/N)): D of the wet Kac process (exact square-well "
        "cycles, bound pairs included, molecular chaos; rescaling thermostat every N "
        "collisions, D / sqrt(T_mean)); a Monte Carlo, needs --density, D = 2 or 3, "
        "squarewell (docs/transport.md section 7)"),
    kinetic_n: int | None = typer.Option(None, "--kinetic-n", help="grains of the Kac "
                                         "process (--kinetic; default 256: its finite-N "
                                         "shortfall ~0.7/N)"),
    kinetic_collisions: int | None = typer.Option(
        None, "--kinetic-collisions", help="measured collisions (--kinetic; default "
        "2000 N)"),
    no_shadow: bool = typer.Option(False, "--no-shadow", help="--kinetic without the "
                                   "bridge partners' shadow (docs/assumptions.md)"),
    seed: int | None = typer.Option(None, "--seed", help="seed of the Kac run (--kinetic; "
                                    "default 1)"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Chapman–Enskog coefficients of the dilute wet gas from exact two-body scattering."""
    from wetgas.errors import ParameterError, check_range
    from wetgas.runs.config import MAX_COLLISIONS, MAX_SEED
    from wetgas.sim.observables import contact_value, packing_fraction
    from wetgas.theory.transport import dilute, enskog

    with flags_named(_THEORY_FLAGS):
        if not kinetic:  # the Kac run's flags cannot act: refused, not ignored
            for name, value in (("kinetic_n", kinetic_n), ("seed", seed),
                                ("kinetic_collisions", kinetic_collisions),
                                ("no_shadow", no_shadow or None)):
                if value is not None:
                    raise ParameterError(name, value, "only with --kinetic (the "
                                         "collision integrals have no Monte Carlo run)")
        else:
            if density is None:
                raise ParameterError("density", density, "a density with --kinetic (the "
                                     "bound pairs' hits by third grains depend on it)")
            check_range("density", density, 0.0, KINETIC_DENSITY_MAX, lo_open=True)
            if dim not in (2, 3):
                raise ParameterError("dim", dim, "2 or 3 with --kinetic")
            if model not in ("squarewell", "minimal"):
                raise ParameterError("model", model, "squarewell or minimal with "
                                     "--kinetic: the wet Kac process runs the square well")
            if not rcrit > 1.0:
                raise ParameterError("rcrit", rcrit, "r_crit > 1 with --kinetic")
            kinetic_n = 256 if kinetic_n is None else kinetic_n
            check_range("kinetic_n", kinetic_n, 4, 1024)
            kinetic_collisions = (2000 * kinetic_n if kinetic_collisions is None
                                  else kinetic_collisions)
            check_range("kinetic_collisions", kinetic_collisions, 1000, MAX_COLLISIONS)
            seed = 1 if seed is None else seed
            check_range("seed", seed, 0, MAX_SEED)
        res = dilute(dim, eps, rcrit, model=model, order=order,
                     density=1.0 if density is None else density)
    if density is not None:
        res["enskog_dry"] = enskog(dim, density, contact_value(dim, packing_fraction(
            dim, density)), 1.0)
    if kinetic:
        res.update(_kinetic_diffusion(dim, eps, rcrit, density, kinetic_n,
                                      kinetic_collisions, not no_shadow, seed))
    typer.echo(dumps(res) if as_json else key_values(res))


def _kinetic_diffusion(dim, eps, rcrit, density, n, collisions, shadow, seed) -> dict:
    """D of the wet Kac process at T0 = 1 and its ratio to the exact dilute dry D (order 4,
    the process' own dry limit, tests/analysis/test_kac_transport.py); the kinetic eta and
    kappa of the same run."""
    from wetgas.analysis.kac_transport import kac_self_diffusion
    from wetgas.theory.transport import dilute

    bar = ProgressLine(label="kinetic")
    bar.say(f"kinetic: wet Kac process{'' if shadow else ' without the shadow'}, N = {n}, "
            f"n sigma^{dim} = {density:g}, {collisions} collisions")
    r = kac_self_diffusion(dim, n, density, eps, rcrit, collisions=collisions,
                           shielding=shadow, kick_every=n, seed=seed)
    dry = dilute(dim, 0.0, order=4, density=density)["self_diffusion"]
    return {"self_diffusion_kinetic": r.self_diffusion,
            "self_diffusion_kinetic_error": r.self_diffusion_error,
            "self_diffusion_kinetic_over_dry": r.self_diffusion / dry,
            "self_diffusion_kinetic_over_dry_error": r.self_diffusion_error / dry,
            "shear_viscosity_kinetic": r.shear_viscosity,
            "shear_viscosity_kinetic_error": r.shear_viscosity_error,
            "thermal_conductivity_kinetic": r.thermal_conductivity,
            "thermal_conductivity_kinetic_error": r.thermal_conductivity_error,
            "kinetic": {"n": n, "collisions": collisions, "seed": seed, "shadow": shadow,
                        "thermostat": "rescale every N collisions, D / sqrt(T_mean)",
                        "temperature": r.temperature,
                        "bridged_time_fraction": r.bridged_time_fraction,
                        "reflections_per_capture": r.reflections_per_capture,
                        "shielded_fraction": r.shielded_fraction,
                        "collision_frequency": r.collision_frequency,
                        "dry_reference": dry, "finite_n_shortfall_estimate": 0.7 / n}}
