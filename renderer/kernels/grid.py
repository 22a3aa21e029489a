"""A uniform grid over the xy boxes of polygons: which polygons may overlap which.

Only polygons whose xy boxes meet can hide one another, so the depth-sort (the candidates of
each head) and the visible fragments (the earlier polygons over each one) look a polygon's
neighbours up in a grid of cells about twice a typical box instead of testing all pairs: a
scene of bounded depth complexity costs about n, not n^2, lookups.

The grid is a linked list per cell in flat arrays: ``cell_head[c]`` is the first entry of
cell c (-1 for none), entry e holds polygon ``e_poly[e]`` and links to ``e_next[e]``. A
polygon has one entry in every cell its box meets. Cell (i, j) is number ``j * nx + i``.
"""
from __future__ import annotations

import numpy as np

from .arrays import grow_ints
from .scalars import larger, smaller
from ..runtime.jit import inline_kernel


def xy_boxes(xy: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(F, 4) float64 xmin, xmax, ymin, ymax of each polygon, from (N, 2) points in CSR order
    (polygon f's points are ``xy[start[f]:start[f + 1]]``)."""
    n = len(start) - 1
    if n and np.all(start[1:] > start[:-1]):
        # every polygon has points: one reduction per column over the CSR runs
        lo = np.minimum.reduceat(xy[:, :2], start[:-1], axis=0)
        hi = np.maximum.reduceat(xy[:, :2], start[:-1], axis=0)
    else:
        face_of = np.repeat(np.arange(n), np.diff(start))
        lo = np.full((n, 2), np.inf)
        hi = np.full((n, 2), -np.inf)
        np.minimum.at(lo, face_of, xy)
        np.maximum.at(hi, face_of, xy)
    return np.column_stack([lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]]).astype(np.float64)


def grid_over(box: np.ndarray, min_span: float):
    """Origin, cell size and shape (gx0, gy0, cell, nx, ny) of a grid over (n, 4) boxes, cells
    about twice a typical box and never more than about 4 n of them.

    ``min_span`` is the smallest extent the grid is given, so that boxes all at one point
    still get a cell of positive size (in the boxes' units).
    """
    if len(box) == 0:
        return 0.0, 0.0, 1.0, 1, 1
    x0, x1 = float(box[:, 0].min()), float(box[:, 1].max())
    y0, y1 = float(box[:, 2].min()), float(box[:, 3].max())
    typical = float(np.median(np.maximum(box[:, 1] - box[:, 0], box[:, 3] - box[:, 2])))
    cell, nx, ny = grid_shape(x0, y0, x1, y1, typical, len(box), float(min_span))
    return x0, y0, cell, nx, ny


@inline_kernel
def grid_shape(x0, y0, x1, y1, typical, n, min_span):
    """Cell size and shape (cell, nx, ny) of a grid over n boxes within [x0, x1] x [y0, y1]
    whose typical size is ``typical``: cells about twice a typical box, never more than
    about 4 n of them nor more than 2048 a side."""
    span = larger(x1 - x0, y1 - y0, min_span)
    cell = larger(2.0 * typical, span / larger(1.0, np.sqrt(4.0 * n)), span / 2048.0)
    nx = int(np.floor((x1 - x0) / cell)) + 1
    ny = int(np.floor((y1 - y0) / cell)) + 1
    return cell, nx, ny


@inline_kernel
def cell_range(xmin, xmax, ymin, ymax, gx0, gy0, cell, nx, ny):
    """Columns i0..i1 and rows j0..j1 of the cells a box meets (clamped to the grid)."""
    i0 = smaller(larger(int((xmin - gx0) / cell), 0), nx - 1)
    i1 = smaller(larger(int((xmax - gx0) / cell), 0), nx - 1)
    j0 = smaller(larger(int((ymin - gy0) / cell), 0), ny - 1)
    j1 = smaller(larger(int((ymax - gy0) / cell), 0), ny - 1)
    return i0, i1, j0, j1


@inline_kernel
def grid_insert(cell_head, e_next, e_poly, ne, poly, i0, i1, j0, j1, nx):
    """Give polygon ``poly`` an entry at the head of cells i0..i1 x j0..j1.

    ``ne`` entries are in use; returns the (possibly grown) entry arrays and the new count.
    """
    need = ne + (i1 - i0 + 1) * (j1 - j0 + 1)
    if need > e_next.shape[0]:
        # the two grow alike, so they always have the same length
        e_next = grow_ints(e_next, need)
        e_poly = grow_ints(e_poly, need)
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            c = j * nx + i
            e_poly[ne] = poly
            e_next[ne] = cell_head[c]
            cell_head[c] = ne
            ne += 1
    return e_next, e_poly, ne

