"""Checkpoints: a simulation state written atomically, with a SHA-256 checksum.

A checkpoint is an uncompressed ``.npz`` archive (readable with ``numpy.load``) holding

``a.<key>``   one ``.npy`` member per array or numpy scalar of ``SimState.as_arrays()``
              (float64 kept as float64, so a round trip is bitwise),
``s.<key>``   one member per string entry (the JSON of counters, params, rng state), as
              UTF-8 bytes in a uint8 array,
``meta``      UTF-8 JSON: format version, package version, config hash, the kind of the
              payload (``SimState`` or a plain mapping) and the type of each entry,
``sha256``    hex SHA-256 over ``meta`` and every payload member (name, dtype, shape, raw
              bytes, in sorted name order).

:func:`write_checkpoint` writes the archive to a temporary file in the target directory,
``fsync``-s it and renames it onto the target (:mod:`wetgas.io.atomic`), so a crash leaves
either the previous checkpoint or the new one, never a partial file.
:func:`read_checkpoint` recomputes the checksum and refuses a file that is truncated, has a
flipped byte anywhere in its payload or metadata (the zip CRC-32 of each member catches
damage to the archive structure as well), or was written for another configuration.
"""

from __future__ import annotations

import hashlib
import io
import json
import os

import numpy as np

import wetgas
from wetgas.errors import ParameterError, WetgasError
from wetgas.io.atomic import atomic_write

__all__ = [
    "CheckpointError",
    "CheckpointCorruptError",
    "CheckpointMismatchError",
    "FORMAT_VERSION",
    "write_checkpoint",
    "read_checkpoint",
    "checkpoint_info",
]

#: Version of the checkpoint layout written by this module.
FORMAT_VERSION = 1
_MAGIC = "wetgas-checkpoint"


class CheckpointError(WetgasError, ValueError):
    """A checkpoint cannot be used.

    Attributes
    ----------
    path : str
        The file.
    """

    def __init__(self, path, message: str):
        self.path = os.fspath(path)
        super().__init__(f"checkpoint {self.path}: {message}")


class CheckpointCorruptError(CheckpointError):
    """The file is truncated, damaged, or not a wetgas checkpoint at all."""


class CheckpointMismatchError(CheckpointError):
    """The checkpoint is intact but was written for a different configuration.

    Attributes
    ----------
    name : str
        ``"config_hash"``.
    value : str or None
        The hash stored in the file.
    expected : str
        The hash asked for.
    """

    def __init__(self, path, value, expected):
        self.name, self.value, self.expected = "config_hash", value, expected
        super().__init__(path, f"config_hash = {value!r} but the run's configuration hashes "
                               f"to {expected!r}: the checkpoint belongs to another run")


def _entries(state) -> tuple[str, dict]:
    """(payload kind, dict of entries) of a SimState or a mapping of arrays/strings."""
    if hasattr(state, "as_arrays"):
        return type(state).__name__, dict(state.as_arrays())
    if isinstance(state, dict):
        return "mapping", dict(state)
    raise ParameterError("state", type(state).__name__,
                         "a SimState (with as_arrays()) or a dict of arrays")


def _encode(kind: str, entries: dict) -> tuple[dict, dict]:
    """Members (name -> ndarray) and the type table of the entries."""
    members, types = {}, {}
    for key, v in entries.items():
        if not isinstance(key, str) or not key or "/" in key:
            raise ParameterError("state key", key, "a non-empty string without '/'")
        if isinstance(v, str):
            members[f"s.{key}"] = np.frombuffer(v.encode("utf-8"), dtype=np.uint8)
            types[key] = "str"
        elif isinstance(v, dict):
            text = json.dumps(v, sort_keys=True)
            members[f"s.{key}"] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
            types[key] = "json"
        elif isinstance(v, np.ndarray):
            if v.dtype.hasobject:
                raise ParameterError(key, f"array of dtype {v.dtype}", "a non-object array")
            members[f"a.{key}"] = np.ascontiguousarray(v)
            types[key] = "ndarray"
        elif isinstance(v, np.generic):
            members[f"a.{key}"] = np.asarray(v)
            types[key] = "npscalar"
        elif isinstance(v, int) and not isinstance(v, bool) and not (
                -(2**63) <= v < 2**63):
            members[f"s.{key}"] = np.frombuffer(str(v).encode("ascii"), dtype=np.uint8)
            types[key] = "bigint"
        elif isinstance(v, bool | int | float):
            members[f"a.{key}"] = np.asarray(v)
            types[key] = type(v).__name__
        else:
            raise ParameterError(key, type(v).__name__,
                                 "an array, numpy scalar, int, float, bool, str or dict")
    return members, types


