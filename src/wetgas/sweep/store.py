"""The results store of a sweep: one directory, one netCDF file per finished task.

Layout::

    STORE/
      store.json          format, the sweep's hash, command and expansion (dimensions and
                          the task hash of every grid point), the sweep file's text; written
                          first, atomically: its presence makes a directory a store
      sweep.toml          the sweep file as given (a copy, for people)
      tasks/HASH.nc       the result of one finished task, HASH its configuration hash
      failed/HASH.json    the error of a task whose last attempt failed (removed when it
                          succeeds)

A task file is netCDF-4 (xarray, h5netcdf engine), read back by :meth:`Store.read_result`
as a Dataset with every scalar summary key a 0-d variable (nested tables flattened with
"_": ``theory_paper_A``; JSON null as NaN) and every list a 1-d variable along
``exponent`` (``exponents``, ``errors``) or along ``KEY_index``; attributes ``command``,
``config_hash``, ``config_toml`` (the task's full configuration) and the provenance
(``wetgas_version``, ``git_commit``, ``numba_version``, ``host``, ``started``,
``task_wall_s``, ...).  On disk the scalars are packed into three variables,
``real`` / ``integer`` / ``text`` along ``real_key`` / ``integer_key`` / ``text_key``
(their names, space-separated, in the attributes ``real_keys``, ``integer_keys``,
``text_keys``; ``bool_keys`` lists the booleans among the integers):
netCDF costs ~2 ms per variable, and a summary has ~40 scalars.  Every file is written
to a temporary name in its directory and renamed (:func:`wetgas.io.atomic.atomic_path`),
so a store never holds half a file, and a retried task replaces its file, never
duplicates it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from wetgas.io.atomic import atomic_path, atomic_write
from wetgas.sweep.spec import SweepError, SweepSpec

__all__ = ["Store", "STORE_FORMAT", "summary_dataset", "pack", "unpack", "flatten",
           "LIST_DIMS"]

STORE_FORMAT = 1

#: Summary keys that repeat what a task file's attributes hold (the configuration, its
#: hash, the provenance): not stored as variables.
_IN_ATTRS = ("config", "config_hash", "provenance")

#: The dimension of the list-valued summary keys (others get ``KEY_index``).
LIST_DIMS = {"exponents": "exponent", "errors": "exponent"}


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested dicts to one level, keys joined by "_" (``theory.paper.A``: ``theory_paper_A``)."""
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, name + "_"))
        else:
            out[name] = v
    return out


def _attr(v):
    """A value netCDF can hold as an attribute (None -> "", bool -> int)."""
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return int(v)
    return v


