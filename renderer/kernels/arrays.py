"""Growable storage for kernels that append: polygons split by planes, lists of candidates.

A numba kernel cannot resize an array in place, but it may rebind a local to a larger copy:
``a = grow(a, n + 1)`` before ``a[n] = x``. ``grow`` returns ``a`` itself when it already
has ``need`` rows, else a copy with at least twice the rows (plus 16, so that
small arrays do not grow one row at a time), the first rows copied: appending n items costs
O(n) in all.

The flat polygon batch of the hidden-surface kernels (positions X, attributes A, CSR offsets
S and vertex indices PV, face ids F) grows by the same rules: ``batch_with_room`` copies the
input with room for a typical number of splits, ``room_for_pieces`` makes room before
``geometry.split_by_plane`` appends.
"""
from __future__ import annotations

import numpy as np

from .scalars import larger
from ..runtime.jit import inline_kernel, kernel


@kernel
def grow(a, need):
    """``a`` (n rows of any width and type), or a copy of it with at least ``need`` rows,
    the first n copied."""
    if need <= a.shape[0]:
        return a
    b = np.empty((larger(need, 2 * a.shape[0] + 16),) + a.shape[1:], a.dtype)
    b[:a.shape[0]] = a
    return b


#: the names the kernels of the stages grow their arrays by: all ``grow``
grow_rows = grow_int_rows = grow_ints = grow_floats = grow


@kernel
def batch_with_room(X, A, S, PV, F):
    """Copies of a flat batch with room for 2 n + 16 more polygons (n = len(S) - 1), two
    vertices and four indices each: (V', 4) X, (V', K) A, (P' + 1,) S, (N',) PV, (P',) F.
    Only the first rows are set (those of the input)."""
    n0 = len(S) - 1
    nv = X.shape[0]
    cap = 2 * n0 + 16
    Xg = np.empty((nv + 2 * n0 + 16, 4))
    Xg[:nv] = X
    Ag = np.empty((nv + 2 * n0 + 16, A.shape[1]))
    Ag[:nv] = A
    Sg = np.empty(cap + 1, np.int64)
    Sg[:n0 + 1] = S
    PVg = np.empty(len(PV) + 4 * n0 + 16, np.int64)
    PVg[:len(PV)] = PV
    Fg = np.empty(cap, np.int64)
    Fg[:n0] = F
    return Xg, Ag, Sg, PVg, Fg


@inline_kernel
def room_for_pieces(batch, nv, npoly, n_cut, cut_verts):
    """The batch (X, A, S, PV, F) grown for ``n_cut`` polygons of ``cut_verts`` vertices in
    all to be split after the first ``npoly`` polygons and ``nv`` vertices: splitting an
    m-gon appends two polygons, at most two vertices and at most 2 m + 4 indices
    (``geometry.split_by_plane``)."""
    X, A, S, PV, F = batch
    X = grow(X, nv + cut_verts + 2 * n_cut)
    A = grow(A, nv + cut_verts + 2 * n_cut)
    S = grow(S, npoly + 2 * n_cut + 1)
    PV = grow(PV, S[npoly] + 2 * cut_verts + 4 * n_cut)
    F = grow(F, npoly + 2 * n_cut)
    return X, A, S, PV, F
