"""How every CLI command fails: one line on stderr and a status a script can test.

Bad input (:class:`~wetgas.errors.WetgasError`), operating-system and HDF5 errors
(:class:`OSError`, which h5py raises for files it cannot open) and running out of memory
end with ``error: ...`` on stderr and status 2, without a traceback; the global option
``wetgas --debug`` adds the traceback.  Ctrl-C during a simulation ends with its message
(how to resume) and status 130.
"""

from __future__ import annotations

import contextlib
import functools
import os
import traceback

import typer

from wetgas.errors import WetgasError

#: Exit status for bad input (as click uses for usage errors).
EXIT_BAD_INPUT = 2
#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130

_debug = {"on": False}


def set_debug(on: bool) -> None:
    """Show tracebacks of handled errors (the global ``--debug`` option)."""
    _debug["on"] = bool(on)


def describe_os_error(exc: OSError) -> str:
    """``PATH: cause`` of an OSError (both paths of a rename), or its text."""
    cause = exc.strerror or str(exc) or type(exc).__name__
    paths = [os.fspath(p) for p in (exc.filename, exc.filename2) if p is not None]
    if not paths:
        return cause
    return f"{' -> '.join(str(p) for p in paths)}: {cause}"


def rename_parameters(exc: WetgasError, names: dict[str, str]) -> None:
    """Say the flags the user typed instead of the configuration keys they set.

    ``names`` maps a key (``elastic_speed``, ``output.trajectory_every``) to the flag
    (``--elastic-speed``); the message's ``invalid KEY =`` become ``invalid FLAG =`` and
    the error's ``name`` the flag.
    """
    if not exc.args:
        return
    text = str(exc.args[0])
    for key, flag in names.items():
        text = text.replace(f"invalid {key} = ", f"invalid {flag} = ")
    exc.args = (text, *exc.args[1:])
    if getattr(exc, "name", None) in names:
        exc.name = names[exc.name]


@contextlib.contextmanager
def flags_named(names: dict[str, str]):
    """Inside the block, WetgasErrors name the flags (:func:`rename_parameters`)."""
    try:
        yield
    except WetgasError as exc:
        rename_parameters(exc, names)
        raise


def _fail(message: str, code: int = EXIT_BAD_INPUT, hint: bool = False):
    if _debug["on"]:
        typer.echo(traceback.format_exc().rstrip() + "\n", err=True)
    typer.echo(message, err=True)
    if hint and not _debug["on"]:
        typer.echo("(wetgas --debug COMMAND ... shows the traceback)", err=True)
    raise typer.Exit(code=code) from None


def handle_errors(fn):
    """WetgasError, OSError, MemoryError -> ``error: ...`` on stderr, status 2; an
    interrupted simulation -> its message (how to resume), status 130."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from wetgas.runs.simulate import RunInterrupted

        try:
            return fn(*args, **kwargs)
        except WetgasError as exc:
            _fail(f"error: {exc}")
        except RunInterrupted as exc:
            _fail(f"wetgas: {exc}", EXIT_INTERRUPTED)
        except OSError as exc:
            _fail(f"error: {describe_os_error(exc)}", hint=True)
        except MemoryError:
            _fail("error: out of memory (the machine cannot hold what this command "
                  "needs: fewer particles, or a smaller grid)", hint=True)

    return wrapper
