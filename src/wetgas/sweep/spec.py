"""Sweep files: a base run configuration and a grid over its keys, expanded into tasks.

A sweep file is TOML::

    command = "lyapunov"          # or "simulate"
    [base]                        # a run configuration of that command, without what the
    dim = 2                       # sweep sets
    ...
    [sweep]
    grid = { density = [0.001, 0.01], rcrit = [1.05, 1.1] }     # Cartesian product
    zip = { eloss_over_t = [0.0, 0.1], model = ["dry", "minimal"] }  # varied together
    seeds = 3                     # or a list [1, 2, 3]; optional root_seed = 0

Keys of ``grid`` and ``zip`` are the command's run keys, dotted for its tables
(``lyapunov.k``), or a derived key (:data:`DERIVED`: ``eloss_over_t`` sets
``eloss = eloss_over_t * temperature``).  Each ``grid`` key is one dimension of the
gathered data; the ``zip`` keys share one dimension, named after the first of them (the
others are coordinates along it; ``[[sweep.zip]]`` tables give one such dimension each);
``seed`` is the last dimension.  An integer ``seeds``
draws that many seeds from ``numpy.random.SeedSequence(root_seed)`` (the i-th seed
depends on ``root_seed`` and ``i`` only, never on the order tasks run in); a list is used
as given; without ``seeds`` the base's ``seed`` is the only one.

Every task configuration is validated by the command's own configuration class before
anything runs; a bad value names the grid point.  Grid points whose configurations are
identical (the dry model ignores ``rcrit``) share one task: a task is its configuration
hash.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import typing
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, field_validator

from wetgas.errors import ParameterError
from wetgas.runs.config import ConfigError, _Model, read_toml

__all__ = ["SweepError", "SweepSpec", "Task", "Dimension", "COMMANDS", "DERIVED", "MAX_POINTS",
           "load_sweep", "parse_sweep", "config_class"]

#: The commands a sweep can run: name -> (configuration class, in wetgas.runs.config).
COMMANDS = {"simulate": "RunConfig", "lyapunov": "LyapunovConfig"}

#: Derived grid keys: name -> (the run key it sets, what it means).
DERIVED = {"eloss_over_t": ("eloss", "E_loss / T0: sets eloss = eloss_over_t * temperature")}

#: Most grid points a sweep may have (seeds included): every point's configuration is
#: validated before anything runs, ~0.3 ms each, so 30 s at the limit.
MAX_POINTS = 100_000

#: Run-key tables a sweep may not set: the store keeps each task's results.
FORBIDDEN_TABLES = {"output": "a sweep keeps each task's summary in its store; runs of a "
                              "sweep write no files of their own"}


class SweepError(ParameterError):
    """A sweep file, a store or a sweep run is invalid; names the key and, where one is
    to blame, the grid point."""

    def __init__(self, name: str, value, allowed: str, point: str | None = None,
                 others: int = 0):
        super().__init__(name, value, allowed)
        self.point = point
        where = f" at grid point {point}" if point else ""
        more = f" (and {others} more grid points fail)" if others else ""
        self.args = (f"invalid {name} = {value!r}{where}: allowed is {allowed}{more}",)


def config_class(command: str):
    """The configuration class of a sweep command (``RunConfig``, ``LyapunovConfig``)."""
    import wetgas.runs.config as rc

    if command not in COMMANDS:
        raise SweepError("command", command, f"one of {sorted(COMMANDS)}")
    return getattr(rc, COMMANDS[command])


class _SweepTable(_Model):
    grid: dict[str, list[Any]] = {}
    zip: dict[str, list[Any]] | list[dict[str, list[Any]]] = {}
    seeds: list[int] | int | None = None
    root_seed: int | None = None

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, v):
        if isinstance(v, int) and not 1 <= v <= MAX_POINTS:
            raise ParameterError("sweep.seeds", v, f"an integer count >= 1 and <= "
                                 f"{MAX_POINTS:,} (the most grid points of a sweep), or a "
                                 "list of seeds >= 0")
        if isinstance(v, list):
            if not v:
                raise ParameterError("sweep.seeds", v, "a non-empty list of seeds >= 0")
            if any(s < 0 for s in v) or len(set(v)) != len(v):
                raise ParameterError("sweep.seeds", v, "distinct integers >= 0")
        return v

    @field_validator("root_seed")
    @classmethod
    def _root(cls, v):
        if v is not None and v < 0:
            raise ParameterError("sweep.root_seed", v, "an integer >= 0")
        return v


class _SweepFile(_Model):
    command: str
    base: dict[str, Any]
    sweep: _SweepTable

    @field_validator("command")
    @classmethod
    def _command(cls, v):
        if v not in COMMANDS:
            raise ParameterError("command", v, f"one of {sorted(COMMANDS)}")
        return v


@dataclass(frozen=True)
class Dimension:
    """One dimension of a sweep: its name and the coordinate values along it.

    Attributes
    ----------
    name : str
        The dimension (a grid key, the first zip key, or ``seed``).
    coords : dict of str to list
        Every key varied along it (several for a zip) and its values, equal lengths.
    """

    name: str
    coords: dict

    @property
    def size(self) -> int:
        return len(next(iter(self.coords.values())))


@dataclass(frozen=True)
class Task:
    """One run of a sweep.

    Attributes
    ----------
    hash : str
        The configuration hash (the name of its result file).
    config : dict
        The normalised configuration (plain values; ``config_class(command).from_dict``
        reads it back with the same hash).
    seed : int
        Its seed.
    points : list of dict
        The grid points (coordinate values by key) that share this configuration.
    """

    hash: str
    config: dict
    seed: int
    points: tuple


@dataclass(frozen=True)
class SweepSpec:
    """A validated, expanded sweep.

    Attributes
    ----------
    command : str
        ``'simulate'`` or ``'lyapunov'``.
    text : str
        The sweep file as given (TOML).
    dims : tuple of Dimension
        The dimensions in order, ``seed`` last.
    point_hash : tuple of str
        The task hash of every grid point, in C order over ``dims``.
    tasks : dict of str to Task
        The distinct tasks by hash, in the order of their first grid point.
    hash : str
        SHA-256 of the expanded sweep (command, dimensions, every point's task hash): a
        store holds exactly one sweep.
    """

    command: str
    text: str
    dims: tuple
    point_hash: tuple
    tasks: dict
    hash: str

    @property
    def shape(self) -> tuple:
        return tuple(d.size for d in self.dims)

    def layout(self) -> dict:
        """The JSON-able expansion a store records (dimensions and point -> task)."""
        return {"command": self.command, "hash": self.hash,
                "dims": [{"name": d.name, "coords": d.coords} for d in self.dims],
                "point_hash": list(self.point_hash)}


# ----------------------------------------------------------------------------- keys
def _table_model(annotation):
    """The BaseModel class of a table field (``X``, ``X | None``), or None."""
    for a in (annotation, *typing.get_args(annotation)):
        if isinstance(a, type) and issubclass(a, BaseModel):
            return a
    return None


def run_keys(cls) -> list[str]:
    """Every run key of a configuration class, dotted for its tables."""
    keys = []
    for name, field in cls.model_fields.items():
        sub = _table_model(field.annotation)
        if sub is None:
            keys.append(name)
        else:
            keys += [f"{name}.{k}" for k in sub.model_fields]
    return keys


def _check_key(cls, key: str, where: str) -> None:
    if key in DERIVED:
        return
    if key == "seed":
        raise SweepError(f"{where}.seed", "seed", "a run key other than seed: vary seeds "
                         "with [sweep] seeds = [...] or seeds = COUNT")
    table = key.split(".", 1)[0]
    if table in FORBIDDEN_TABLES and _table_model(cls.model_fields[table].annotation):
        raise SweepError(f"{where}.{key}", key, FORBIDDEN_TABLES[table])
    known = run_keys(cls)
    if key not in known:
        shown = [k for k in known if k.split(".", 1)[0] not in FORBIDDEN_TABLES]
        raise SweepError(f"{where}.{key}", key, "a run key of this command (known: "
                         f"{', '.join(shown)}) or a derived key ({', '.join(DERIVED)})")


def _set(config: dict, key: str, value) -> None:
    node = config
    *tables, last = key.split(".")
    for t in tables:
        node = node.setdefault(t, {})
        if not isinstance(node, dict):
            raise SweepError(f"base.{t}", node, "a table")
    node[last] = value


def _get(config: dict, key: str):
    for part in key.split("."):
        config = config[part]
    return config


def _has(config: dict, key: str) -> bool:
    node = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _scalar(v) -> bool:
    return isinstance(v, bool | int | float | str)


def _label(v) -> str:
    """A grid value as a label: numbers by value (1 and 1.0 are one point), the rest by
    their JSON text (True is not 1)."""
    if isinstance(v, float) and math.isfinite(v) and v.is_integer():
        return str(int(v))
    if isinstance(v, int | float) and not isinstance(v, bool):
        return repr(v)
    return json.dumps(v)


def _fmt_point(point: dict) -> str:
    return "{" + ", ".join(f"{k} = {v!r}" for k, v in point.items()) + "}"


def _seed_list(table: _SweepTable, base: dict) -> list[int]:
    if table.seeds is None:
        if table.root_seed is not None:
            raise SweepError("sweep.root_seed", table.root_seed, "only with an integer "
                             "seeds = COUNT")
        if "seed" not in base:
            raise SweepError("base.seed", "<missing>", "a seed in [base], or [sweep] seeds")
        return [base["seed"]]
    if "seed" in base:
        raise SweepError("base.seed", base["seed"], "left out: [sweep] seeds sets it")
    if isinstance(table.seeds, list):
        if table.root_seed is not None:
            raise SweepError("sweep.root_seed", table.root_seed, "only with an integer "
                             "seeds = COUNT (a list of seeds is used as given)")
        return list(table.seeds)
    root = np.random.SeedSequence(0 if table.root_seed is None else table.root_seed)
    return [int(c.generate_state(1, dtype=np.uint32)[0]) for c in root.spawn(table.seeds)]


def _point_config(base: dict, point: dict) -> dict:
    """The run configuration (a plain dict) of one grid point."""
    cfg = copy.deepcopy(base)
    for key, value in point.items():
        if key not in DERIVED:
            _set(cfg, key, value)
    for key, (target, _) in DERIVED.items():
        if key not in point:
            continue
        x = point[key]
        if isinstance(x, bool) or not isinstance(x, int | float) or not (
                math.isfinite(x) and x >= 0):
            raise ConfigError(key, x, "a finite number >= 0 (E_loss / T0)")
        t0 = cfg.get("temperature")
        if isinstance(t0, bool) or not isinstance(t0, int | float):
            raise ConfigError("temperature", "<missing>" if t0 is None else t0,
                              f"a number in [base] or the grid ({key} needs it)")
        _set(cfg, target, float(x) * float(t0))
    return cfg


def _raise_failures(failures, total: int, swept: dict):
    """One SweepError for the grid points whose configurations are invalid."""
    point, exc = failures[0]
    same = all((e.name, repr(e.value)) == (exc.name, repr(exc.value)) for _, e in failures)
    if len(failures) == total and same and exc.name not in swept:
        # every point fails alike on a key the grid does not set: a mistake in [base]
        raise SweepError(f"base.{exc.name}", exc.value, exc.allowed)
    raise SweepError(exc.name, exc.value, exc.allowed, point=_fmt_point(point),
                     others=len(failures) - 1)


# ----------------------------------------------------------------------------- expansion
def parse_sweep(text: str, source: str | None = None) -> SweepSpec:
    """Validate a sweep file given as TOML text and expand it into tasks.

    Parameters
    ----------
    text : str
        The TOML document.
    source : str, optional
        Where it came from (for messages).

    Returns
    -------
    SweepSpec

    Raises
    ------
    SweepError, ConfigError
        Naming the key (``sweep.grid.rcrit``, ``base.n``, ...), the value and, for a value
        that fails at one grid point, the point.
    """
    import tomllib

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError("toml", f"{source or 'sweep file'}: {exc}",
                         "a valid TOML document") from None
    try:
        f = _SweepFile.model_validate(data)
    except ConfigError as exc:
        raise SweepError(exc.name, exc.value, exc.allowed) from None
    cls = config_class(f.command)
    table, base = f.sweep, copy.deepcopy(f.base)
    for key in base:
        if key in FORBIDDEN_TABLES:
            raise SweepError(f"base.{key}", base[key], FORBIDDEN_TABLES[key])
    dims: list[Dimension] = []
    seen: dict[str, str] = {}
    zips = table.zip if isinstance(table.zip, list) else [table.zip] if table.zip else []
    groups = [("sweep.grid", table.grid)] + [
        ("sweep.zip" if len(zips) == 1 else f"sweep.zip[{i}]", z) for i, z in enumerate(zips)]
    for where, group in groups:
        if where != "sweep.grid" and not group:
            raise SweepError(where, group, "a table of lists varied together")
        for key, values in group.items():
            _check_key(cls, key, where)
            if key in seen:
                raise SweepError(f"{where}.{key}", key, f"a key set once (also in {seen[key]})")
            seen[key] = where
            if not values:
                raise SweepError(f"{where}.{key}", values, "a non-empty list of values")
            if not all(_scalar(v) for v in values):
                raise SweepError(f"{where}.{key}", values, "a list of numbers, strings or "
                                 "booleans")
            index = where == "sweep.grid" or key == next(iter(group))  # a dimension's values
            if index and len({_label(v) for v in values}) != len(values):
                raise SweepError(f"{where}.{key}", values, "distinct values (they label a "
                                 "dimension; 1 and 1.0 are one value)")
            if _has(base, key) or (key in DERIVED and _has(base, DERIVED[key][0])):
                name = key if _has(base, key) else DERIVED[key][0]
                raise SweepError(f"base.{name}", _get(base, name), f"left out of [base]: "
                                 f"{where} sets {key}")
        if where == "sweep.grid":
            dims += [Dimension(k, {k: list(v)}) for k, v in group.items()]
            continue
        lengths = {k: len(v) for k, v in group.items()}
        if len(set(lengths.values())) != 1:
            raise SweepError(where, lengths, "lists of equal length (they vary together)")
        dims.append(Dimension(next(iter(group)), {k: list(v) for k, v in group.items()}))
    for key in ("phi", "density"):
        other = "density" if key == "phi" else "phi"
        if key in seen and (other in seen or _has(base, other)):
            raise SweepError(f"{seen[key]}.{key}", key, f"one of phi and density: {other} is "
                             f"set too ({'[base]' if _has(base, other) else seen[other]})")
    n_seeds = 1 if table.seeds is None else (
        table.seeds if isinstance(table.seeds, int) else len(table.seeds))
    points = math.prod(d.size for d in dims) * n_seeds
    if points > MAX_POINTS:
        sizes = " x ".join([str(d.size) for d in dims] + [f"{n_seeds} seeds"])
        raise SweepError("sweep", f"{points:,} grid points ({sizes})", f"at most "
                         f"{MAX_POINTS:,} grid points (split the sweep into several)")
    seeds = _seed_list(table, base)
    if not dims and table.seeds is None:
        raise SweepError("sweep", "an empty grid", "at least one key in grid or zip, or "
                         "seeds")
    dims.append(Dimension("seed", {"seed": seeds}))

    tasks: dict = {}
    members: dict[str, list] = {}
    point_hash = []
    failures: list[tuple[str, ConfigError]] = []
    for idx in itertools.product(*(range(d.size) for d in dims)):
        point = {k: vals[i] for d, i in zip(dims, idx, strict=True)
                 for k, vals in d.coords.items()}
        try:
            run = cls.from_dict(_point_config(base, point))
        except ConfigError as exc:
            failures.append((point, exc))
            continue
        h = run.config_hash()
        point_hash.append(h)
        if h not in tasks:
            tasks[h] = run
            members[h] = []
        members[h].append(point)
    if failures:
        _raise_failures(failures, len(point_hash) + len(failures), seen)
    out = {h: Task(h, run.normalized(), int(run.seed), tuple(members[h]))
           for h, run in tasks.items()}
    blob = json.dumps({"command": f.command, "dims": [[d.name, d.coords] for d in dims],
                       "points": point_hash}, sort_keys=True, separators=(",", ":"))
    return SweepSpec(command=f.command, text=text, dims=tuple(dims),
                     point_hash=tuple(point_hash), tasks=out,
                     hash=hashlib.sha256(blob.encode()).hexdigest())


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """Read, validate and expand a sweep file (see :func:`parse_sweep`).

    Raises
    ------
    SweepError
        As :func:`parse_sweep`; ``sweep`` (no such file, not UTF-8 TOML); the message
        names the file.
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise SweepError("sweep file", p, "an existing TOML sweep file")
    try:
        read_toml(p)  # UTF-8 and TOML errors named with the file
        with open(p, encoding="utf-8") as fh:
            text = fh.read()
    except ConfigError as exc:
        raise SweepError("sweep file", exc.value, exc.allowed) from None
    except OSError as exc:
        raise SweepError("sweep file", p, f"a readable file ({exc.strerror})") from None
    try:
        return parse_sweep(text, source=p)
    except ParameterError as exc:
        exc.args = (f"{exc.args[0]} [in {p}]",)
        raise
