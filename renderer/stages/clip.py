"""Homogeneous clipping of convex polygons against the view volume (§10.3.2).

In clip space the view volume is -w <= x <= w, -w <= y <= w, 0 <= z <= w (see ``view``).
Each bounding plane is a row of ``PLANES``: a point is inside when ``plane . (x, y, z, w) >= 0``.
Clipping happens before the perspective divide, so that a polygon reaching behind the eye
is cut at the near plane instead of being projected through the eye (§10.2.1).

Polygons with every vertex inside pass through untouched (the common case, found by a
parallel outcode pass); polygons with every vertex outside one plane are dropped; the others
are clipped by Sutherland-Hodgman, interpolating position and every attribute column.
The order of the polygons is kept, so an order computed before clipping (BSP) survives it.
"""
from __future__ import annotations

import numpy as np

from ..kernels.arrays import grow_floats, grow_rows
from ..model.batch import Polys
from ..runtime.blocks import over_items
from ..runtime.jit import inline_kernel, items_kernel, kernel

LEFT, RIGHT, BOTTOM, TOP, FAR, NEAR = 1, 2, 4, 8, 16, 32
SIDES = LEFT | RIGHT | BOTTOM | TOP
ALL = SIDES | FAR | NEAR

PLANES = np.array([
    [1.0, 0.0, 0.0, 1.0],    # x >= -w
    [-1.0, 0.0, 0.0, 1.0],   # x <= w
    [0.0, 1.0, 0.0, 1.0],    # y >= -w
    [0.0, -1.0, 0.0, 1.0],   # y <= w
    [0.0, 0.0, 1.0, 0.0],    # z >= 0: the far (back) plane
    [0.0, 0.0, -1.0, 1.0],   # z <= w: the near (front) plane
])


@inline_kernel
def outcode(planes, mask, x, y, z, w):
    """The outcode of clip-space point (x, y, z, w): bit p set where it is outside plane p
    (only the planes in mask)."""
    code = 0
    for p in range(6):
        if mask & (1 << p):
            d = planes[p, 0] * x + planes[p, 1] * y + planes[p, 2] * z + planes[p, 3] * w
            if d < 0.0:
                code |= 1 << p
    return code


@items_kernel
def _outcodes(xyzw, planes, mask, out, lo, hi):
    """The outcode of vertices lo..hi-1 (``outcode``; a block of ``over_items``)."""
    for i in range(lo, hi):
        out[i] = outcode(planes, mask, xyzw[i, 0], xyzw[i, 1], xyzw[i, 2], xyzw[i, 3])


@items_kernel
def _classify(codes, start, vert, status, out_or, lo, hi):
    """Per polygon of lo..hi-1 (a block of ``over_items``): 0 all inside, 1 outside one
    plane, 2 crossing (with the OR of codes)."""
    for f in range(lo, hi):
        a = 0xFF
        o = 0
        for k in range(start[f], start[f + 1]):
            c = codes[vert[k]]
            a &= c
            o |= c
        out_or[f] = o
        status[f] = 1 if a != 0 else (2 if o != 0 else 0)


@kernel
def _clip_polygons(xyzw, attr, start, vert, polys, crossing, planes, out_size, out_rows):
    """Sutherland-Hodgman on each polygon in ``polys`` against the planes in its ``crossing``.

    Writes the clipped polygons' vertices (4 + K columns) to out_rows, consecutively, and
    their vertex counts to out_size (0 when nothing is left). Returns the rows used, or -1
    when out_rows is too small (then nothing is valid and the caller retries with more).

    A convex polygon gains at most one vertex per plane, but one that is not quite convex
    (a twisted quad seen edge-on) can gain one per crossing edge: the working buffers grow
    as needed, never written past their end.
    """
    K = attr.shape[1]
    C = 4 + K
    maxn = 0
    for i in range(len(polys)):
        n = start[polys[i] + 1] - start[polys[i]]
        if n > maxn:
            maxn = n
    cap = maxn + 7
    buf_a = np.empty((cap, C))
    buf_b = np.empty((cap, C))
    dist = np.empty(cap)
    used = 0
    for i in range(len(polys)):
        f = polys[i]
        s, e = start[f], start[f + 1]
        n = e - s
        for k in range(n):
            v = vert[s + k]
            for c in range(4):
                buf_a[k, c] = xyzw[v, c]
            for c in range(K):
                buf_a[k, 4 + c] = attr[v, c]
        src, dst = buf_a, buf_b
        for p in range(6):
            if n == 0:
                break
            if not (crossing[i] & (1 << p)):
                continue
            # each vertex yields at most itself and one crossing
            if dst.shape[0] < 2 * n:
                dst = grow_rows(dst, 2 * n)
            if dist.shape[0] < n:
                dist = grow_floats(dist, n)
            for k in range(n):
                dist[k] = (planes[p, 0] * src[k, 0] + planes[p, 1] * src[k, 1]
                           + planes[p, 2] * src[k, 2] + planes[p, 3] * src[k, 3])
            m = 0
            for k in range(n):
                j = k + 1 if k + 1 < n else 0
                dk, dj = dist[k], dist[j]
                if dk >= 0.0:
                    for c in range(C):
                        dst[m, c] = src[k, c]
                    m += 1
                if (dk >= 0.0) != (dj >= 0.0):
                    t = dk / (dk - dj)
                    for c in range(C):
                        dst[m, c] = src[k, c] + t * (src[j, c] - src[k, c])
                    m += 1
            src, dst = dst, src
            n = m
        if n < 3:
            n = 0
        out_size[i] = n
        if used + n > out_rows.shape[0]:
            return -1
        for k in range(n):
            for c in range(C):
                out_rows[used + k, c] = src[k, c]
        used += n
        # keep grown buffers for the next polygons (both are at least as large as before)
        buf_a, buf_b = src, dst
    return used


