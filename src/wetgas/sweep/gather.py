"""Gather a store into one xarray Dataset: the grid as dimensions, every summary key a
variable.

Dimensions are the sweep's, in its order (grid keys, the zip group named after its first
key, ``seed`` last), with their values as coordinates (further zip keys are coordinates
along the zip dimension).  Variables, each over all of these dimensions:

* every scalar summary key (nested tables flattened with "_": ``theory_paper_A``), and
  every list key along one more dimension (``exponent`` for ``exponents`` and
  ``errors``, ``KEY_index`` otherwise), padded with NaN where lengths differ;
* the run configuration's scalar keys that are neither coordinates nor summary keys
  (``dim``, ``rcrit``, ``lyapunov_k``, ...; ``config_KEY`` where a summary key has the
  name, e.g. simulate's ``config_temperature``, T0, beside its final ``temperature``),
  and ``eloss_over_t`` (E_loss / T0) where the sweep does not set it;
* ``task_status`` ('done', 'failed', 'pending'), ``task_hash``, and the per-task
  provenance that varies between tasks (``task_wall_s``, ``host``, ...).

A point without a finished task holds NaN (numbers) or "" (strings).  String values
that are the same for every finished task become attributes instead, as does the
provenance that does not vary (``wetgas_version``, ``git_commit``, ...); the attributes
also hold the sweep (``sweep_toml``, ``sweep_hash``, ``command``) and ``gathered``.
"""

from __future__ import annotations

import os
import tomllib
from datetime import UTC, datetime

import numpy as np

from wetgas.io.atomic import atomic_path
from wetgas.sweep.spec import SweepError
from wetgas.sweep.store import Store, flatten

__all__ = ["open_store", "gather"]

_NOT_VARIABLES = {"command", "config_hash", "config_toml"}


def _numeric(values) -> bool:
    return all(isinstance(v, bool | int | float | np.number | np.bool_) for v in values)


def _column(values: list, shape: tuple):
    """An array of ``shape`` from per-point values (None = missing) and whether it is
    constant over the points that have one."""
    present = [v for v in values if v is not None]
    if _numeric(present):
        ints = present and all(isinstance(v, int | np.integer) and not isinstance(
            v, bool | np.bool_) for v in present) and len(present) == len(values)
        arr = np.array([np.nan if v is None else v for v in values],
                       dtype=np.int64 if ints else np.float64)
    else:
        arr = np.array(["" if v is None else str(v) for v in values], dtype=object)
    return arr.reshape(shape), len({repr(v) for v in present}) <= 1


