"""The one numba jit wrapper used by every kernel in wetgas.

One place for the compilation options: on-disk caching (set WETGAS_NUMBA_CACHE=0 to
switch it off), ``nogil`` so kernels can run in threads, and the numpy error model
(division by zero gives inf/nan instead of raising, which event-time code relies on).
No ``fastmath``: event-time code must see NaN and inf honestly.
"""

from __future__ import annotations

import os

import numba

CACHE = os.environ.get("WETGAS_NUMBA_CACHE", "1") != "0"


def jit(fn=None, **options):
    """``numba.njit`` with the package defaults; usable as ``@jit`` or ``@jit(...)``."""
    opts = {"cache": CACHE, "nogil": True, "error_model": "numpy"}
    opts.update(options)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)