@kernel
def _assemble(start, vert, sizes, clipped_of, clipped_start, base, out_start, out_vert):
    """Write the output CSR in the input order: untouched polygons keep their vertices,
    clipped ones take their new rows (numbered from ``base``)."""
    F = len(start) - 1
    out_start[0] = 0
    j = 0
    for f in range(F):
        n = sizes[f]
        o = out_start[j]
        if n > 0:
            c = clipped_of[f]
            if c < 0:
                for k in range(n):
                    out_vert[o + k] = vert[start[f] + k]
            else:
                for k in range(n):
                    out_vert[o + k] = base + clipped_start[c] + k
            out_start[j + 1] = o + n
            j += 1
    return j


def outcodes(polys: Polys, mask: int = ALL, planes: np.ndarray = PLANES) -> np.ndarray:
    """(V,) int32 outcodes of the vertices against the planes in ``mask``."""
    out = np.empty(polys.n_vertices, np.int32)
    over_items(_outcodes, len(out), np.ascontiguousarray(polys.xyzw), planes, mask, out)
    return out


def clip_to_plane(polys: Polys, plane) -> tuple[Polys, dict]:
    """Keep plane . (x, y, z, w) >= 0 of a batch in any space (a world batch has w = 1: a
    section), by the same outcodes and Sutherland-Hodgman kernel as the view volume."""
    planes = np.zeros((6, 4))
    planes[0] = plane
    return clip(polys, LEFT, planes=planes)


def clip(polys: Polys, mask: int = ALL, codes: np.ndarray | None = None,
         planes: np.ndarray = PLANES) -> tuple[Polys, dict]:
    """Clip a clip-space batch against the planes in ``mask``; returns the batch and counts.

    ``codes`` are the vertices' outcodes for ``mask`` when already known (``transform``).
    ``planes`` are the view volume's (``PLANES``) unless another set of six rows is given
    (``clip_to_plane``).
    """
    assert polys.space == "clip" or planes is not PLANES, polys.space
    F = polys.n_faces
    if codes is None:
        codes = outcodes(polys, mask, planes)
    if not codes.any():
        # every vertex inside every plane (the usual fitted frame): nothing to classify
        return polys, {"polygons_in": F, "outside": 0, "clipped": 0, "polygons_out": F}
    status = np.empty(F, np.int8)
    c_or = np.empty(F, np.int32)
    over_items(_classify, F, codes, polys.start, polys.vert, status, c_or)
    if not status.any():
        # nothing outside, nothing to cut: the common case
        return polys, {"polygons_in": F, "outside": 0, "clipped": 0, "polygons_out": F}
    outside = status == 1
    n_out = int(np.count_nonzero(outside))
    idx = np.flatnonzero(status == 2).astype(np.int64)
    if len(idx) == 0:
        return polys.select(~outside), {"polygons_in": F, "outside": n_out, "clipped": 0,
                                        "polygons_out": F - n_out}
    sizes = np.diff(polys.start).astype(np.int64)
    sizes[outside] = 0
    clipped_of = np.full(F, -1, np.int64)
    K = polys.attr.shape[1]
    new_rows = np.zeros((0, 4 + K))
    clipped_start = np.zeros(1, np.int64)
    if len(idx):
        clipped_of[idx] = np.arange(len(idx))
        # room for a convex polygon gaining a vertex at each plane; more if that is not
        # enough (polygons that are not quite convex)
        cap = int(np.sum(sizes[idx] + 6))
        csize = np.empty(len(idx), np.int64)
        while True:
            rows = np.empty((cap, 4 + K))
            used = _clip_polygons(polys.xyzw, np.ascontiguousarray(polys.attr), polys.start,
                                  polys.vert, idx, c_or[idx].astype(np.int64), planes, csize,
                                  rows)
            if used >= 0:
                break
            cap *= 4
        new_rows = rows[:used]
        sizes[idx] = csize
        clipped_start = np.concatenate([[0], np.cumsum(csize)]).astype(np.int64)
    n_keep = int(np.count_nonzero(sizes))
    out_start = np.empty(n_keep + 1, np.int64)
    out_vert = np.empty(int(sizes.sum()), np.int64)
    _assemble(polys.start, polys.vert, sizes, clipped_of, clipped_start, polys.n_vertices,
              out_start, out_vert)
    keep = sizes > 0
    xyzw = np.concatenate([polys.xyzw, new_rows[:, :4]]) if len(new_rows) else polys.xyzw
    attr = np.concatenate([polys.attr, new_rows[:, 4:]]) if len(new_rows) else polys.attr
    stats = {"polygons_in": F, "outside": n_out, "clipped": int(len(idx)),
             "polygons_out": n_keep}
    return polys.replace(xyzw=xyzw, attr=attr, start=out_start, vert=out_vert,
                         face=polys.face[keep]), stats
