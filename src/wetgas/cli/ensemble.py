"""``wetgas ensemble``: the collision ensemble measured on the engine (issue 11, part 1).

Runs a gas, scans its event log at every encounter (dry: core collision; wet: capture)
and prints <x_i/l>, <ln x_i/l> with block errors, the mean free path, consecutive
correlations and the recollision fraction, against the paper's Eq. (average) and the
molecular-chaos ensemble of real collisions (docs/assumptions.md), and for a wet gas its
bound and binding statistics (``wet``).  ``--out DIR``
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


#: Memory of a measurement: per grain the engine's 2 kB and the scanner's per-grain
#: tables; per collision run (warm-up included) the encounter records, measured 0.88 kB
#: (D = 2, N = 2e4, 2e5 and 4e5 collisions), doubled for safety.
BYTES_PER_GRAIN = 2560
BYTES_PER_RECORDED_COLLISION = 2048


@handle_errors
def ensemble(
    dim: int = typer.Option(..., "--dim", help="spatial dimension D: 2 or 3"),
    n: int = typer.Option(..., "--n", help="number of grains N >= 2"),
    phi: float | None = typer.Option(None, "--phi", help="packing fraction"),
    density: float | None = typer.Option(None, "--density", help="number density n sigma^D"),
    model: str = typer.Option(..., "--model", help="dry | minimal | extended"),
    eloss: float | None = typer.Option(None, "--eloss", help="E_loss > 0 (wet models)"),
    rcrit: float | None = typer.Option(None, "--rcrit", help="r_crit / sigma > 1 (wet "
                                       "models)"),
    steps: int | None = typer.Option(None, "--steps", help="staircase steps (extended "
                                     "only; default 8)"),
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
    with flags_named(FLAGS):
        _check_bounds(n, model, eloss, rcrit, steps, warmup_collisions, collisions, seed,
                      blocks)
    bar = ProgressLine(label="ensemble")
    bar.say(f"ensemble: N = {n}, {collisions} core collisions measured after a warm-up")
    wet = model != "dry"
    with flags_named(FLAGS):
        try:
            stats, scanner = measure_ensemble(
                dim, n, phi=phi, density=density, model=model,
                eloss=0.0 if eloss is None else eloss, rcrit=1.0 if rcrit is None else rcrit,
                steps=8 if steps is None else steps, thermostat=thermostat,
                temperature=temperature, warmup_collisions=warmup_collisions,
                collisions=collisions, seed=seed, blocks=blocks, progress=bar)
        finally:
            bar.close()
    doc = {k: stats[k] for k in JSON_KEYS + (("wet",) if wet else ())}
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
        for sub, v in doc.get("wet", {}).items():
            flat[f"wet.{sub}"] = v
        typer.echo(key_values(flat))


def _check_bounds(n, model, eloss, rcrit, steps, warmup_collisions, collisions, seed,
                  blocks) -> None:
    """The limits of the run layer (collisions, seed, blocks) before the run, the flags
    that cannot act refused, and the memory the run needs checked against the machine's."""
    from wetgas.errors import ParameterError, check_range
    from wetgas.runs.config import MAX_BLOCKS, MAX_COLLISIONS, MAX_SEED
    from wetgas.runs.simulate import check_memory

    if model == "dry":
        for name, value in (("eloss", eloss), ("rcrit", rcrit)):
            if value is not None:
                raise ParameterError(name, value, "only for a wet model (minimal or "
                                     "extended): a dry run has no bridges, leave it out")
    if steps is not None and model != "extended":
        raise ParameterError("steps", steps, "only for model = 'extended' (leave it out "
                             "for 'dry' and 'minimal')")
    check_range("collisions", collisions, 1, MAX_COLLISIONS)
    if warmup_collisions is not None:
        check_range("warmup_collisions", warmup_collisions, 0, MAX_COLLISIONS)
    check_range("seed", seed, 0, MAX_SEED)
    check_range("blocks", blocks, 2, MAX_BLOCKS)
    if blocks > collisions:
        raise ParameterError("blocks", blocks, f"<= --collisions = {collisions} (a block "
                             "holds at least one collision)")
    if n >= 2:  # (smaller: measure_ensemble names it)
        warm = 20 * n if warmup_collisions is None else warmup_collisions
        check_memory(n, BYTES_PER_RECORDED_COLLISION * (warm + collisions),
                     per_particle=BYTES_PER_GRAIN, extra_key=("collisions", collisions),
                     what="an ensemble measurement (it keeps a record of every encounter)")
