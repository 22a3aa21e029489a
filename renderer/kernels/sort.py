"""Sorting steps for kernels: ``heap_sort`` of a run of an array in place, ``median``.

numba's ``sort`` and ``np.median`` compile its quicksort and quickselect (a handful of
functions for each element type), one to two seconds each in every process that first
uses them (bench/README.md "The house's compile at a third"); these steps are a loop or
two inlined where they are called. Both give what numpy gives for numbers without NaN.
"""
from __future__ import annotations

import numpy as np

from ..runtime.jit import inline_kernel


@inline_kernel
def heap_sort(a, s, e):
    """Sort ``a[s:e]`` in place, ascending (heapsort: n log n at most, no scratch)."""
    n = e - s
    for top in range(n // 2 - 1, -1, -1):
        _sift_down(a, s, top, n)
    for last in range(n - 1, 0, -1):
        a[s], a[s + last] = a[s + last], a[s]
        _sift_down(a, s, 0, last)


@inline_kernel
def _sift_down(a, s, i, n):
    """Move ``a[s + i]`` down the max-heap ``a[s:s + n]`` to its place."""
    v = a[s + i]
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and a[s + c + 1] > a[s + c]:
            c += 1
        if a[s + c] <= v:
            break
        a[s + i] = a[s + c]
        i = c
    a[s + i] = v


@inline_kernel
def median(values):
    """``np.median`` of a 1-D float array without NaN: the middle value of a sorted copy,
    or the mean of the two middle ones, ``(a + b) / 2``, as numpy and numba compute it."""
    n = len(values)
    if n == 0:
        return np.nan
    ordered = values.copy()
    heap_sort(ordered, 0, n)
    half = n >> 1
    if n & 1 == 0:
        return (ordered[half - 1] + ordered[half]) / 2
    return ordered[half]
