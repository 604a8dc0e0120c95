"""The jit wrapper's prefetch hint compiles with this numba/LLVM and changes no value."""

import numpy as np

from wetgas._jit import jit, prefetch_row


@jit(_nrt=False)
def _strided_sum(a, rows):
    s = 0.0
    for r in rows:
        prefetch_row(a, np.uint64(r))
    for r in rows:
        s += a[r, 0]
    return s


def test_prefetch_row_is_only_a_hint():
    a = np.arange(4000.0).reshape(1000, 4)
    rows = np.random.default_rng(3).permutation(1000)[:50]
    assert _strided_sum(a, rows) == a[rows, 0].sum()
