"""How every CLI command fails: one line on stderr and a status a script can test."""

from __future__ import annotations

import functools

import typer

from wetgas.errors import WetgasError

#: Exit status for bad input (as click uses for usage errors).
EXIT_BAD_INPUT = 2
#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


def handle_errors(fn):
    """WetgasError -> ``error: ...`` on stderr, status 2; an interrupted simulation ->
    its message (how to resume), status 130."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from wetgas.runs.simulate import RunInterrupted

        try:
            return fn(*args, **kwargs)
        except WetgasError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(code=EXIT_BAD_INPUT) from None
        except RunInterrupted as exc:
            typer.echo(f"wetgas: {exc}", err=True)
            raise typer.Exit(code=EXIT_INTERRUPTED) from None

    return wrapper
