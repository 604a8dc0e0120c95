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
``task_wall_s``, ...).  On disk the numbers are packed into two variables, ``real`` and
``integer`` along ``real_key`` / ``integer_key``, and the strings, the key names and the
attributes other than ``command``, ``config_hash`` and ``config_toml`` into one JSON
attribute, ``packed`` (``bool_keys`` in it lists the booleans among the integers):
netCDF costs ~2 ms per variable and ~1 ms per attribute, and a summary has ~40
scalars.  Every file is written to a temporary name in its directory and renamed
(:func:`wetgas.io.atomic.atomic_path`), so a store never holds half a file, and a retried
task replaces its file, never duplicates it.
"""

from __future__ import annotations

import json
import os
import tempfile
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


#: Attributes kept as they are on disk (what ``ncdump -h`` should show); the others go
#: into the one JSON attribute ``packed``.
_PLAIN_ATTRS = ("command", "config_hash", "config_toml")


def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


def pack(ds):
    """The on-disk layout of a task Dataset (module docstring): numbers packed into two
    variables by kind, strings and the other attributes into one JSON attribute."""
    import xarray as xr

    real, integer, text, bools = {}, {}, {}, []
    data = {}
    for k, da in ds.data_vars.items():
        if da.ndim:
            data[k] = da
            continue
        kind, v = da.dtype.kind, da.values.item()
        if kind == "b":
            bools.append(k)
        (real if kind == "f" else integer if kind in "biu" else text)[k] = v
    if real:
        data["real"] = ("real_key", np.array(list(real.values()), dtype=np.float64))
    if integer:
        data["integer"] = ("integer_key", np.array(list(integer.values()), dtype=np.int64))
    meta = {"real_keys": list(real), "integer_keys": list(integer), "bool_keys": bools,
            "text": text,
            "attrs": {k: _plain(v) for k, v in ds.attrs.items() if k not in _PLAIN_ATTRS}}
    attrs = {k: ds.attrs[k] for k in _PLAIN_ATTRS if k in ds.attrs}
    return xr.Dataset(data, attrs={**attrs, "packed": json.dumps(meta)})


def _unpack_keys_in_attrs(packed):
    """The layout of 52ce99b (key names as space-separated attributes): stores written
    by it are read as they are."""
    import xarray as xr

    bools = set(str(packed.attrs.get("bool_keys", "")).split())
    data = {}
    for name in ("real", "integer", "text"):
        if name in packed:
            keys = str(packed.attrs[f"{name}_keys"]).split()
            for k, v in zip(keys, packed[name].values, strict=True):
                data[k] = ((), bool(v) if k in bools else v)
    for k, da in packed.data_vars.items():
        if k not in ("real", "integer", "text"):
            data[k] = da
    skip = {"bool_keys", "real_keys", "integer_keys", "text_keys"}
    return xr.Dataset(data, attrs={k: v for k, v in packed.attrs.items() if k not in skip})


def unpack(packed):
    """A task Dataset from its on-disk layout (:func:`pack` reversed).

    Files of the two earlier layouts of this store format (one variable per summary key,
    as in 5c2022f; key names in attributes, 52ce99b) are read too.
    """
    import xarray as xr

    if "packed" not in packed.attrs:
        return _unpack_keys_in_attrs(packed) if "bool_keys" in packed.attrs else packed
    meta = json.loads(packed.attrs["packed"])
    bools = set(meta["bool_keys"])
    data = {}
    for name in ("real", "integer"):
        if name in packed:
            for k, v in zip(meta[f"{name}_keys"], packed[name].values, strict=True):
                data[k] = ((), bool(v) if k in bools else v)
    for k, v in meta["text"].items():
        data[k] = ((), v)
    for k, da in packed.data_vars.items():
        if k not in ("real", "integer"):
            data[k] = da
    attrs = {k: v for k, v in packed.attrs.items() if k != "packed"}
    return xr.Dataset(data, attrs={**attrs, **meta["attrs"]})


def _probe_write(directory: Path) -> None:
    """Create and remove a file in ``directory``: OSError if it cannot be written (a
    read-only filesystem, no permission)."""
    fd, name = tempfile.mkstemp(prefix=".probe-", dir=directory)
    os.close(fd)
    os.unlink(name)


def _unreadable(path: Path) -> str | None:
    """Why a task file cannot be read (None if it can): HDF5 checks the file's length
    against its superblock, so a truncated file fails here, and its hash attribute must
    name it."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("config_hash") != path.name[:-3]:
                return "not the task file of this hash"
    except (OSError, ValueError, KeyError) as exc:
        return f"{type(exc).__name__}: {exc}"
    return None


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
            for d in (st.tasks_dir, st.failed_dir):  # an existing store may be read-only
                _probe_write(d)
        except OSError as exc:
            raise SweepError("store", os.fspath(st.path), f"a directory that can be written "
                             f"({exc.strerror or exc})") from None
        return st

    def _mkdirs(self):
        self.tasks_dir.mkdir(exist_ok=True)
        self.failed_dir.mkdir(exist_ok=True)

    def scan(self) -> tuple[set[str], dict[str, str]]:
        """The finished tasks: (hashes of the readable task files, {hash: why} of those
        that cannot be read -- truncated, damaged -- which count as not done)."""
        done, bad = set(), {}
        if self.tasks_dir.is_dir():
            for p in self.tasks_dir.iterdir():
                if p.name.endswith(".nc") and not p.name.startswith("."):
                    why = _unreadable(p)
                    if why is None:
                        done.add(p.name[:-3])
                    else:
                        bad[p.name[:-3]] = why
        return done, bad

    # ------------------------------------------------------------------ tasks
    def task_path(self, h: str) -> Path:
        return self.tasks_dir / f"{h}.nc"

    def failed_path(self, h: str) -> Path:
        return self.failed_dir / f"{h}.json"

    def done(self) -> set[str]:
        """Hashes of the finished tasks (whose task file can be read: :meth:`scan`)."""
        return self.scan()[0]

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