def open_store(path):
    """The gathered Dataset of a store (what :func:`gather` writes).

    Parameters
    ----------
    path : path-like
        A store written by :func:`~wetgas.sweep.run_sweep`.

    Returns
    -------
    xarray.Dataset
        Loaded into memory (see the module docstring).

    Raises
    ------
    SweepError
        ``store``: not a store, a task file that cannot be read (named), or a store
        without any finished task.
    """
    import xarray as xr

    st = Store.open(path)
    meta = st.meta()
    dims = meta["dims"]
    names = [d["name"] for d in dims]
    shape = tuple(len(next(iter(d["coords"].values()))) for d in dims)
    hashes = meta["point_hash"]
    done, broken = st.scan()
    for h in dict.fromkeys(hashes):
        if h in broken:
            raise SweepError("store", os.fspath(st.task_path(h)), f"a readable netCDF task "
                             f"file ({broken[h]}); 'wetgas sweep run' runs its task again")
    if not done & set(hashes):
        raise SweepError("store", os.fspath(st.path), "a store with at least one finished "
                         "task (it has none: run 'wetgas sweep run' first; 'wetgas sweep "
                         "status' shows the failed ones)")
    failed = st.failed()
    per_task = {}
    for h in dict.fromkeys(hashes):
        if h in done:
            try:
                per_task[h] = st.read_result(h)
            except (OSError, ValueError) as exc:
                raise SweepError("store", os.fspath(st.task_path(h)),
                                 f"a readable netCDF task file ({exc})") from None
    coords = {}
    for d in dims:
        for k, vals in d["coords"].items():
            coords[k] = (d["name"], np.array(vals))
    swept = set(coords)

    scalars: dict[str, dict] = {}
    lists: dict[str, tuple] = {}
    config_vals: dict[str, dict] = {}
    prov: dict[str, dict] = {}
    for h, ds in per_task.items():
        for k, da in ds.data_vars.items():
            if da.ndim == 0:
                v = da.values.item()
                scalars.setdefault(k, {})[h] = v
            else:
                lists.setdefault(k, (da.dims[0], {}))[1][h] = np.asarray(da.values, float)
        for k, v in ds.attrs.items():
            if k not in _NOT_VARIABLES:
                prov.setdefault(k, {})[h] = v
        cfg = flatten(tomllib.loads(ds.attrs["config_toml"]))
        for k, v in cfg.items():
            if not isinstance(v, list):
                config_vals.setdefault(k, {})[h] = v

    data, attrs = {}, {}

    def point_values(by_hash):
        return [by_hash.get(h) for h in hashes]

    for k, by_hash in scalars.items():
        if k in swept:  # a summary's copy of a grid key (lyapunov's density)
            continue
        arr, const = _column(point_values(by_hash), shape)
        if arr.dtype == object and const:
            attrs[k] = next(iter(by_hash.values()))
        else:
            data[k] = (names, arr)
    for k, (dim, by_hash) in lists.items():
        width = max(len(a) for a in by_hash.values())
        arr = np.full((*shape, width), np.nan)
        flat = arr.reshape(-1, width)
        for i, h in enumerate(hashes):
            if h in by_hash:
                flat[i, :len(by_hash[h])] = by_hash[h]
        data[k] = ([*names, dim], arr)
    for k, by_hash in config_vals.items():
        if k in swept or k == "seed":
            continue
        name = f"config_{k}" if k in data or k in attrs else k
        arr, const = _column(point_values(by_hash), shape)
        if arr.dtype == object and const:
            attrs[name] = next(iter(by_hash.values()))
        else:
            data[name] = (names, arr)
    if "eloss_over_t" not in swept and "eloss_over_t" not in data:
        e = config_vals.get("eloss", {})
        t = config_vals.get("temperature", {})
        ratio = {h: e[h] / t[h] for h in e if h in t}
        if ratio:
            data["eloss_over_t"] = (names, _column(point_values(ratio), shape)[0])
    for k, by_hash in prov.items():
        arr, const = _column(point_values(by_hash), shape)
        if const and len(by_hash) == len(per_task):
            attrs[k] = next(iter(by_hash.values()))
        else:
            data[k if k.startswith("task_") else f"task_{k}"] = (names, arr)
    status = ["done" if h in done else "failed" if h in failed else "pending" for h in hashes]
    data["task_status"] = (names, np.array(status, dtype=object).reshape(shape))
    data["task_hash"] = (names, np.array(hashes, dtype=object).reshape(shape))
    attrs.update(command=meta["command"], sweep_hash=meta["hash"],
                 sweep_toml=meta["sweep_toml"], store=os.fspath(st.path),
                 tasks=len(set(hashes)), tasks_done=len(per_task),
                 gathered=datetime.now(UTC).isoformat(timespec="seconds"))
    return xr.Dataset(data, coords=coords, attrs=attrs)


def gather(path, out) -> str:
    """Write a store's gathered Dataset (:func:`.open_store`) to netCDF, atomically.

    Parameters
    ----------
    path : path-like
        The store.
    out : path-like
        The ``.nc`` file to write (its directory is created).

    Returns
    -------
    str
        The file written.

    Raises
    ------
    SweepError
        ``store`` as :func:`.open_store`; ``out``: cannot be written (the cause named).
    """
    ds = open_store(path)
    target = os.fspath(out)
    if os.path.isdir(target):
        raise SweepError("out", target, "a file name (this is a directory)")
    try:
        os.makedirs(os.path.dirname(os.path.abspath(target)), exist_ok=True)
        with atomic_path(target) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
    except OSError as exc:
        raise SweepError("out", target, f"a file that can be written "
                         f"({exc.strerror or exc})") from None
    return target