def _digest(meta_bytes: bytes, members: dict) -> str:
    h = hashlib.sha256()
    h.update(b"meta\0")
    h.update(meta_bytes)
    for name in sorted(members):
        a = members[name]
        h.update(f"\0{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _savez(fh, members: dict) -> None:
    """Write the archive (a seam the tests replace with a failing writer)."""
    np.savez(fh, **members)


def write_checkpoint(path, state, *, config_hash: str | None = None, config=None) -> str:
    """Write ``state`` to ``path`` atomically, with a SHA-256 checksum.

    Parameters
    ----------
    path : path-like
        Destination (conventionally ``*.ckpt.npz``); its directory must exist.  An existing
        file is replaced only once the new one is complete.
    state : SimState or dict
        A :class:`~wetgas.sim.state.SimState` (stored via ``as_arrays()``) or a mapping of
        arrays, numpy scalars, Python scalars, strings and JSON-able dicts.
    config_hash : str, optional
        Hash of the run's configuration, checked by :func:`read_checkpoint`.
    config : RunConfig, optional
        Alternative to ``config_hash``: its :meth:`~wetgas.runs.config.GasConfig.config_hash`
        is stored.

    Returns
    -------
    str
        The hex SHA-256 checksum written.

    Raises
    ------
    ParameterError
        Unsupported entries in ``state``, or both ``config`` and ``config_hash`` given.
    """
    if config is not None:
        if config_hash is not None:
            raise ParameterError("config_hash", config_hash, "not together with config")
        config_hash = config.config_hash()
    if config_hash is not None and not isinstance(config_hash, str):
        raise ParameterError("config_hash", config_hash, "a string")
    kind, entries = _entries(state)
    members, types = _encode(kind, entries)
    meta = {"magic": _MAGIC, "format_version": FORMAT_VERSION,
            "wetgas_version": wetgas.__version__, "config_hash": config_hash,
            "payload": kind, "types": types}
    meta_bytes = json.dumps(meta, sort_keys=True).encode("utf-8")
    digest = _digest(meta_bytes, members)
    out = dict(members)
    out["meta"] = np.frombuffer(meta_bytes, dtype=np.uint8)
    out["sha256"] = np.frombuffer(digest.encode("ascii"), dtype=np.uint8)
    with atomic_write(path) as fh:
        _savez(fh, out)
    return digest


def _load_verified(path) -> tuple[dict, dict, str]:
    """(meta, members, checksum) of a verified checkpoint; else CheckpointCorruptError."""
    path = os.fspath(path)
    with open(path, "rb") as fh:  # FileNotFoundError propagates as such
        raw = fh.read()
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            members = {name: z[name] for name in z.files}
    except Exception as exc:  # any failure to parse the archive means a damaged file
        # (zipfile raises BadZipFile, NotImplementedError, RuntimeError, EOFError, ...)
        raise CheckpointCorruptError(path, f"unreadable ({type(exc).__name__}: {exc})") \
            from None
    if "meta" not in members or "sha256" not in members:
        raise CheckpointCorruptError(path, "no meta/sha256 members: not a wetgas checkpoint")
    meta_bytes = members.pop("meta").tobytes()
    stored = members.pop("sha256").tobytes()
    try:
        meta = json.loads(meta_bytes.decode("utf-8"))
        stored = stored.decode("ascii")
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointCorruptError(path, f"damaged metadata ({exc})") from None
    actual = _digest(meta_bytes, members)
    if actual != stored:
        raise CheckpointCorruptError(path, f"SHA-256 mismatch (stored {stored[:16]}..., "
                                           f"computed {actual[:16]}...): the file is damaged")
    if not isinstance(meta, dict) or meta.get("magic") != _MAGIC:
        raise CheckpointCorruptError(path, "not a wetgas checkpoint")
    if meta.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(path, f"format version {meta.get('format_version')!r} is not "
                                    f"supported (this wetgas reads {FORMAT_VERSION})")
    return meta, members, actual


def _decode(path, meta: dict, members: dict) -> dict:
    out = {}
    for key, t in meta["types"].items():
        if t in ("str", "json", "bigint"):
            m = members.get(f"s.{key}")
        else:
            m = members.get(f"a.{key}")
        if m is None:
            raise CheckpointCorruptError(path, f"member for {key!r} missing")
        if t == "str":
            out[key] = m.tobytes().decode("utf-8")
        elif t == "json":
            out[key] = json.loads(m.tobytes().decode("utf-8"))
        elif t == "bigint":
            out[key] = int(m.tobytes().decode("ascii"))
        elif t == "ndarray":
            out[key] = m
        elif t == "npscalar":
            out[key] = m[()]
        else:
            out[key] = {"bool": bool, "int": int, "float": float}[t](m.item())
    return out


def checkpoint_info(path) -> dict:
    """Metadata of a verified checkpoint: format and package versions, config hash, payload.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    dict
        ``format_version``, ``wetgas_version``, ``config_hash``, ``payload``, ``sha256``.

    Raises
    ------
    CheckpointCorruptError
    FileNotFoundError
    """
    meta, _, digest = _load_verified(path)
    info = {k: meta.get(k) for k in ("format_version", "wetgas_version", "config_hash",
                                     "payload")}
    info["sha256"] = digest
    return info


def read_checkpoint(path, expect_config_hash: str | None = None, *, as_arrays: bool = False):
    """Read and verify a checkpoint.

    Parameters
    ----------
    path : path-like
    expect_config_hash : str, optional
        Refuse the checkpoint unless it was written with this config hash.
    as_arrays : bool
        Return the stored dict of arrays instead of a ``SimState``.

    Returns
    -------
    SimState or dict
        A ``SimState`` when one was written (and ``as_arrays`` is false), else the dict of
        entries exactly as written (arrays bitwise equal, scalar types restored).

    Raises
    ------
    CheckpointCorruptError
        Truncated, damaged (checksum mismatch), or not a checkpoint.
    CheckpointMismatchError
        Written for another configuration than ``expect_config_hash``.
    FileNotFoundError
        No such file.
    """
    meta, members, _ = _load_verified(path)
    if expect_config_hash is not None and meta.get("config_hash") != expect_config_hash:
        raise CheckpointMismatchError(path, meta.get("config_hash"), expect_config_hash)
    entries = _decode(path, meta, members)
    if as_arrays or meta.get("payload") != "SimState":
        return entries
    from wetgas.sim.state import SimState

    return SimState.from_arrays(entries)
