"""H5MD 1.1 trajectories of the wet granular gas: writer, reader, MDAnalysis bridge.

File layout (``F`` frames, ``N`` particles, ``D`` dimensions, ``K`` the largest number of
bridges in any frame written so far)::

    /h5md                        +-- version = [1, 1]
        /author                  +-- name
        /creator                 +-- name = "wetgas", version = <package version>
    /particles/all
        /box                     +-- dimension = D, boundary = ["periodic"] * D
            /edges   step, time (hard links to position's), value Float[F][D]
        /position    step Integer[F], time Float[F], value Float[F][N][D]
        /velocity    step, time (hard links), value Float[F][N][D]
    /connectivity/all_bonds      +-- particles_group -> /particles/all
                     step, time (hard links)
                     value Integer[F][K][2]  (bridged pairs i < j, rows past the frame's
                                              count filled with -1, the dataset fill value)
                     bond_step Integer[F][K] (wetgas extension: staircase step of each
                                              bridge, -1 fill)
    /observables/<name>          step, time (hard links), value Float[F]   (optional)
    /parameters                  the run configuration as attributes (the ``output`` table
                                 as a subgroup), plus config_toml, config_hash, seed,
                                 wetgas_version, units

``step`` is the collision count at the frame (the engine's natural clock), ``time`` the
simulation time; every data element of a frame shares one step and one time dataset
(hard links), as H5MD allows.  All time-dependent datasets are chunked and have an
unlimited first axis, so frames are appended; the bridge table also has an unlimited second
axis, so the pad width grows when a frame has more bridges than any before.

Why padded and not variable-length: H5MD 1.1 stores lists of tuples as fixed-width integer
datasets and gives unused entries the dataset's fill value; a padded ``[F][K][2]`` array
keeps the file readable by any HDF5 tool and by h5py slicing, while variable-length types
are awkward outside HDF5's C API.  MDAnalysis' H5MD reader ignores ``/connectivity`` and
``/parameters`` altogether, so neither choice can break it.

Units: sigma = 1, m = 1, k_B = 1 (wetgas reduced units).  No ``unit`` attributes are
written (H5MD: absent unit means dimensionless); open with MDAnalysis through
:func:`mdanalysis_universe`, which passes ``convert_units=False``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import h5py
import numpy as np

import wetgas
from wetgas.errors import ParameterError, WetgasError

__all__ = [
    "H5MDWriter",
    "H5MDTrajectory",
    "H5MDFormatError",
    "read_h5md",
    "read_h5md_frame",
    "mdanalysis_universe",
    "PARTICLES_GROUP",
]

#: Name of the particle group under ``/particles``.
PARTICLES_GROUP = "all"
_BONDS = "all_bonds"
_UNITS = "sigma = 1 (diameter), m = 1 (mass), k_B = 1; T from <m v^2/2> = D T/2"
_CHUNK_BYTES = 1 << 20


class H5MDFormatError(WetgasError, ValueError):
    """A file is not a wetgas H5MD trajectory, or does not match what is being written."""


def _get(state, key: str, default=None):
    """Field ``key`` of a SimState-like object or a mapping (``None`` if absent)."""
    if state is None:
        return default
    if isinstance(state, dict):
        return state.get(key, default)
    return getattr(state, key, default)


def _py(v):
    """numpy scalar / array / bytes -> plain Python value (for attribute read-back)."""
    if isinstance(v, bytes):
        return v.decode("utf-8")
    if isinstance(v, np.ndarray):
        return [_py(x) for x in v.tolist()] if v.dtype.kind in "SOU" else v.tolist()
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def _write_attrs(group: h5py.Group, d: dict) -> None:
    for key, value in d.items():
        if value is None:
            continue
        if isinstance(value, dict):
            _write_attrs(group.require_group(key), value)
        elif isinstance(value, list | tuple) and all(isinstance(x, str) for x in value):
            group.attrs[key] = np.array(value, dtype=h5py.string_dtype())
        else:
            group.attrs[key] = value


def _read_attrs(group: h5py.Group) -> dict:
    out = {k: _py(v) for k, v in group.attrs.items()}
    for k, sub in group.items():
        if isinstance(sub, h5py.Group):
            out[k] = _read_attrs(sub)
    return out


def _config_parts(config) -> tuple[dict, str | None, str | None]:
    """(normalised dict, TOML text, hash) of a RunConfig, or of nothing."""
    if config is None:
        return {}, None, None
    return config.normalized(include_output=True), config.to_toml(), config.config_hash()


class H5MDWriter:
    """Append frames of a wet-gas run to an H5MD 1.1 file.

    Parameters
    ----------
    path : path-like
        The ``.h5md`` file.
    n : int
        Number of particles N >= 1.
    dim : int
        Spatial dimension D (2 or 3).
    box : array_like, shape (D,)
        Edges of the periodic box, in sigma, all > 0.
    config : RunConfig, optional
        Stored in ``/parameters`` (with its TOML text, hash and seed).
    parameters : dict, optional
        Further entries for ``/parameters`` (scalars, strings, lists of strings, nested
        dicts); they override same-named config entries.
    author : str
        ``/h5md/author`` name.
    mode : {'w', 'x', 'a'}
        ``'w'`` create or overwrite, ``'x'`` create but fail if it exists, ``'a'`` continue
        an existing file (N, D, box and, if given, the config hash must match) or create
        it if there is none.
    resume_step : int, optional
        With ``mode='a'``: drop frames whose step exceeds ``resume_step`` (frames written
        after the checkpoint a run is restarted from), so the continued file has no
        duplicates.
    compression : {None, 'gzip', 'lzf'}
        HDF5 filter for the particle data (default none).

    Examples
    --------
    >>> with H5MDWriter(path, n=N, dim=3, box=box, config=cfg) as w:   # doctest: +SKIP
    ...     w.append(state, step=collisions)
    """

    def __init__(self, path, *, n: int, dim: int, box, config=None,
                 parameters: dict | None = None, author: str = "wetgas user",
                 mode: str = "w", resume_step: int | None = None,
                 compression: str | None = None):
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ParameterError("n", n, "an integer >= 1")
        if dim not in (2, 3):
            raise ParameterError("dim", dim, "2 or 3")
        box = np.asarray(box, dtype=np.float64)
        if box.shape != (dim,) or not np.all(np.isfinite(box)) or np.any(box <= 0):
            raise ParameterError("box", box, f"{dim} finite edges > 0")
        if mode not in ("w", "x", "a"):
            raise ParameterError("mode", mode, "'w', 'x' or 'a'")
        if compression not in (None, "gzip", "lzf"):
            raise ParameterError("compression", compression, "None, 'gzip' or 'lzf'")
        if resume_step is not None and mode != "a":
            raise ParameterError("resume_step", resume_step, "only with mode = 'a'")
        self.path = os.fspath(path)
        self.n, self.dim, self.box = int(n), int(dim), box
        self._compression = compression
        cfg, toml_text, chash = _config_parts(config)
        if mode == "a" and os.path.exists(self.path):
            try:
                self._file = h5py.File(self.path, "a")
            except OSError as exc:  # truncated or otherwise damaged: HDF5 cannot open it
                raise H5MDFormatError(f"{self.path} cannot be opened as HDF5, it is damaged "
                                      f"(truncated?): {exc}") from None
            try:
                self._open_existing(chash, resume_step)
            except BaseException:
                self._file.close()
                raise
        else:
            self._file = h5py.File(self.path, "w" if mode == "a" else mode,
                                   libver=("v108", "latest"))
            try:
                self._create(cfg, toml_text, chash, parameters, author)
            except BaseException:
                self._file.close()
                raise

    # ------------------------------------------------------------------ layout
    def _create(self, cfg, toml_text, chash, parameters, author):
        f, N, D = self._file, self.n, self.dim
        h5 = f.create_group("h5md")
        h5.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h5.create_group("author").attrs["name"] = author
        creator = h5.create_group("creator")
        creator.attrs["name"] = "wetgas"
        creator.attrs["version"] = wetgas.__version__

        part = f.create_group(f"particles/{PARTICLES_GROUP}")
        rows = max(1, min(N, _CHUNK_BYTES // (8 * D)))
        pos = part.create_group("position")
        step = pos.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64,
                                  chunks=(1024,))
        time = pos.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64,
                                  chunks=(1024,))
        for name in ("position", "velocity"):
            g = part.require_group(name)
            if name != "position":
                g["step"], g["time"] = step, time
            g.create_dataset("value", shape=(0, N, D), maxshape=(None, N, D),
                             dtype=np.float64, chunks=(1, rows, D),
                             compression=self._compression)
        bx = part.create_group("box")
        bx.attrs["dimension"] = np.int32(D)
        bx.attrs["boundary"] = np.array([b"periodic"] * D, dtype="S8")
        edges = bx.create_group("edges")
        edges["step"], edges["time"] = step, time
        edges.create_dataset("value", shape=(0, D), maxshape=(None, D), dtype=np.float64,
                             chunks=(256, D))

        bonds = f.create_group(f"connectivity/{_BONDS}")
        bonds.attrs["particles_group"] = part.ref
        bonds["step"], bonds["time"] = step, time
        v = bonds.create_dataset("value", shape=(0, 0, 2), maxshape=(None, None, 2),
                                 dtype=np.int64, chunks=(1, 1024, 2), fillvalue=-1)
        v.attrs["particles_group"] = part.ref
        bonds.create_dataset("bond_step", shape=(0, 0), maxshape=(None, None),
                             dtype=np.int64, chunks=(1, 1024), fillvalue=-1)

        par = f.create_group("parameters")
        merged = dict(cfg)
        if parameters:
            merged.update(parameters)
        _write_attrs(par, merged)
        if toml_text is not None:
            par.attrs["config_toml"] = toml_text
            par.attrs["config_hash"] = chash
        par.attrs["wetgas_version"] = wetgas.__version__
        par.attrs["units"] = _UNITS
        par.attrs["dimension"] = np.int32(D)
        f.flush()

    def _open_existing(self, chash, resume_step):
        f = self._file
        try:
            part = f[f"particles/{PARTICLES_GROUP}"]
            shape = part["position/value"].shape
            box = part["box/edges/value"]
            stored_hash = f["parameters"].attrs.get("config_hash")
        except KeyError as exc:
            raise H5MDFormatError(f"{self.path} is not a wetgas H5MD trajectory ({exc})") \
                from None
        if shape[1:] != (self.n, self.dim):
            raise H5MDFormatError(f"{self.path} holds N, D = {shape[1:]}, not "
                                  f"{(self.n, self.dim)}")
        if box.shape[0] and not np.array_equal(box[-1], self.box):
            raise H5MDFormatError(f"{self.path} has box {box[-1]}, not {self.box}")
        if chash is not None and _py(stored_hash) != chash:
            raise H5MDFormatError(f"{self.path} was written for config hash "
                                  f"{_py(stored_hash)}, not {chash}")
        if resume_step is not None:
            steps = part["position/step"][:]
            keep = int(np.searchsorted(steps, resume_step, side="right"))
            short = [d.name for d in self._datasets() if d.shape[0] < keep]
            if short:  # a frame half written: growing these would invent data
                raise H5MDFormatError(f"{self.path} is damaged: {', '.join(short)} hold(s) "
                                      f"fewer than the {keep} frames up to step {resume_step}")
            self._resize(keep)
            f.flush()

    def _datasets(self):
        f = self._file
        part = f[f"particles/{PARTICLES_GROUP}"]
        ds = [part["position/step"], part["position/time"], part["position/value"],
              part["velocity/value"], part["box/edges/value"],
              f[f"connectivity/{_BONDS}/value"], f[f"connectivity/{_BONDS}/bond_step"]]
        if "observables" in f:
            ds += [g["value"] for g in f["observables"].values()]
        return ds

    def _resize(self, frames: int) -> None:
        for d in self._datasets():
            d.resize(frames, axis=0)

    def set_parameter(self, name: str, value) -> None:
        """Record one more attribute of the run in ``/parameters`` (e.g. how it was
        resumed); flushed at once."""
        _write_attrs(self._file["parameters"], {name: value})
        self._file.flush()

    # ------------------------------------------------------------------ appending
    @property
    def n_frames(self) -> int:
        """Frames in the file."""
        return self._file[f"particles/{PARTICLES_GROUP}/position/step"].shape[0]

    def append(self, state=None, *, step: int | None = None, pos=None, vel=None,
               time: float | None = None, bonds=None, bond_step=None,
               observables: dict[str, float] | None = None) -> int:
        """Write one frame.

        Parameters
        ----------
        state : SimState or mapping, optional
            Source of ``pos``, ``vel``, ``time``, ``bonds``, ``bond_step`` (and of ``step``,
            from ``counters['collisions']``); explicit keywords override it.
        step : int
            Collision count at this frame, larger than the previous frame's.
        pos, vel : array_like, shape (N, D)
            Positions (sigma) and velocities (sigma per time unit), finite.
        time : float
            Simulation time of the frame.
        bonds : array_like of int, shape (K, 2), optional
            Bridged pairs, ``0 <= i < j < N`` (default none).
        bond_step : array_like of int, shape (K,), optional
            Staircase step of each bridge (default -1: not tracked).
        observables : dict of str to float, optional
            Scalars stored under ``/observables/<name>``; the same names in every frame.

        Returns
        -------
        int
            Index of the frame written.
        """
        N, D = self.n, self.dim
        pos = _get(state, "pos") if pos is None else pos
        vel = _get(state, "vel") if vel is None else vel
        time = _get(state, "time") if time is None else time
        bonds = _get(state, "bonds") if bonds is None else bonds
        bond_step = _get(state, "bond_step") if bond_step is None else bond_step
        if step is None:
            counters = _get(state, "counters") or {}
            step = counters.get("collisions")
        if step is None or isinstance(step, bool) or int(step) != step:
            raise ParameterError("step", step, "an integer (collision count)")
        step = int(step)
        arrs = {}
        for name, a in (("pos", pos), ("vel", vel)):
            a = np.asarray(a, dtype=np.float64)
            if a.shape != (N, D) or not np.all(np.isfinite(a)):
                raise ParameterError(name, f"array of shape {a.shape}",
                                     f"a finite array of shape ({N}, {D})")
            arrs[name] = a
        if time is None or not np.isfinite(float(time)):
            raise ParameterError("time", time, "a finite number")
        b = np.zeros((0, 2), np.int64) if bonds is None else np.asarray(bonds)
        if b.size == 0:
            b = np.zeros((0, 2), np.int64)
        if b.ndim != 2 or b.shape[1] != 2 or b.dtype.kind not in "iu":
            raise ParameterError("bonds", f"array of shape {b.shape}, dtype {b.dtype}",
                                 "an integer array of shape (K, 2)")
        b = b.astype(np.int64)
        if len(b) and (b.min() < 0 or b.max() >= N or np.any(b[:, 0] >= b[:, 1])):
            raise ParameterError("bonds", "pairs out of range or not ordered",
                                 f"pairs 0 <= i < j < {N}")
        K = len(b)
        if bond_step is None:
            bs = np.full(K, -1, np.int64)
        else:
            bs = np.asarray(bond_step)
            if bs.shape != (K,) or bs.dtype.kind not in "iu":
                raise ParameterError("bond_step", f"array of shape {bs.shape}",
                                     f"an integer array of shape ({K},)")
            bs = bs.astype(np.int64)
        f = self._file
        F = self.n_frames
        part = f[f"particles/{PARTICLES_GROUP}"]
        steps = part["position/step"]
        if F and step <= steps[F - 1]:
            raise ParameterError("step", step, f"> {int(steps[F - 1])} (the previous frame)")
        obs = dict(observables or {})
        have = set(f["observables"]) if "observables" in f else set()
        if F and set(obs) != have:
            raise ParameterError("observables", sorted(obs),
                                 f"the names of the earlier frames: {sorted(have)}")
        self._resize(F + 1)
        steps[F] = step
        part["position/time"][F] = float(time)
        part["position/value"][F] = arrs["pos"]
        part["velocity/value"][F] = arrs["vel"]
        part["box/edges/value"][F] = self.box
        bv = f[f"connectivity/{_BONDS}/value"]
        bsd = f[f"connectivity/{_BONDS}/bond_step"]
        if K > bv.shape[1]:
            bv.resize(K, axis=1)
            bsd.resize(K, axis=1)
        if K:
            bv[F, :K] = b
            bsd[F, :K] = bs
        for name, value in obs.items():
            if not F:
                g = f.require_group(f"observables/{name}")
                g["step"], g["time"] = steps, part["position/time"]
                g.create_dataset("value", shape=(1,), maxshape=(None,), dtype=np.float64,
                                 chunks=(1024,))
            f[f"observables/{name}/value"][F] = float(value)
        f.flush()
        return F

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        if getattr(self, "_file", None) is not None and self._file.id.valid:
            self._file.close()

    def __enter__(self) -> H5MDWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class H5MDTrajectory:
    """A trajectory read back from an H5MD file (all arrays in wetgas reduced units).

    Attributes
    ----------
    step : ndarray of int64, shape (F,)
        Collision count of each frame.
    time : ndarray of float64, shape (F,)
    position, velocity : ndarray of float64, shape (F, N, D)
    box : ndarray of float64, shape (F, D)
    bonds : list of ndarray of int64, shape (K_f, 2)
        Bridged pairs of each frame (padding removed).
    bond_step : list of ndarray of int64, shape (K_f,)
    observables : dict of str to ndarray, shape (F,)
    parameters : dict
        ``/parameters`` as plain Python values.
    creator : dict
        ``/h5md/creator`` attributes.
    """

    step: np.ndarray
    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    box: np.ndarray
    bonds: list
    bond_step: list
    observables: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    creator: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return len(self.step)



def frame_count(path) -> int:
    """Frames in a wetgas H5MD file; 0 if there is no such file or it cannot be read."""
    try:
        with h5py.File(os.fspath(path), "r") as f:
            return int(f[f"particles/{PARTICLES_GROUP}/position/step"].shape[0])
    except (OSError, KeyError):
        return 0


def _open_checked(path) -> h5py.File:
    try:
        f = h5py.File(os.fspath(path), "r")
    except OSError as exc:
        raise H5MDFormatError(f"cannot open {os.fspath(path)} as HDF5: {exc}") from None
    if "h5md" not in f or f"particles/{PARTICLES_GROUP}/position" not in f:
        f.close()
        raise H5MDFormatError(f"{os.fspath(path)} is not a wetgas H5MD trajectory "
                              f"(no /h5md or /particles/{PARTICLES_GROUP}/position)")
    return f


def _bonds_of(f, sel):
    if f"connectivity/{_BONDS}" not in f:
        return None, None
    g = f[f"connectivity/{_BONDS}"]
    val = np.asarray(g["value"][sel])
    bst = np.asarray(g["bond_step"][sel]) if "bond_step" in g else None
    return val, bst


def _strip(val, bst):
    keep = val[:, 0] >= 0
    return val[keep].copy(), (bst[keep].copy() if bst is not None else None)


def read_h5md(path) -> H5MDTrajectory:
    """Read a whole wetgas H5MD trajectory.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    H5MDTrajectory

    Raises
    ------
    H5MDFormatError
        Not HDF5, or not laid out as :class:`H5MDWriter` writes.
    """
    with _open_checked(path) as f:
        part = f[f"particles/{PARTICLES_GROUP}"]
        step = part["position/step"][:]
        F = len(step)
        val, bst = _bonds_of(f, slice(None))
        bonds, bsteps = [], []
        for i in range(F):
            if val is None:
                bonds.append(np.zeros((0, 2), np.int64))
                bsteps.append(np.zeros(0, np.int64))
            else:
                b, s = _strip(val[i], bst[i] if bst is not None else None)
                bonds.append(b)
                bsteps.append(s if s is not None else np.full(len(b), -1, np.int64))
        obs = {}
        if "observables" in f:
            obs = {k: g["value"][:] for k, g in f["observables"].items()}
        return H5MDTrajectory(
            step=step, time=part["position/time"][:], position=part["position/value"][:],
            velocity=part["velocity/value"][:] if "velocity" in part else None,
            box=part["box/edges/value"][:], bonds=bonds, bond_step=bsteps, observables=obs,
            parameters=_read_attrs(f["parameters"]) if "parameters" in f else {},
            creator={k: _py(v) for k, v in f["h5md/creator"].attrs.items()})


def read_h5md_frame(path, index: int = -1) -> dict[str, Any]:
    """Read one frame as the arrays a simulation state needs (to start from a trajectory).

    Parameters
    ----------
    path : path-like
    index : int
        Frame index; negative counts from the end (default the last frame).

    Returns
    -------
    dict
        ``dim``, ``box`` (D,), ``pos`` (N, D), ``vel`` (N, D), ``time``, ``step``,
        ``bonds`` (K, 2), ``bond_step`` (K,), and ``parameters`` (dict).

    Raises
    ------
    H5MDFormatError
        Not a wetgas trajectory.
    ParameterError
        ``index`` out of range.
    """
    with _open_checked(path) as f:
        part = f[f"particles/{PARTICLES_GROUP}"]
        F = part["position/step"].shape[0]
        if isinstance(index, bool) or int(index) != index or not -F <= index < F:
            raise ParameterError("index", index, f"an integer frame index in [{-F}, {F})")
        i = int(index) % F
        val, bst = _bonds_of(f, i)
        if val is None:
            bonds, bsteps = np.zeros((0, 2), np.int64), np.zeros(0, np.int64)
        else:
            bonds, bsteps = _strip(val, bst)
        return {
            "dim": int(part["box"].attrs["dimension"]),
            "box": part["box/edges/value"][i],
            "pos": part["position/value"][i],
            "vel": part["velocity/value"][i],
            "time": float(part["position/time"][i]),
            "step": int(part["position/step"][i]),
            "bonds": bonds,
            "bond_step": bsteps,
            "parameters": _read_attrs(f["parameters"]) if "parameters" in f else {},
        }


def mdanalysis_universe(path):
    """Open a 3-D wetgas H5MD trajectory as an ``MDAnalysis.Universe``.

    MDAnalysis' H5MD reader needs a topology when the particle group is not named
    ``trajectory`` and refuses files without units unless ``convert_units=False``; this
    builds an empty topology of N atoms and loads the file with ``convert_units=False``
    (wetgas reduced units are kept as they are).

    Parameters
    ----------
    path : path-like
        A trajectory with D = 3 (MDAnalysis supports only 3-D boxes).

    Returns
    -------
    MDAnalysis.Universe

    Raises
    ------
    H5MDFormatError
        Not a wetgas trajectory, or D != 3.
    """
    with _open_checked(path) as f:
        part = f[f"particles/{PARTICLES_GROUP}"]
        n = part["position/value"].shape[1]
        dim = int(part["box"].attrs["dimension"])
    if dim != 3:
        raise H5MDFormatError(f"MDAnalysis reads only 3-D boxes; {os.fspath(path)} has D = "
                              f"{dim}")
    import MDAnalysis as mda

    u = mda.Universe.empty(n, trajectory=False)
    u.load_new(os.fspath(path), format="H5MD", convert_units=False)
    return u