def summary_dataset(result: dict, command: str, config_toml: str):
    """The xarray Dataset of one finished task (see the module docstring).

    Parameters
    ----------
    result : dict
        A 'done' result of :func:`wetgas.sweep.tasks.run_task`.
    command : str
    config_toml : str
        The task's configuration as TOML.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    summary = dict(result["summary"])
    for key in _IN_ATTRS:  # a summary's own copy of what the attributes hold
        summary.pop(key, None)
    data = {}
    for key, v in flatten(summary).items():
        if isinstance(v, list | tuple | np.ndarray):
            arr = np.asarray([np.nan if x is None else x for x in v])
            if arr.ndim != 1 or arr.dtype.kind not in "biuf":
                raise SweepError(f"summary.{key}", v, "a number, a string or a flat list "
                                 "of numbers")
            data[key] = (LIST_DIMS.get(key, f"{key}_index"), arr)
        elif v is None:
            data[key] = ((), np.nan)
        elif isinstance(v, bool | int | float | str | np.generic):
            data[key] = ((), v)
        else:
            raise SweepError(f"summary.{key}", type(v).__name__, "a number, a string or a "
                             "flat list of numbers")
    attrs = {"command": command, "config_hash": result["hash"], "config_toml": config_toml,
             **{k: _attr(v) for k, v in result["provenance"].items()}}
    return xr.Dataset(data, attrs=attrs)


_PACKED = {"real": "f", "integer": "i", "text": "U"}


def pack(ds):
    """The on-disk layout of a task Dataset: scalars packed by kind (module docstring)."""
    import xarray as xr

    groups = {name: {} for name in _PACKED}
    bools = []
    data = {}
    for k, da in ds.data_vars.items():
        if da.ndim:
            data[k] = da
            continue
        kind = da.dtype.kind
        if kind == "b":
            bools.append(k)
        group = "real" if kind == "f" else "integer" if kind in "biu" else "text"
        groups[group][k] = da.values.item()
    names = {}
    for name, values in groups.items():
        if values:
            dtype = {"real": np.float64, "integer": np.int64, "text": object}[name]
            data[name] = (f"{name}_key", np.array(list(values.values()), dtype=dtype))
            names[f"{name}_keys"] = " ".join(values)
    return xr.Dataset(data, attrs={**ds.attrs, **names, "bool_keys": " ".join(bools)})


def unpack(packed):
    """A task Dataset from its on-disk layout (:func:`pack` reversed)."""
    import xarray as xr

    bools = set(str(packed.attrs.get("bool_keys", "")).split())
    data = {}
    for name in _PACKED:
        if name in packed:
            keys = str(packed.attrs[f"{name}_keys"]).split()
            for k, v in zip(keys, packed[name].values, strict=True):
                data[k] = ((), bool(v) if k in bools else v)
    for k, da in packed.data_vars.items():
        if k not in _PACKED:
            data[k] = da
    skip = {"bool_keys"} | {f"{name}_keys" for name in _PACKED}
    return xr.Dataset(data, attrs={k: v for k, v in packed.attrs.items() if k not in skip})


class Store:
    """A sweep's results directory (see the module docstring).

    Parameters
    ----------
    path : path-like
        The store directory.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.meta_path = self.path / "store.json"
        self.tasks_dir = self.path / "tasks"
        self.failed_dir = self.path / "failed"

    # ------------------------------------------------------------------ opening
    @classmethod
    def open(cls, path) -> Store:
        """An existing store (for status and gather).

        Raises
        ------
        SweepError
            ``store``: no such directory, or not a sweep store.
        """
        st = cls(path)
        st.meta()
        return st

    def meta(self) -> dict:
        """The content of ``store.json``."""
        p = os.fspath(self.path)
        if not self.path.is_dir():
            raise SweepError("store", p, "an existing sweep store directory")
        try:
            meta = json.loads(self.meta_path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SweepError("store", p, "a directory written by 'wetgas sweep run' "
                             "(it has no store.json)") from None
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            raise SweepError("store", f"{self.meta_path}", f"a readable store.json ({exc})") \
                from None
        if not isinstance(meta, dict) or meta.get("format") != STORE_FORMAT:
            raise SweepError("store", p, f"a store of format {STORE_FORMAT}")
        return meta

    @classmethod
    def check(cls, path, spec: SweepSpec) -> bool:
        """Whether ``path`` can hold ``spec``'s store, touching nothing.

        Returns
        -------
        bool
            True if the store exists already, False if it is still to be created.

        Raises
        ------
        SweepError
            ``store``: a file, a non-empty directory that is not a store, or a store of
            another sweep.
        """
        st = cls(path)
        p = os.fspath(st.path)
        if st.path.exists() and not st.path.is_dir():
            raise SweepError("store", p, "a directory (this is a file)")
        if st.meta_path.exists():
            meta = st.meta()
            if meta.get("hash") != spec.hash:
                raise SweepError("store", p, f"the store of this sweep (it holds sweep "
                                 f"{str(meta.get('hash'))[:12]} of command "
                                 f"{meta.get('command')!r}, this is {spec.hash[:12]} of "
                                 f"{spec.command!r}): choose another store; nothing was "
                                 "changed")
            return True
        if st.path.is_dir() and any(st.path.iterdir()):
            raise SweepError("store", p, "a new or empty directory, or a sweep store (this "
                             "directory holds other files)")
        return False

    @classmethod
    def create_or_open(cls, path, spec: SweepSpec) -> Store:
        """The store of ``spec`` at ``path``: created if absent or empty, else checked.

        Raises
        ------
        SweepError
            As :meth:`check`, and ``store`` for a directory that cannot be created or
            written (the cause named).
        """
        st = cls(path)
        exists = cls.check(path, spec)
        try:
            if not exists:
                st.path.mkdir(parents=True, exist_ok=True)
                meta = {"format": STORE_FORMAT, **spec.layout(), "sweep_toml": spec.text}
                with atomic_write(st.meta_path) as fh:
                    fh.write((json.dumps(meta, indent=1) + "\n").encode("utf-8"))
                with atomic_write(st.path / "sweep.toml") as fh:
                    fh.write(spec.text.encode("utf-8"))
            st._mkdirs()
        except OSError as exc:
            raise SweepError("store", os.fspath(st.path), f"a directory that can be written "
                             f"({exc.strerror or exc})") from None
        return st

    def _mkdirs(self):
        self.tasks_dir.mkdir(exist_ok=True)
        self.failed_dir.mkdir(exist_ok=True)

    # ------------------------------------------------------------------ tasks
    def task_path(self, h: str) -> Path:
        return self.tasks_dir / f"{h}.nc"

    def failed_path(self, h: str) -> Path:
        return self.failed_dir / f"{h}.json"

    def done(self) -> set[str]:
        """Hashes of the finished tasks."""
        if not self.tasks_dir.is_dir():
            return set()
        return {p.name[:-3] for p in self.tasks_dir.iterdir()
                if p.name.endswith(".nc") and not p.name.startswith(".")}

    def failed(self) -> dict[str, dict]:
        """Error records of the tasks whose last attempt failed, by hash."""
        out = {}
        if self.failed_dir.is_dir():
            for p in sorted(self.failed_dir.glob("*.json")):
                try:
                    out[p.name[:-5]] = json.loads(p.read_text(encoding="utf-8"))
                except (OSError, ValueError):
                    out[p.name[:-5]] = {"error": f"unreadable error record {p}"}
        return out

    def write_result(self, result: dict, command: str, config_toml: str) -> Path:
        """Store a finished task (atomic) and drop an earlier error record of it."""
        ds = pack(summary_dataset(result, command, config_toml))
        path = self.task_path(result["hash"])
        with atomic_path(path) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
        fp = self.failed_path(result["hash"])
        if fp.exists():
            fp.unlink()
        return path

    def write_failure(self, result: dict) -> Path:
        """Record a failed task's error (atomic): ``error``, ``traceback``, provenance."""
        record = {k: result.get(k) for k in ("hash", "error", "traceback", "provenance")}
        path = self.failed_path(result["hash"])
        with atomic_write(path) as fh:
            fh.write((json.dumps(record, indent=1, default=str) + "\n").encode("utf-8"))
        return path

    def read_result(self, h: str):
        """The Dataset of a finished task (loaded into memory, file closed)."""
        import xarray as xr

        with xr.open_dataset(self.task_path(h), engine="h5netcdf") as ds:
            return unpack(ds.load())

