"""``wetgas lyapunov``: a tangent-space run (Lyapunov spectrum, KS entropy) from TOML/flags.

The flags build (or override the keys of) a :class:`~wetgas.runs.config.LyapunovConfig`,
so a run from flags is validated exactly like one from a file, and both go through
:func:`wetgas.runs.lyapunov.run_lyapunov`.  ``--json`` prints the summary and nothing
else on stdout; otherwise a readable table.  A progress line with ETA goes to stderr
(:mod:`wetgas.cli.progress`: redrawn on a terminal, a line every few seconds in a log;
updated within the engine's pieces, after re-orthonormalisations).  Bad input exits with
status 2 and a message naming the parameter, before anything is written; Ctrl-C writes
a checkpoint (with ``--out``; without one it stops at once), says how to resume and exits
with status 130.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from wetgas.cli.errors import handle_errors, rename_parameters
from wetgas.cli.progress import ProgressLine
from wetgas.cli.simulate import FLAGS as SIMULATE_FLAGS
from wetgas.cli.simulate import layer_flags, refuse_flags_that_cannot_act
from wetgas.io.text import dumps, key_values

__all__ = ["lyapunov", "build_config", "render"]

#: Flags that set keys of the ``[lyapunov]`` table.
TABLE_KEYS = ("k", "reortho_every", "transient", "collisions", "blocks", "max_spread",
              "full_method", "h_by_event")

#: The flag of each configuration key (what a message names when the user typed it).
FLAGS = {**{k: f for k, f in SIMULATE_FLAGS.items()
            if k not in ("warmup_collisions", "collisions", "time", "collisions/time")
            and not k.startswith("output.") and k != "initial"},
         **{f"lyapunov.{k}": "--" + k.replace("_", "-") for k in TABLE_KEYS},
         "max_spread": "--max-spread",  # as the tangent driver names it
         "out": "--out", "checkpoint_seconds": "--checkpoint-seconds",
         "checkpoint_every": "--checkpoint-every"}


def _run(config, **kwargs):
    """The driver call (a seam for tests)."""
    from wetgas.runs.lyapunov import run_lyapunov

    return run_lyapunov(config, **kwargs)


def build_config(config_file: Path | None, overrides: dict):
    """The LyapunovConfig of a ``wetgas lyapunov`` call: file keys, then flags on top.

    Parameters
    ----------
    config_file : Path or None
        TOML file (or ``None``: the flags alone).
    overrides : dict
        Keys given as flags (``None`` values are ignored); those of :data:`TABLE_KEYS`
        go into the ``[lyapunov]`` table.  ``phi`` replaces a file's ``density`` and
        ``density`` a file's ``phi``.

    Returns
    -------
    LyapunovConfig

    Raises
    ------
    ConfigError
        Naming the key (and the file, if there is one).
    """
    from wetgas.runs.config import ConfigError, LyapunovConfig, read_toml

    gas = {k: v for k, v in overrides.items() if k not in TABLE_KEYS}
    table = {k: overrides[k] for k in TABLE_KEYS if k in overrides}
    data = layer_flags({} if config_file is None else read_toml(config_file), gas,
                       (("phi", "density"),), "lyapunov", table)
    try:
        return LyapunovConfig.from_dict(data)
    except ConfigError as exc:
        if config_file is not None:
            exc.args = (f"{exc.args[0]} [in {os.fspath(config_file)}]",)
        raise


def render(summary: dict, files=None) -> str:
    """The readable table of a summary: every scalar, the spectrum's ends, the theory
    (and the output directory ``files``, if given)."""
    lam = summary["exponents"]
    shown = {k: v for k, v in summary.items()
             if k not in ("exponents", "errors", "theory", "config", "provenance")}
    head = ", ".join("-inf" if x is None else f"{x:.6g}" for x in lam[:4])
    tail = ", ".join("-inf" if x is None else f"{x:.6g}" for x in lam[-2:])
    shown = {"exponents": f"{len(lam)}: {head}, ..., {tail}", **shown}
    th = summary["theory"]
    for measure in ("paper", "flux"):
        t = th[measure]
        shown[f"theory ({measure})"] = (f"h/(N nu_enc) = {t['h_per_collision']:.6g}  "
                                        f"(A = {t['A']:.6g}, B = {t['B']:.6g}; "
                                        f"{th['model']}, E_loss/T = {th['eps']:.6g})")
    split, err = shown.pop("h_by_event"), shown.pop("h_by_event_error")
    check = shown.pop("h_by_event_check")
    if split is not None:  # --h-by-event: one row per class that takes part
        shown.update({f"h_by_event {c}": f"{v:.6g} +- {err[c]:.2g}"
                      for c, v in split.items() if v != 0.0})
        shown["h_by_event check"] = (f"residual {check['residual']:.3g}, QR mismatch "
                                     f"{check['max_qr_mismatch']:.3g} nats")
    if files is not None:
        shown["files"] = os.fspath(files)
    return key_values(shown)


@handle_errors
def lyapunov(
    config_file: Path | None = typer.Argument(
        None, metavar="CONFIG.toml", exists=True, dir_okay=False,
        help="tangent-run configuration (TOML with a lyapunov table); flags override it"),
    dim: int | None = typer.Option(None, "--dim", help="spatial dimension D: 2 or 3"),
    n: int | None = typer.Option(None, "--n", help="number of particles N >= 2"),
    phi: float | None = typer.Option(None, "--phi", help="packing fraction"),
    density: float | None = typer.Option(None, "--density", help="n sigma^D (or --phi)"),
    model: str | None = typer.Option(None, "--model", help="dry | minimal (the square "
                                     "well) | extended"),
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
        None, "--elastic-speed", help="impacts slower than this bounce elastically"),
    thermostat: str | None = typer.Option(
        None, "--thermostat", metavar="KIND", help="none (default) | rescale | andersen; "
        "kicks at every re-orthonormalisation"),
    thermostat_every: int | None = typer.Option(
        None, "--thermostat-every", help="collisions between kicks (= --reortho-every)"),
    andersen_fraction: float | None = typer.Option(
        None, "--andersen-fraction", help="fraction re-drawn per Andersen kick (0, 1]"),
    k: int | None = typer.Option(None, "--k", help="tangent vectors, 1..2DN (default "
                                 "2DN; DN suffice for h_KS)"),
    reortho_every: int | None = typer.Option(
        None, "--reortho-every", help="core collisions between re-orthonormalisations "
        "(default: adaptive, from the growth seen; thermostat kicks then every N/4)"),
    transient: int | None = typer.Option(None, "--transient", help="core collisions "
                                         "before measuring"),
    collisions: int | None = typer.Option(None, "--collisions",
                                          help="core collisions measured"),
    blocks: int | None = typer.Option(None, "--blocks", help="blocks for the error bars "
                                      "(default 10)"),
    max_spread: float | None = typer.Option(
        None, "--max-spread", help="precision guard in nats, [1, 36] (default 30): a QR "
        "whose ln|R_ii| spread exceeds it is redone over half the collisions"),
    full_method: str | None = typer.Option(
        None, "--full-method", metavar="METHOD", help="auto (default: halves where they "
        "apply) | halves (D N vectors forward, D N by the inverse transpose: full "
        "spectrum, no thermostat) | direct"),
    h_by_event: bool = typer.Option(
        False, "--h-by-event", help="also split ks_entropy by event class (h_by_event in "
        "the summary; costs O(k^2) per event)"),
    seed: int | None = typer.Option(None, "--seed", help="root seed >= 0"),
    out: Path | None = typer.Option(None, "--out", help="output directory (files written "
                                    "only with one)"),
    resume: bool = typer.Option(False, "--resume", help="continue the run in --out DIR "
                                "from its checkpoint (bitwise as if never interrupted)"),
    checkpoint_seconds: float | None = typer.Option(
        None, "--checkpoint-seconds", help="wall seconds between checkpoints (with --out; "
        "default 60)"),
    checkpoint_every: int | None = typer.Option(
        None, "--checkpoint-every", help="core collisions between checkpoints (with --out)"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as JSON only"),
):
    """Lyapunov spectrum and KS entropy of the wet granular gas, with the theory beside.

    From flags: wetgas lyapunov --dim 2 --n 36 --density 0.05 --model minimal
    --eloss 0.1 --rcrit 1.1 --temperature 1 --transient 2000 --collisions 20000
    --seed 1 --json

    From a file: wetgas lyapunov run.toml --out DIR

    Continue an interrupted run: wetgas lyapunov --out DIR --resume
    """
    from wetgas.errors import ParameterError, WetgasError

    overrides = {"dim": dim, "n": n, "phi": phi, "density": density, "model": model,
                 "steps": steps, "eloss": eloss, "rcrit": rcrit, "temperature": temperature,
                 "restitution": restitution, "elastic_speed": elastic_speed,
                 "thermostat": thermostat, "thermostat_every": thermostat_every,
                 "andersen_fraction": andersen_fraction, "k": k,
                 "reortho_every": reortho_every, "transient": transient,
                 "collisions": collisions, "blocks": blocks, "max_spread": max_spread,
                 "full_method": full_method, "h_by_event": h_by_event or None, "seed": seed}
    typed = {("lyapunov." + k if k in TABLE_KEYS else k) for k, v in overrides.items()
             if v is not None} | {"checkpoint_seconds", "checkpoint_every", "out"}
    if out is None:  # a checkpoint cadence without a directory to write to is a mistake
        for name, value in (("checkpoint_every", checkpoint_every),
                            ("checkpoint_seconds", checkpoint_seconds)):
            if value is not None:
                raise ParameterError(FLAGS[name], value, "an output directory to write "
                                     "checkpoints to (--out DIR): nothing is written "
                                     "without one")
    if checkpoint_seconds is None:
        checkpoint_seconds = 60.0
    try:
        summary = _configure_and_run(config_file, overrides, out, resume, checkpoint_seconds,
                                     checkpoint_every)
    except WetgasError as exc:
        # name what the user typed: the flag (every key is a flag without a file)
        rename_parameters(exc, {k: f for k, f in FLAGS.items()
                                if (config_file is None and not resume) or k in typed})
        raise
    _warn_if_cooled(summary)
    if as_json:
        typer.echo(dumps(summary))
        return
    typer.echo(render(summary, files=out))


def _warn_if_cooled(summary: dict) -> None:
    """On stderr: a free-cooling run whose gas lost more than half of T0 (E_loss/T grew
    during the run, so the theory's line, computed at T0, no longer describes it)."""
    T0 = summary["config"]["temperature"]
    T = min(summary["temperature_start"], summary["temperature_end"])
    if summary["thermostat"] == "none" and T < 0.5 * T0:
        typer.echo(f"wetgas: warning: the gas cooled to T = {T:.3g} (T0 = {T0:g}) during "
                   "the run; the theory's line is for T0 (use --thermostat to hold T)",
                   err=True)


def _configure_and_run(config_file, overrides, out, resume, checkpoint_seconds,
                       checkpoint_every):
    """The configuration of the call (file, or the run's own on resume, flags on top),
    then the run with a progress line; returns the summary."""
    from wetgas.errors import ParameterError
    from wetgas.runs.lyapunov import LyapunovFiles, check_tangent_memory

    if resume and out is None:
        raise ParameterError("--out", None, "the directory of the run to resume (--out "
                             "DIR)")
    source = config_file
    if resume and config_file is None:  # the run's own configuration, flags on top (a
        source = LyapunovFiles(out).config  # flag that changes it is then named)
        if not source.is_file():
            if all(v is None for v in overrides.values()):
                raise ParameterError("--out", os.fspath(out), "the directory of an "
                                     "earlier run (with config.toml), or give the "
                                     "configuration too")
            source = None
    config = build_config(source, overrides)
    refuse_flags_that_cannot_act(config, overrides)
    if resume and not LyapunovFiles(out).checkpoint.exists():
        typer.echo(f"wetgas: no checkpoint in {out}: starting the run from the beginning",
                   err=True)
    check_tangent_memory(config)  # before the start line: a run too big says only that
    bar = ProgressLine(label="lyapunov")
    lyap = config.lyapunov  # at once: building a large run takes seconds
    bar.say(f"lyapunov: N = {config.n}, {lyap.k or 'all'} tangent vectors, "
            f"{lyap.transient} transient + {lyap.collisions} measured core collisions")
    try:
        summary = _run(config, out=out, progress=bar, resume=resume,
                       checkpoint_seconds=checkpoint_seconds,
                       checkpoint_every=checkpoint_every)
    finally:
        bar.close()
    return summary
