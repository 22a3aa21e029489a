"""Turning arbitrary file polygons into the convex planar cells a Scene holds.

Files give polygons of any shape: quads that are slightly twisted, concave n-gons, polygons
with a "bridge" edge walked twice to reach an inner ring (a weakly simple polygon). Convex
planar ones are kept as they are; every other one is ear-clipped in its best-fit plane, the
plane of its Newell normal, so the triangles keep the polygon's orientation.
"""
from __future__ import annotations

import math

import numpy as np

from ..kernels.geometry import newell_normal, vertex_sum_and_box
from ..kernels.scalars import larger, smaller
from ..runtime.jit import inline_kernel, kernel
from ..tolerance import TOL


@kernel
def _plane_basis(nx, ny, nz):
    """Unit u, v in the plane of unit normal n with u x v = n (so CCW about n is CCW in uv)."""
    if abs(nx) < 0.9:
        ax, ay, az = 1.0, 0.0, 0.0
    else:
        ax, ay, az = 0.0, 1.0, 0.0
    # u = a x n
    ux = ay * nz - az * ny
    uy = az * nx - ax * nz
    uz = ax * ny - ay * nx
    ul = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux /= ul
    uy /= ul
    uz /= ul
    # v = n x u
    vx = ny * uz - nz * uy
    vy = nz * ux - nx * uz
    vz = nx * uy - ny * ux
    return ux, uy, uz, vx, vy, vz


@kernel
def _convex_planar(points, start, vert, rel_tol, turn_tol, winding_tol, out):
    """out[f] = True when face f is planar within rel_tol of its size and convex (no corner's
    turning sine below -turn_tol), winding once (total turning 2 pi within winding_tol)."""
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        n = e - s
        if n <= 3:
            out[f] = True
            continue
        nx, ny, nz = newell_normal(points, vert, s, e)
        nl = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nl == 0.0:
            # zero area: left alone, the scene builder drops it as degenerate
            out[f] = True
            continue
        nx /= nl
        ny /= nl
        nz /= nl
        cx, cy, cz, x0, x1, y0, y1, z0, z1 = vertex_sum_and_box(points, vert, s, e)
        cx /= n
        cy /= n
        cz /= n
        size = larger(x1 - x0, larger(y1 - y0, z1 - z0))
        planar = True
        for k in range(s, e):
            p = vert[k]
            d = (points[p, 0] - cx) * nx + (points[p, 1] - cy) * ny + (points[p, 2] - cz) * nz
            if abs(d) > rel_tol * size:
                planar = False
                break
        if not planar:
            out[f] = False
            continue
        convex = True
        turning = 0.0
        for k in range(n):
            a = vert[s + (k + n - 1) % n]
            b = vert[s + k]
            c = vert[s + (k + 1) % n]
            e1x = points[b, 0] - points[a, 0]
            e1y = points[b, 1] - points[a, 1]
            e1z = points[b, 2] - points[a, 2]
            e2x = points[c, 0] - points[b, 0]
            e2y = points[c, 1] - points[b, 1]
            e2z = points[c, 2] - points[b, 2]
            cr = (e1y * e2z - e1z * e2y) * nx + (e1z * e2x - e1x * e2z) * ny + \
                (e1x * e2y - e1y * e2x) * nz
            dot = e1x * e2x + e1y * e2y + e1z * e2z
            l1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
            l2 = math.sqrt(e2x * e2x + e2y * e2y + e2z * e2z)
            if cr < -turn_tol * l1 * l2:
                convex = False
                break
            turning += math.atan2(cr, dot)
        # all left turns but more than one winding: a star polygon, not convex
        out[f] = convex and abs(turning - 2.0 * math.pi) < winding_tol


@kernel
def _cross2(x, y, a, b, c):
    return (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])


@inline_kernel
def _cut_ear(vert, s, prv, nxt, b, tri_out, row):
    """Triangle (prv[b], b, nxt[b]) of the face's corners into row ``row`` of tri_out, and
    corner b out of the ring; returns the corner before it."""
    a, c = prv[b], nxt[b]
    tri_out[row, 0] = vert[s + a]
    tri_out[row, 1] = vert[s + b]
    tri_out[row, 2] = vert[s + c]
    nxt[a] = c
    prv[c] = a
    return a


