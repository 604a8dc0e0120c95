"""The thread count of the OpenBLAS behind ``scipy.linalg.lapack``, for the tangent QRs.

OpenBLAS threads busy-wait; on a machine whose cores are taken by other work a QR of a
400 x 400 tangent matrix took 174 ms with 2 threads against 15 ms with 1 (a 4000 x 20
one 425 ms against 3.5 ms, load 5 on 2 cores).  The tangent driver therefore runs its
QRs with a thread count of its own (default 1) and restores the previous one after.
Where scipy's BLAS is not an OpenBLAS this module finds (another BLAS, another OS),
:func:`limit` does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os

_FUNCS: list | None = None


def _find():
    """(set, get) of scipy's OpenBLAS, or None."""
    import scipy

    base = os.path.dirname(scipy.__file__)
    for path in sorted(glob.glob(os.path.join(base, os.pardir, "scipy.libs", "*openblas*"))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in ("scipy_openblas", "openblas"):
            setter = getattr(lib, prefix + "_set_num_threads", None)
            getter = getattr(lib, prefix + "_get_num_threads", None)
            if setter is not None and getter is not None:
                setter.argtypes, setter.restype = [ctypes.c_int], None
                getter.argtypes, getter.restype = [], ctypes.c_int
                return setter, getter
    return None


def threads() -> int | None:
    """Current thread count of scipy's OpenBLAS (None if it was not found)."""
    global _FUNCS
    if _FUNCS is None:
        _FUNCS = [_find()]
    funcs = _FUNCS[0]
    return None if funcs is None else int(funcs[1]())


@contextlib.contextmanager
def limit(n: int | None):
    """Run the block with ``n`` OpenBLAS threads (None: leave the count alone)."""
    before = threads() if n is not None else None
    if before is None or before == n:
        yield
        return
    setter = _FUNCS[0][0]
    setter(int(n))
    try:
        yield
    finally:
        setter(before)
