"""``wetgas sweep``: run a parameter sweep into a store, show its status, gather it.

``run`` says on stderr what will run where before the executor starts (a dask cluster
takes seconds), then a progress line per finished task (tasks done of total, with the
elapsed time and an ETA) and, serial or on dask, the progress of the running tasks every
few seconds; ``--json`` prints the counts on stdout.  Bad input (sweep file,
executor flags, store, a scheduler that does not answer) exits with status 2 before
anything is written; failed tasks exit with status 1 after the others finished (their
errors are in the store: ``wetgas sweep status DIR``); Ctrl-C stops with status 130 and a
rerun of the same command continues.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import typer

from wetgas.cli import progress
from wetgas.cli.errors import EXIT_INTERRUPTED, handle_errors
from wetgas.cli.progress import EVERY_S, clock_text
from wetgas.io.text import dumps, key_values

__all__ = ["sweep_app", "ProgressReport"]

sweep_app = typer.Typer(no_args_is_help=True,
                        help="Parameter sweeps: run a grid of runs into a store, status, "
                             "gather into netCDF.")

#: Exit status when some tasks of a sweep failed (the others completed).
EXIT_TASKS_FAILED = 1


class ProgressReport:
    """Progress of a sweep on a stream: a first line saying what will run and where
    (before the executor starts), a line per finished task, and the running tasks'
    progress (serial, dask), throttled by wall time as :class:`ProgressLine`; on a
    terminal the task lines are redrawn in place.

    Parameters
    ----------
    stream : file object
        Default ``sys.stderr``.
    prefix : str
        Start of every line.
    tty : bool, optional
        Redraw in place; default: whether ``stream`` is a terminal.
    clock : callable, optional
        Monotonic seconds (default :data:`wetgas.cli.progress.now`).
    """

    def __init__(self, stream=None, prefix: str = "sweep", tty: bool | None = None,
                 clock=None):
        self.stream = sys.stderr if stream is None else stream
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty and isatty())
        self.tty = tty
        self.prefix = prefix
        self.clock = progress.now if clock is None else clock
        self.min_interval = 0.2 if tty else EVERY_S
        self._last = -math.inf

    def _tasks(self, info) -> str:
        k = info["done"] + info["failed"]
        fail = f", {info['failed']} failed" if info["failed"] else ""
        return (f"{self.prefix}: {k}/{info['to_run']} tasks{fail}  elapsed "
                f"{clock_text(info['elapsed_s'])}  ETA {clock_text(info['eta_s'])}")

    @staticmethod
    def _running(running: dict) -> str:
        parts = []
        for h, m in running.items():
            count = "" if m.get("done") is None else (
                f" {m['done']:,}" + ("" if m.get("total") is None else f"/{m['total']:,}"))
            pct = "" if m.get("fraction") is None else f" ({100 * m['fraction']:.0f}%)"
            parts.append(f"{h[:12]} {m['phase']}{count}{pct}")
        return "  running: " + ", ".join(parts)

    def _write(self, line: str, end: bool) -> None:
        self.stream.write(("\r" + line + "\x1b[K" if self.tty else line)
                          + ("\n" if end or not self.tty else ""))
        self.stream.flush()

    def __call__(self, info: dict) -> None:
        last = info.get("last")
        now = self.clock()
        if last is None and info.get("running"):
            if now - self._last < self.min_interval:
                return
            self._last = now
            self._write(self._tasks(info) + self._running(info["running"]), end=False)
            return
        if last is None:
            where = f" ({info['executor']})" if info.get("executor") else ""
            self.stream.write(f"{self.prefix}: {info['tasks']} tasks, {info['skipped']} done "
                              f"before, {info['to_run']} to run{where}\n")
            self.stream.flush()
            return
        self._last = now
        k = info["done"] + info["failed"]
        line = self._tasks(info)
        if last["status"] == "failed":
            line += f"  (failed {last['hash'][:12]}: {last.get('error', '')[:120]})"
        self._write(line, end=k == info["to_run"] or last["status"] == "failed")


@sweep_app.command("run")
@handle_errors
def sweep_run(
    sweep_file: Path = typer.Argument(..., metavar="SWEEP.toml", help="the sweep file"),
    store: Path = typer.Option(..., "--store", help="results directory (created; a rerun "
                               "continues it)"),
    executor: str = typer.Option("serial", "--executor",
                                 help="serial | processes | dask"),
    workers: int | None = typer.Option(None, "--workers", help="worker processes for "
                                       "processes / dask (default: the CPU count)"),
    scheduler: str | None = typer.Option(None, "--scheduler", help="address of a running "
                                         "dask scheduler, tcp://HOST:PORT (implies "
                                         "--executor dask)"),
    as_json: bool = typer.Option(False, "--json", help="print {tasks, done, skipped, "
                                 "failed} as JSON"),
):
    """Run every task of SWEEP.toml that the store does not hold yet.

    Example: wetgas sweep run sweeps/kse_map_quick.toml --store runs/quick --executor dask
    --workers 2
    """
    from wetgas.sweep import run_sweep

    if scheduler is not None and executor == "serial":
        executor = "dask"
    report = ProgressReport()

    def progress(info):
        for path, why in info.get("unreadable", {}).items():  # at the start
            typer.echo(f"wetgas: warning: {path} cannot be read ({why}): its task is run "
                       "again", err=True)
        report(info)

    try:
        counts = run_sweep(sweep_file, store, executor=executor, workers=workers,
                           scheduler=scheduler, progress=progress)
    except KeyboardInterrupt:
        typer.echo(f"wetgas: sweep interrupted; the finished tasks are in {store}: run the "
                   "same command again to continue", err=True)
        raise typer.Exit(code=EXIT_INTERRUPTED) from None
    typer.echo(dumps(counts) if as_json else key_values(counts))
    if counts["failed"]:
        typer.echo(f"wetgas: {counts['failed']} task(s) failed; their errors: wetgas sweep "
                   f"status {os.fspath(store)} (a rerun retries them)", err=True)
        raise typer.Exit(code=EXIT_TASKS_FAILED)


@sweep_app.command("status")
@handle_errors
def sweep_status(
    store: Path = typer.Argument(..., metavar="DIR", help="a sweep store"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
):
    """Tasks of a store: done, failed (with their errors), pending."""
    from wetgas.sweep import status

    info = status(store)
    if as_json:
        typer.echo(dumps(info))
        return
    errors = info.pop("errors")
    unreadable = info.pop("unreadable_files")
    info["dims"] = ", ".join(f"{k}: {v}" for k, v in info["dims"].items())
    typer.echo(key_values(info))
    for h, err in errors.items():
        typer.echo(f"failed {h[:12]}: {err}")
    for path, why in unreadable.items():
        typer.echo(f"unreadable {path}: {why} (not done: 'wetgas sweep run' runs it again)")


@sweep_app.command("gather")
@handle_errors
def sweep_gather(
    store: Path = typer.Argument(..., metavar="DIR", help="a sweep store"),
    out: Path = typer.Option(..., "--out", help="netCDF file to write (FILE.nc)"),
):
    """Gather a store into one netCDF file: grid keys and seed as dimensions, every summary
    key a variable (open it with xarray.open_dataset(FILE, engine="h5netcdf"))."""
    from wetgas.sweep import gather, status

    typer.echo(gather(store, out))
    info = status(store)
    if info["done"] < info["tasks"]:
        typer.echo(f"wetgas: warning: {info['done']} of {info['tasks']} tasks are done "
                   f"({info['failed']} failed, {info['pending']} pending): the others hold "
                   "NaN (\"\" for strings) and task_status says why", err=True)
