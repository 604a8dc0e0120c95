"""Exports for visualisation: extended XYZ and GSD (bridges as bonds), both read by OVITO.

OVITO does not read H5MD; these two formats let it show the gas.

Extended XYZ (one block per frame)::

    N
    Lattice="Lx 0 0 0 Ly 0 0 0 Lz" Properties=<columns> Time=t Step=s pbc="T T T"
    A x y z vx vy vz 0.5 k
    ...

with ``<columns>`` = ``species:S:1:pos:R:3:velo:R:3:radius:R:1:bridges:I:1``.

Positions are in [0, L) with the cell's origin at 0; numbers are written with 17
significant digits, so a file read back gives the float64 values exactly.  ``bridges`` is the
number of liquid bridges of each particle (XYZ has no bonds; colour by it in OVITO).  In
2-D the z components are 0, the third cell vector is (0, 0, 1) and ``pbc="T T F"``.

GSD (HOOMD-blue's format, ``gsd`` package): one frame per state with particle type ``A``,
diameter 1, float32 positions shifted into the HOOMD box [-L/2, L/2), velocities,
``configuration.step`` = collision count, ``configuration.dimensions`` = D (2-D boxes have
Lz = 0), the bridges as bonds of type ``bridge``, and the time in ``log['wetgas/time']``.
GSD stores float32: use H5MD or checkpoints for exact data.
"""

from __future__ import annotations

import os

import numpy as np

from wetgas.errors import ParameterError, WetgasError
from wetgas.io.atomic import atomic_path, atomic_write

__all__ = [
    "write_extxyz",
    "write_gsd",
    "h5md_to_extxyz",
    "h5md_to_gsd",
    "bridge_counts",
]

_FMT = "%.17g"


def _frame(state, step=None) -> dict:
    """Normalise a SimState, a mapping, or a read_h5md_frame dict to the export fields."""
    def get(key, default=None):
        if isinstance(state, dict):
            return state.get(key, default)
        return getattr(state, key, default)

    pos = np.asarray(get("pos"), dtype=np.float64)
    vel = get("vel")
    if pos.ndim != 2 or pos.shape[1] not in (2, 3):
        raise ParameterError("pos", f"array of shape {pos.shape}", "shape (N, 2) or (N, 3)")
    N, D = pos.shape
    vel = np.zeros_like(pos) if vel is None else np.asarray(vel, dtype=np.float64)
    if vel.shape != pos.shape:
        raise ParameterError("vel", f"array of shape {vel.shape}", f"shape {pos.shape}")
    box = np.asarray(get("box"), dtype=np.float64).reshape(-1)
    if box.shape != (D,) or not np.all(np.isfinite(box)) or np.any(box <= 0):
        raise ParameterError("box", box, f"{D} finite edges > 0")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        raise ParameterError("pos/vel", "array with NaN/inf", "finite values")
    bonds = get("bonds")
    bonds = np.zeros((0, 2), np.int64) if bonds is None else np.asarray(bonds, np.int64)
    bonds = bonds.reshape(-1, 2)
    if len(bonds) and (bonds.min() < 0 or bonds.max() >= N):
        raise ParameterError("bonds", "index out of range", f"0 <= i < N = {N}")
    if step is None:
        step = get("step")
        if step is None:
            step = (get("counters") or {}).get("collisions", 0)
    time = float(get("time", 0.0) or 0.0)
    return {"pos": pos, "vel": vel, "box": box, "bonds": bonds, "step": int(step),
            "time": time, "N": N, "D": D}


def _frames(states, steps):
    if isinstance(states, dict) or hasattr(states, "pos"):
        states = [states]
    states = list(states)
    if steps is None:
        steps = [None] * len(states)
    steps = list(steps)
    if len(steps) != len(states):
        raise ParameterError("steps", len(steps), f"one step per frame ({len(states)})")
    return [_frame(s, k) for s, k in zip(states, steps, strict=True)]


def bridge_counts(bonds, n: int) -> np.ndarray:
    """Number of bridges of each particle.

    Parameters
    ----------
    bonds : array_like of int, shape (K, 2)
        Bridged pairs.
    n : int
        Number of particles N.

    Returns
    -------
    ndarray of int64, shape (N,)
    """
    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    return np.bincount(b.ravel(), minlength=n).astype(np.int64)


def _xyz_block(fr: dict, species: str) -> str:
    N, D = fr["N"], fr["D"]
    pos = np.zeros((N, 3))
    vel = np.zeros((N, 3))
    pos[:, :D], vel[:, :D] = fr["pos"], fr["vel"]
    L = np.ones(3)
    L[:D] = fr["box"]
    lattice = " ".join(_FMT % x for x in np.diag(L).ravel())
    pbc = "T T T" if D == 3 else "T T F"
    header = (f'Lattice="{lattice}" '
              "Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:bridges:I:1 "
              f'Time={_FMT % fr["time"]} Step={fr["step"]} pbc="{pbc}"')
    counts = bridge_counts(fr["bonds"], N)
    rows = [f"{species} " + " ".join(_FMT % x for x in pos[i]) + " "
            + " ".join(_FMT % x for x in vel[i]) + f" 0.5 {counts[i]}" for i in range(N)]
    return f"{N}\n{header}\n" + "\n".join(rows) + "\n"


