"""Polygons as CSR arrays (offsets ``start`` of F + 1, corner indices ``vert``): counting
their fan triangles, keeping some of them, gathering others in a given order; and entries
grouped by an integer key into the same form."""
from __future__ import annotations

import numpy as np

from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel, kernel


def fan_triangle_count(start: np.ndarray) -> int:
    """Triangles after fanning the convex polygons of CSR offsets ``start``: an m-gon gives
    m - 2, and the sum telescopes, so no pass over the offsets is needed."""
    n = len(start) - 1
    return int(start[-1] - start[0]) - 2 * n if n > 0 else 0


@items_kernel
def _gather(start, vert, idx, out_start, out_vert, lo, hi):
    """Polygons idx[lo:hi] (a block of ``over_items``) to their places in the output."""
    for i in range(lo, hi):
        f = idx[i]
        o = out_start[i] - start[f]
        for k in range(start[f], start[f + 1]):
            out_vert[o + k] = vert[k]


def select_csr(start: np.ndarray, vert: np.ndarray, idx: np.ndarray):
    """CSR arrays of the polygons ``idx`` (in that order)."""
    idx = np.ascontiguousarray(idx, dtype=np.int64)
    out_start = np.zeros(len(idx) + 1, np.int64)
    np.cumsum(start[idx + 1] - start[idx], out=out_start[1:])
    out_vert = np.empty(int(out_start[-1]), np.int64)
    over_items(_gather, len(idx), start, vert, idx, out_start, out_vert)
    return out_start, out_vert


@kernel
def _compact_offsets(start, keep, new_index, out_start):
    """Prefix sums of the kept polygons' sizes, and each kept polygon's new index."""
    j = 0
    o = 0
    out_start[0] = 0
    for f in range(len(keep)):
        if keep[f]:
            new_index[f] = j
            o += start[f + 1] - start[f]
            j += 1
            out_start[j] = o
    return j


@items_kernel
def _compact(start, vert, keep, new_index, out_start, out_vert, lo, hi):
    """The kept polygons of lo..hi-1 (a block of ``over_items``) to their new places."""
    for f in range(lo, hi):
        if keep[f]:
            o = out_start[new_index[f]]
            for k in range(start[f], start[f + 1]):
                out_vert[o + k - start[f]] = vert[k]


def compact_csr(start: np.ndarray, vert: np.ndarray, keep: np.ndarray):
    """CSR arrays of the polygons where ``keep`` is True, order kept."""
    n_keep = int(np.count_nonzero(keep))
    out_start = np.empty(n_keep + 1, np.int64)
    new_index = np.empty(len(keep), np.int64)
    _compact_offsets(start, keep, new_index, out_start)
    out_vert = np.empty(int(out_start[-1]), np.int64)
    over_items(_compact, len(keep), start, vert, keep, new_index, out_start, out_vert)
    return out_start, out_vert


@kernel
def _group_by_key(keys, order, start):
    """A stable counting sort: ``order[start[k]:start[k + 1]]`` the positions of the entries
    whose key is k, in their order (``start`` zeroed by the caller). False, before any
    grouping, when a key is outside the offsets' range."""
    n_keys = len(start) - 1
    for i in range(len(keys)):
        k = keys[i]
        if k < 0 or k >= n_keys:
            return False
        start[k + 1] += 1
    for k in range(len(start) - 1):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    for i in range(len(keys)):
        k = keys[i]
        order[fill[k]] = i
        fill[k] += 1
    return True


def group_by_key(keys: np.ndarray, n_keys: int):
    """((N,) int64 order, (n_keys + 1,) int64 offsets): the entries of ``keys`` (integers in
    0..n_keys-1) grouped by key in ascending order, each group in the entries' order, in
    linear time (what a stable argsort and the runs of equal keys give, with the empty
    groups kept)."""
    keys = np.ascontiguousarray(keys, np.int64)
    order = np.empty(len(keys), np.int64)
    start = np.zeros(n_keys + 1, np.int64)
    if not _group_by_key(keys, order, start):
        raise ValueError(f"a key is outside 0..{n_keys - 1}")
    return order, start