@kernel
def _ear_clip(points, start, vert, faces, area_tol, tri_start, tri_out):
    """Ear-clip the listed faces: rows tri_start[i]:tri_start[i+1] of tri_out get the
    triangles of face faces[i].

    Each face has room for n - 2 triangles; rows not needed (collinear vertices removed
    without a triangle) stay -1. A corner whose twice-area is within ``area_tol`` times the
    face's squared span in its plane is collinear.
    """
    for i in range(len(faces)):
        f = faces[i]
        s, e = start[f], start[f + 1]
        n = e - s
        nx, ny, nz = newell_normal(points, vert, s, e)
        nl = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nl == 0.0:
            nx, ny, nz = 0.0, 0.0, 1.0
        else:
            nx /= nl
            ny /= nl
            nz /= nl
        ux, uy, uz, vx, vy, vz = _plane_basis(nx, ny, nz)
        x = np.empty(n)
        y = np.empty(n)
        x0 = y0 = np.inf
        x1 = y1 = -np.inf
        for k in range(n):
            p = vert[s + k]
            x[k] = points[p, 0] * ux + points[p, 1] * uy + points[p, 2] * uz
            y[k] = points[p, 0] * vx + points[p, 1] * vy + points[p, 2] * vz
            x0, x1 = smaller(x0, x[k]), larger(x1, x[k])
            y0, y1 = smaller(y0, y[k]), larger(y1, y[k])
        span = larger(x1 - x0, y1 - y0)
        eps = area_tol * span * span
        prv = np.empty(n, np.int64)
        nxt = np.empty(n, np.int64)
        for k in range(n):
            prv[k] = (k + n - 1) % n
            nxt[k] = (k + 1) % n
        row = tri_start[i]
        remaining = n
        cur = 0
        stall = 0
        while remaining > 3:
            a = prv[cur]
            b = cur
            c = nxt[cur]
            ear = _cross2(x, y, a, b, c) > eps
            if ear:
                # no other remaining corner may lie in or on the triangle; corners at the same
                # place as one of its corners (both ends of a bridge) do not count
                j = nxt[c]
                while j != a:
                    same = (x[j] == x[a] and y[j] == y[a]) or (x[j] == x[b] and y[j] == y[b]) \
                        or (x[j] == x[c] and y[j] == y[c])
                    if not same and _cross2(x, y, a, b, j) >= -eps and \
                            _cross2(x, y, b, c, j) >= -eps and _cross2(x, y, c, a, j) >= -eps:
                        ear = False
                        break
                    j = nxt[j]
            if ear:
                cur = _cut_ear(vert, s, prv, nxt, b, tri_out, row)
                row += 1
                remaining -= 1
                stall = 0
                continue
            cur = c
            stall += 1
            if stall < remaining:
                continue
            # a full turn without an ear: drop a collinear corner if there is one (no area lost)
            j = cur
            dropped = False
            for _ in range(remaining):
                if abs(_cross2(x, y, prv[j], j, nxt[j])) <= eps:
                    nxt[prv[j]] = nxt[j]
                    prv[nxt[j]] = prv[j]
                    remaining -= 1
                    cur = prv[j]
                    dropped = True
                    break
                j = nxt[j]
            if not dropped:
                # self-intersecting polygon: clip the first convex corner regardless
                j = cur
                best = cur
                for _ in range(remaining):
                    if _cross2(x, y, prv[j], j, nxt[j]) > 0.0:
                        best = j
                        break
                    j = nxt[j]
                cur = _cut_ear(vert, s, prv, nxt, best, tri_out, row)
                row += 1
                remaining -= 1
            stall = 0
        a = prv[cur]
        c = nxt[cur]
        if abs(_cross2(x, y, a, cur, c)) > eps:
            tri_out[row, 0] = vert[s + a]
            tri_out[row, 1] = vert[s + cur]
            tri_out[row, 2] = vert[s + c]


