"""The one numba jit wrapper used by every kernel in wetgas.

One place for the compilation options: on-disk caching (set WETGAS_NUMBA_CACHE=0 to
switch it off), ``nogil`` so kernels can run in threads, and the numpy error model
(division by zero gives inf/nan instead of raising, which event-time code relies on).
No ``fastmath``: event-time code must see NaN and inf honestly.
"""

from __future__ import annotations

import os

import numba
import numba.extending

CACHE = os.environ.get("WETGAS_NUMBA_CACHE", "1") != "0"


def jit(fn=None, **options):
    """``numba.njit`` with the package defaults; usable as ``@jit`` or ``@jit(...)``."""
    opts = {"cache": CACHE, "nogil": True, "error_model": "numpy"}
    opts.update(options)
    if fn is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(fn)


@numba.extending.intrinsic
def prefetch_row(typingctx, arr, row):
    """Hint the processor to fetch the cache line of ``arr[row, 0]`` (a 2-D array) or of
    ``arr[row]`` (a 1-D array).

    Only a hint (``llvm.prefetch``, read, high locality): it changes no value, so the
    kernels' results do not depend on it.  Used where a kernel knows a few scattered
    lines it will read next, so that their memory latencies overlap.
    """
    from llvmlite import ir
    from numba.core import cgutils

    sig = numba.types.void(arr, row)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        idx = [args[1]] + [context.get_constant(numba.types.intp, 0)] * (aryty.ndim - 1)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, idx,
                                       wraparound=False, boundscheck=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, _PREFETCH)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0),
                          ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


# the intrinsic's typed-pointer name: LLVM before 15 requires it, and later versions
# (opaque pointers, where it is "llvm.prefetch.p0") upgrade it on reading
_PREFETCH = "llvm.prefetch.p0i8"
