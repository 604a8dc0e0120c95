"""The jit wrapper's prefetch hint compiles with this numba/LLVM (for 2-D and 1-D arrays)
and changes no value."""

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


@jit(_nrt=False)
def _gathered_sum(a, rows):
    s = 0.0
    for r in rows:
        prefetch_row(a, np.uint64(r))  # a 1-D array: the line of a[r]
    for r in rows:
        s += a[r]
    return s


def test_prefetch_row_of_a_vector_is_only_a_hint():
    a = np.arange(4000.0)
    rows = np.random.default_rng(4).permutation(4000)[:50]
    assert _gathered_sum(a, rows) == a[rows].sum()