def convex_planar_faces(points: np.ndarray, start: np.ndarray, vert: np.ndarray,
                        rel_tol: float = TOL.planarity) -> np.ndarray:
    """(F,) bool: faces that are planar (within ``rel_tol`` of their size) and convex.

    points : (V, 3) float64; start : (F + 1,) int64 CSR offsets; vert : (N,) int64.
    """
    out = np.empty(len(start) - 1, np.bool_)
    _convex_planar(np.ascontiguousarray(points, np.float64), np.ascontiguousarray(start, np.int64),
                   np.ascontiguousarray(vert, np.int64), float(rel_tol), TOL.convex_turn,
                   TOL.winding, out)
    return out


def ear_clip(points: np.ndarray, start: np.ndarray, vert: np.ndarray, faces: np.ndarray):
    """Triangulate the given faces by ear clipping in their best-fit planes.

    Returns (T, 3) int64 vertex indices, counter-clockwise about each face's Newell normal,
    and (T,) int64 index of the face each triangle comes from.
    """
    faces = np.ascontiguousarray(faces, np.int64)
    sizes = np.diff(start)[faces] - 2
    tri_start = np.zeros(len(faces) + 1, np.int64)
    np.cumsum(sizes, out=tri_start[1:])
    tri = np.full((int(tri_start[-1]), 3), -1, np.int64)
    _ear_clip(np.ascontiguousarray(points, np.float64), np.ascontiguousarray(start, np.int64),
              np.ascontiguousarray(vert, np.int64), faces, TOL.ear_area, tri_start, tri)
    owner = np.repeat(faces, sizes)
    used = tri[:, 0] >= 0
    return tri[used], owner[used]


def make_cells(points: np.ndarray, start: np.ndarray, vert: np.ndarray,
               rel_tol: float = TOL.planarity):
    """Keep convex planar faces, ear-clip the others, in file order.

    Returns new (start, vert) CSR arrays, (F',) int64 index of the original face of each new
    face (for materials and parts) and the number of faces that were triangulated.
    """
    start = np.ascontiguousarray(start, np.int64)
    vert = np.ascontiguousarray(vert, np.int64)
    if np.all(np.diff(start) == 3):
        # triangles are convex cells already; skip loading the kernels
        return start, vert, np.arange(len(start) - 1, dtype=np.int64), 0
    good = convex_planar_faces(points, start, vert, rel_tol)
    if good.all():
        return start, vert, np.arange(len(start) - 1, dtype=np.int64), 0
    bad = np.nonzero(~good)[0]
    tri, tri_owner = ear_clip(points, start, vert, bad)
    kept = np.nonzero(good)[0]
    sizes = np.diff(start)
    # concatenate kept polygons and new triangles, then restore file order by owner
    owner = np.concatenate([kept, tri_owner])
    new_sizes = np.concatenate([sizes[kept], np.full(len(tri_owner), 3, np.int64)])
    order = np.argsort(owner, kind="stable")
    owner = owner[order]
    new_sizes = new_sizes[order]
    # gather: kept faces read their corners from vert, triangles from tri
    src_is_tri = np.concatenate([np.zeros(len(kept), np.bool_), np.ones(len(tri_owner), np.bool_)])
    src_row = np.concatenate([kept, np.arange(len(tri_owner), dtype=np.int64)])[order]
    src_is_tri = src_is_tri[order]
    new_start = np.zeros(len(owner) + 1, np.int64)
    np.cumsum(new_sizes, out=new_start[1:])
    new_vert = np.empty(int(new_start[-1]), np.int64)
    corner_face = np.repeat(np.arange(len(owner)), new_sizes)
    k = np.arange(len(new_vert)) - new_start[:-1][corner_face]
    is_tri = src_is_tri[corner_face]
    row = src_row[corner_face]
    new_vert[~is_tri] = vert[start[:-1][row[~is_tri]] + k[~is_tri]]
    new_vert[is_tri] = tri[row[is_tri], k[is_tri]]
    return new_start, new_vert, owner, len(bad)
