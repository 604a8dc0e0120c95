"""``wetgas ensemble``: the collision ensemble measured on the engine (issue 11, part 1).

Runs a gas, scans its event log at every encounter (dry: core collision; wet: capture)
and prints <x_i/l>, <ln x_i/l> with block errors, the mean free path, consecutive
correlations and the recollision fraction, against the paper's Eq. (average) and the
molecular-chaos ensemble of real collisions (docs/assumptions.md).  ``--out DIR``
writes ``summary.json`` (every statistic, the wet-gas cycle classes included) and
``histograms.nc`` (netCDF4 through xarray/h5netcdf), both atomically.  Progress (warm-up,
then the measured collisions of ``--collisions``) goes to stderr
(:mod:`wetgas.cli.progress`).
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from wetgas.cli.errors import flags_named, handle_errors
from wetgas.cli.progress import ProgressLine
from wetgas.io.text import dumps, key_values, to_jsonable

__all__ = ["ensemble", "FLAGS"]

#: The flag of every parameter the analysis may refuse (messages name what was typed).
FLAGS = {"dim": "--dim", "n": "--n", "phi": "--phi", "density": "--density",
         "phi/density": "--phi/--density", "model": "--model", "eloss": "--eloss",
         "rcrit": "--rcrit", "steps": "--steps", "thermostat": "--thermostat",
         "temperature": "--temperature", "warmup_collisions": "--warmup-collisions",
         "collisions": "--collisions", "seed": "--seed", "blocks": "--blocks",
         "out": "--out"}


@handle_errors
def ensemble(
    dim: int = typer.Option(..., "--dim", help="spatial dimension D: 2 or 3"),
    n: int = typer.Option(..., "--n", help="number of grains N >= 2"),
    phi: float | None = typer.Option(None, "--phi", help="packing fraction"),
    density: float | None = typer.Option(None, "--density", help="number density n sigma^D"),
    model: str = typer.Option(..., "--model", help="dry | minimal | extended"),
    eloss: float = typer.Option(0.0, "--eloss", help="E_loss > 0 (wet models)"),
    rcrit: float = typer.Option(1.0, "--rcrit", help="r_crit / sigma > 1 (wet models)"),
    steps: int = typer.Option(8, "--steps", help="staircase steps (extended only)"),
    thermostat: str = typer.Option("none", "--thermostat", metavar="KIND",
                                   help="none | rescale | andersen"),
    temperature: float = typer.Option(..., "--temperature", help="initial temperature T0"),
    warmup_collisions: int | None = typer.Option(
        None, "--warmup-collisions", help="collisions before measuring (default 20 N)"),
    collisions: int = typer.Option(..., "--collisions", help="core collisions measured"),
    seed: int = typer.Option(0, "--seed", help="root seed >= 0"),
    blocks: int = typer.Option(20, "--blocks", help="blocks of the error analysis"),
    out: Path | None = typer.Option(None, "--out", help="directory for summary.json and "
                                    "histograms.nc"),
    as_json: bool = typer.Option(False, "--json", help="print the JSON document only"),
):
    """The collision ensemble of the gas against the paper's Eq. (average).

    Example: wetgas ensemble --dim 2 --n 400 --density 0.01 --model dry --temperature 1
    --collisions 100000 --seed 1 --json
    """
    from wetgas.analysis.measure import JSON_KEYS, histograms, measure_ensemble
    from wetgas.errors import ParameterError
    from wetgas.io.atomic import atomic_path, atomic_write

    if out is not None and out.exists() and not out.is_dir():
        raise ParameterError("--out", str(out), "a directory (or a path to create one)")
    bar = ProgressLine(label="ensemble")
    bar.say(f"ensemble: N = {n}, {collisions} core collisions measured after a warm-up")
    with flags_named(FLAGS):
        try:
            stats, scanner = measure_ensemble(
                dim, n, phi=phi, density=density, model=model, eloss=eloss, rcrit=rcrit,
                steps=steps, thermostat=thermostat, temperature=temperature,
                warmup_collisions=warmup_collisions, collisions=collisions, seed=seed,
                blocks=blocks, progress=bar)
        finally:
            bar.close()
    doc = {k: stats[k] for k in JSON_KEYS}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)  # only once the run has succeeded
        ds = histograms(scanner, stats)
        with atomic_path(out / "histograms.nc") as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
        with atomic_write(out / "summary.json") as fh:
            fh.write(json.dumps(to_jsonable(stats), indent=1).encode())
    if as_json:
        typer.echo(dumps(doc))
    else:
        flat = {k: v for k, v in doc.items() if not isinstance(v, dict)}
        for key in ("paper_prediction", "collision_ensemble_prediction"):
            for sub, v in doc[key].items():
                flat[f"{key}.{sub}"] = v
        for sub, v in doc["consecutive_correlations"].items():
            flat[f"correlation.{sub}"] = v
        typer.echo(key_values(flat))
