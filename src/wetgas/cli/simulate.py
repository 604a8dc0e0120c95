"""``wetgas simulate``: run the event-driven simulation from a TOML file and/or flags.

The flags build (or override the keys of) a :class:`~wetgas.runs.config.RunConfig`, so a
run from flags is validated exactly like one from a file, and both go through
:func:`wetgas.runs.simulate.run_config`.  ``--json`` prints the summary dict and nothing
else on stdout; otherwise a readable table.  A progress line with ETA goes to stderr
(:mod:`wetgas.cli.progress`: redrawn on a terminal, a line every few seconds in a log).
Bad input exits with status 2 and a message naming the
parameter; Ctrl-C writes a checkpoint, says how to resume and exits with status 130.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from wetgas.cli.errors import handle_errors, rename_parameters
from wetgas.cli.progress import ProgressLine
from wetgas.io.text import dumps, key_values

__all__ = ["simulate", "build_config", "FLAGS", "refuse_flags_that_cannot_act"]

#: The flag of each configuration key (what a message names when the user typed it).
FLAGS = {"dim": "--dim", "n": "--n", "phi": "--phi", "density": "--density",
         "model": "--model", "steps": "--steps", "eloss": "--eloss", "rcrit": "--rcrit",
         "temperature": "--temperature", "restitution": "--restitution",
         "elastic_speed": "--elastic-speed", "thermostat": "--thermostat",
         "thermostat_every": "--thermostat-every", "andersen_fraction": "--andersen-fraction",
         "warmup_collisions": "--warmup-collisions", "collisions": "--collisions",
         "time": "--time", "seed": "--seed", "output.dir": "--out",
         "output.trajectory_every": "--trajectory-every",
         "output.checkpoint_every": "--checkpoint-every", "output.formats": "--formats",
         "phi/density": "--phi/--density", "collisions/time": "--collisions/--time",
         "initial": "--initial"}

def _run(config, **kwargs):
    """The driver call (a seam for tests)."""
    from wetgas.runs.simulate import run_config

    return run_config(config, **kwargs)


def build_config(config_file: Path | None, overrides: dict, output: dict):
    """The RunConfig of a ``wetgas simulate`` call: file keys, then flags on top.

    Parameters
    ----------
    config_file : Path or None
        TOML file (or ``None``: the flags alone).
    overrides : dict
        Top-level keys given as flags (``None`` values are ignored).  ``phi`` replaces a
        file's ``density`` (and ``density`` its ``phi``), ``collisions`` a file's ``time``
        (and ``time`` its ``collisions``); both of a pair as flags is an error.
    output : dict
        Keys of the ``[output]`` table given as flags (``None`` ignored).

    Returns
    -------
    RunConfig

    Raises
    ------
    ConfigError
        Naming the key (and the file, if there is one).
    """
    from wetgas.runs.config import ConfigError, RunConfig, read_toml

    data = layer_flags({} if config_file is None else read_toml(config_file), overrides,
                       (("phi", "density"), ("collisions", "time")), "output", output)
    try:
        return RunConfig.from_dict(data)
    except ConfigError as exc:
        if config_file is not None:
            exc.args = (f"{exc.args[0]} [in {os.fspath(config_file)}]",)
        raise


def refuse_flags_that_cannot_act(config, overrides: dict) -> None:
    """A flag that cannot change the run is refused, not ignored: ``--eloss`` and
    ``--rcrit`` of a dry run (it has no bridges).  Only what was typed: a file's (or a
    sweep's) wet keys of a dry run are dropped as before, so its hash is kept."""
    from wetgas.errors import ParameterError

    if config.model == "dry":
        for key in ("eloss", "rcrit"):
            if overrides.get(key) is not None:
                raise ParameterError(key, overrides[key], "only for a wet model (minimal or "
                                     "extended): a dry run has no bridges, leave it out")


def layer_flags(data: dict, overrides: dict, exclusive, table_name: str,
                table: dict) -> dict:
    """Flags on top of a file's keys (``None``: not typed): a flag replaces the file's key
    and the other of its exclusive pair (typing both is refused), and the ``table``
    flags go into the ``[table_name]`` table over the file's."""
    from wetgas.errors import ParameterError

    given = {k: v for k, v in overrides.items() if v is not None}
    for a, b in exclusive:
        if a in given and b in given:
            raise ParameterError(f"--{a}/--{b}", (given[a], given[b]), f"one of --{a} and "
                                 f"--{b}, not both")
        for key, other in ((a, b), (b, a)):
            if key in given:
                data.pop(other, None)
    data.update(given)
    typed = {k: v for k, v in table.items() if v is not None}
    if typed:
        old = data.get(table_name)
        data[table_name] = {**(old if isinstance(old, dict) else {}), **typed}
    return data