def write_extxyz(path, states, *, steps=None, append: bool = False,
                 species: str = "A") -> int:
    """Write frames to an extended-XYZ file (OVITO, ASE).

    Parameters
    ----------
    path : path-like
    states : SimState, mapping, or a sequence of them
        Each with ``pos`` (N, D), ``vel``, ``box`` (D,), ``time``, optional ``bonds``
        (K, 2) and ``step`` (or ``counters['collisions']``).
    steps : sequence of int, optional
        Step (collision count) of each frame, overriding the states'.
    append : bool
        Append to an existing file (default: replace it atomically).
    species : str
        Species name written for every particle (no spaces).

    Returns
    -------
    int
        Frames written.
    """
    if not species or any(c.isspace() for c in species):
        raise ParameterError("species", species, "a non-empty name without whitespace")
    frames = _frames(states, steps)
    text = "".join(_xyz_block(fr, species) for fr in frames).encode("utf-8")
    if append:
        with open(path, "ab") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    else:
        with atomic_write(path) as fh:
            fh.write(text)
    return len(frames)


def _gsd():
    try:
        import gsd.hoomd
    except ImportError:  # pragma: no cover - depends on the environment
        raise WetgasError("GSD export needs the 'gsd' package: pip install gsd") from None
    return gsd.hoomd


def _gsd_frame(hoomd, fr: dict):
    N, D = fr["N"], fr["D"]
    f = hoomd.Frame()
    f.configuration.step = fr["step"]
    f.configuration.dimensions = D
    L = np.zeros(3)
    L[:D] = fr["box"]
    f.configuration.box = [L[0], L[1], L[2], 0.0, 0.0, 0.0]
    half = (fr["box"] / 2).astype(np.float32)
    p = (fr["pos"] - fr["box"] / 2).astype(np.float32)
    p = np.where(p >= half, p - fr["box"].astype(np.float32), p)
    p = np.where(p < -half, p + fr["box"].astype(np.float32), p)
    pos = np.zeros((N, 3), np.float32)
    vel = np.zeros((N, 3), np.float32)
    pos[:, :D], vel[:, :D] = p, fr["vel"]
    f.particles.N = N
    f.particles.types = ["A"]
    f.particles.typeid = np.zeros(N, np.uint32)
    f.particles.diameter = np.ones(N, np.float32)
    f.particles.position = pos
    f.particles.velocity = vel
    K = len(fr["bonds"])
    f.bonds.N = K
    f.bonds.types = ["bridge"]
    f.bonds.typeid = np.zeros(K, np.uint32)
    f.bonds.group = fr["bonds"].astype(np.uint32).reshape(K, 2)
    f.log["wetgas/time"] = np.array([fr["time"]], np.float64)
    return f


def write_gsd(path, states, *, steps=None, append: bool = False) -> int:
    """Write frames to a GSD (HOOMD) file with the bridges as bonds.

    Parameters
    ----------
    path : path-like
    states : SimState, mapping, or a sequence of them
        As for :func:`write_extxyz`.
    steps : sequence of int, optional
        Step (collision count) of each frame.
    append : bool
        Append to an existing GSD file (default: replace it atomically).

    Returns
    -------
    int
        Frames written.

    Raises
    ------
    WetgasError
        If the ``gsd`` package is not installed.
    """
    hoomd = _gsd()
    frames = [_gsd_frame(hoomd, fr) for fr in _frames(states, steps)]
    if append and os.path.exists(path):
        with hoomd.open(os.fspath(path), mode="a") as t:
            for f in frames:
                t.append(f)
    else:
        with atomic_path(path) as tmp:
            with hoomd.open(os.fspath(tmp), mode="w") as t:
                for f in frames:
                    t.append(f)
    return len(frames)


def _h5md_frames(h5md_path):
    from wetgas.io.h5md import read_h5md

    tr = read_h5md(h5md_path)
    return [{"pos": tr.position[i], "vel": tr.velocity[i], "box": tr.box[i],
             "bonds": tr.bonds[i], "time": float(tr.time[i]), "step": int(tr.step[i])}
            for i in range(tr.n_frames)]


def h5md_to_extxyz(h5md_path, xyz_path) -> int:
    """Convert a wetgas H5MD trajectory to extended XYZ (for OVITO); returns frames written."""
    return write_extxyz(xyz_path, _h5md_frames(h5md_path))


def h5md_to_gsd(h5md_path, gsd_path) -> int:
    """Convert a wetgas H5MD trajectory to GSD with bridges as bonds; returns frames written."""
    return write_gsd(gsd_path, _h5md_frames(h5md_path))