@handle_errors
def simulate(
    config_file: Path | None = typer.Argument(
        None, metavar="CONFIG.toml", exists=True, dir_okay=False,
        help="run configuration (TOML); flags override its keys"),
    dim: int | None = typer.Option(None, "--dim", help="spatial dimension D: 2 or 3"),
    n: int | None = typer.Option(None, "--n", help="number of particles N >= 2"),
    phi: float | None = typer.Option(None, "--phi", help="packing fraction (or --density)"),
    density: float | None = typer.Option(None, "--density", help="reduced number density "
                                         "n sigma^D (or --phi)"),
    model: str | None = typer.Option(None, "--model", help="dry | minimal | extended"),
    steps: int | None = typer.Option(None, "--steps",
                                     help="staircase steps K (extended only; default 8)"),
    eloss: float | None = typer.Option(None, "--eloss",
                                       help="E_loss >= 0, energy units of --temperature"),
    rcrit: float | None = typer.Option(None, "--rcrit", help="r_crit in units of sigma"),
    temperature: float | None = typer.Option(None, "--temperature",
                                             help="initial temperature T0 > 0"),
    restitution: float | None = typer.Option(None, "--restitution",
                                             help="core restitution e in (0, 1]"),
    elastic_speed: float | None = typer.Option(
        None, "--elastic-speed", help="impacts slower than this bounce elastically (>= 0; "
        "prevents inelastic collapse)"),
    thermostat: str | None = typer.Option(
        None, "--thermostat", metavar="KIND", help="none (free cooling, the default) | "
        "rescale (velocities rescaled to T0) | andersen (a fraction re-drawn from Maxwell, "
        "then rescaled)"),
    thermostat_every: int | None = typer.Option(
        None, "--thermostat-every", help="collisions between thermostat kicks (default N)"),
    andersen_fraction: float | None = typer.Option(
        None, "--andersen-fraction", help="fraction of the velocities an Andersen kick "
        "re-draws, in (0, 1] (default 0.1)"),
    warmup_collisions: int | None = typer.Option(None, "--warmup-collisions",
                                                 help="collisions before measuring"),
    collisions: int | None = typer.Option(None, "--collisions",
                                          help="collisions in the measured part (or --time)"),
    duration: float | None = typer.Option(None, "--time", help="duration of the measured part, "
                                      "in the engine's time unit (or --collisions)"),
    seed: int | None = typer.Option(None, "--seed", help="root seed >= 0"),
    out: Path | None = typer.Option(None, "--out", help="output directory (files written "
                                    "only with one)"),
    trajectory_every: int | None = typer.Option(
        None, "--trajectory-every", help="collisions between H5MD frames (0: none)"),
    checkpoint_every: int | None = typer.Option(
        None, "--checkpoint-every", help="collisions between checkpoints (0: final only)"),
    formats: str | None = typer.Option(
        None, "--formats", help="trajectory formats, comma-separated: h5md,xyz,gsd (the "
        "H5MD file is always kept)"),
    initial: Path | None = typer.Option(
        None, "--initial", help="start from the last frame of this .h5md trajectory or "
        "this .npz checkpoint"),
    resume: bool = typer.Option(False, "--resume", help="continue the run in --out DIR "
                                "from its checkpoint (bitwise as if never interrupted)"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as JSON only"),
):
    """Event-driven MD of the wet granular gas; prints the summary of the measured part.

    From a file: wetgas simulate run.toml

    From flags: wetgas simulate --dim 3 --n 1000 --phi 0.05 --model minimal --eloss 0.1
    --rcrit 1.07 --temperature 1 --collisions 100000 --seed 1 --json

    Continue an interrupted run: wetgas simulate --out DIR --resume
    """
    from wetgas.errors import WetgasError
    from wetgas.runs.simulate import RunFiles

    overrides = {"dim": dim, "n": n, "phi": phi, "density": density, "model": model,
                 "steps": steps, "eloss": eloss, "rcrit": rcrit, "temperature": temperature,
                 "restitution": restitution, "elastic_speed": elastic_speed,
                 "thermostat": thermostat, "thermostat_every": thermostat_every,
                 "andersen_fraction": andersen_fraction,
                 "warmup_collisions": warmup_collisions, "collisions": collisions,
                 "time": duration, "seed": seed}
    fmts = None if formats is None else [f.strip() for f in formats.split(",")]
    output = {"dir": None if out is None else os.fspath(out),
              "trajectory_every": trajectory_every, "checkpoint_every": checkpoint_every,
              "formats": fmts}
    typed = {k for k, v in overrides.items() if v is not None}
    typed |= {f"output.{k}" for k, v in output.items() if v is not None}
    if initial is not None:
        typed.add("initial")
    try:
        config = _configure(config_file, overrides, output, resume, typed)
        if resume:
            _say_where_it_continues(config, RunFiles(config.output.dir))
        bar = ProgressLine(label="simulate")
        try:
            summary = _run(config, progress=bar if bar.enabled else None, resume=resume,
                           initial=initial)
        finally:
            bar.close()
    except WetgasError as exc:
        # name what the user typed: the flag (all keys are flags without a file)
        rename_parameters(exc, {k: f for k, f in FLAGS.items()
                                if config_file is None or k in typed})
        raise
    if as_json:
        typer.echo(dumps(summary))
        return
    typer.echo(key_values(summary))
    if config.output.dir is not None:
        typer.echo(f"{'files'.ljust(max(len(k) for k in summary))}  {config.output.dir}")


def _configure(config_file, overrides, output, resume: bool, typed: set):
    """The RunConfig of the call, with the checks that need to know what was typed."""
    from wetgas.errors import ParameterError
    from wetgas.runs.simulate import RunFiles

    out = output["dir"]
    source = config_file
    if resume:
        if out is None and config_file is None:
            raise ParameterError("output.dir", None, "the directory of the run to resume: "
                                 "--resume needs --out DIR")
        if config_file is None:
            # the run's own configuration, with the flags on top (run_config then names
            # every key in which they differ from it)
            source = RunFiles(out).config
            if not source.is_file():
                if not typed - {"output.dir"}:
                    raise ParameterError("output.dir", out, "the directory of an earlier "
                                         "run (with config.toml), or give the configuration "
                                         "too")
                source = None
    config = build_config(source, overrides, output)
    refuse_flags_that_cannot_act(config, overrides)
    if resume and config.output.dir is None:
        raise ParameterError("output.dir", None, "the directory of the run to resume "
                             "(--out DIR)")
    if config.output.dir is None:
        # files are written only with an output directory: a cadence without one is a
        # mistake, not something to ignore
        o = config.output
        for key, value, unset in (("trajectory_every", o.trajectory_every, 0),
                                  ("checkpoint_every", o.checkpoint_every, 0),
                                  ("formats", o.formats, ["h5md"])):
            if value != unset or f"output.{key}" in typed:
                raise ParameterError(f"output.{key}", value, "an output directory to write "
                                     "to (--out DIR, or dir in the [output] table): "
                                     "nothing is written without one")
    return config


def _say_where_it_continues(config, files) -> None:
    """One line on stderr (terminal or not): where a resumed run goes on from, once the
    checkpoint is known to belong to this configuration (run_config checks again)."""
    from wetgas.io.checkpoint import read_checkpoint
    from wetgas.runs.config import load_config
    from wetgas.runs.simulate import resume_mismatch

    if not files.checkpoint.exists():
        typer.echo(f"wetgas: no checkpoint in {files.dir}: starting the run from the "
                   "beginning", err=True)
        return
    if files.config.is_file():
        mismatch = resume_mismatch(files.dir, load_config(files.config), config)
        if mismatch is not None:
            raise mismatch
    state = read_checkpoint(files.checkpoint, expect_config_hash=config.config_hash())
    info = state.params.get("driver") or {}
    exact = "" if info.get("exact", True) else (" (not bitwise: the checkpoint was taken "
                                                "between synchronisation points)")
    typer.echo(f"wetgas: resuming {files.dir} from its checkpoint at collision "
               f"{state.counter('collisions'):,} ({info.get('phase', '?')}){exact}", err=True)
