"""Polygon geometry shared by several stages: Newell normals, planes, degeneracy."""
from __future__ import annotations

import numpy as np

from .jit import kernel, parallel_kernel, prange


@kernel
def _newell(points, start, vert, out):
    """Newell's method: robust normal of a planar polygon, length = 2 * area."""
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        nx = ny = nz = 0.0
        for k in range(s, e):
            a = vert[k]
            b = vert[k + 1] if k + 1 < e else vert[s]
            ax, ay, az = points[a, 0], points[a, 1], points[a, 2]
            bx, by, bz = points[b, 0], points[b, 1], points[b, 2]
            nx += (ay - by) * (az + bz)
            ny += (az - bz) * (ax + bx)
            nz += (ax - bx) * (ay + by)
        out[f, 0] = nx
        out[f, 1] = ny
        out[f, 2] = nz


def newell_normals(points: np.ndarray, start: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(F, 3) float64 Newell normals of CSR polygons; the length is twice the area."""
    out = np.empty((len(start) - 1, 3))
    _newell(np.ascontiguousarray(points[:, :3], dtype=np.float64), start, vert, out)
    return out


def normalised_points(points: np.ndarray) -> np.ndarray:
    """(V, 3) points moved and scaled uniformly into [-1, 1]^3 (centre of the bounding box
    to the origin, largest extent to 2).

    Newell normals of these are those of the originals times a positive constant, and
    their products neither overflow for coordinates near 1e150 nor underflow for tiny ones.
    """
    pts = np.asarray(points, dtype=np.float64)[:, :3]
    if len(pts) == 0:
        return np.zeros((0, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = float(np.max(hi - lo)) / 2.0
    return (pts - (lo + hi) / 2.0) / (half if half > 0 else 1.0)


def unit_vectors(v: np.ndarray) -> np.ndarray:
    """(n, 3) rows scaled to unit length, zero rows left zero; no overflow or underflow
    whatever the rows' magnitude (each row is first divided by its largest component)."""
    v = np.asarray(v, dtype=np.float64)
    big = np.abs(v).max(axis=1, keepdims=True) if len(v) else np.zeros((0, 1))
    v = v / np.where(big > 0, big, 1.0)
    length = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    return v / np.where(length > 0, length, 1.0)


def degenerate_faces(points, start, vert) -> np.ndarray:
    """(F,) bool: faces with zero area (relative to the size of the whole point set) or a
    vertex repeated consecutively."""
    normals = newell_normals(normalised_points(points), start, vert)
    # twice the area over half the extent squared: a dimensionless number of order 1 for a
    # face as big as the scene
    area2 = np.sqrt(np.einsum("ij,ij->i", normals, normals))
    tiny = area2 <= 4e-14
    nxt = np.arange(1, len(vert) + 1)
    nxt[start[1:] - 1] = start[:-1]
    same = vert == vert[nxt]
    repeated = np.zeros(len(start) - 1, bool)
    if same.any():
        face_of = np.repeat(np.arange(len(start) - 1), np.diff(start))
        repeated[face_of[same]] = True
    return tiny | repeated


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Indices of the convex hull of (n, 2) points, counter-clockwise (Andrew's monotone chain)."""
    pts = np.asarray(points, dtype=np.float64)
    order = np.lexsort((pts[:, 1], pts[:, 0]))

    def cross(o, a, b):
        return (pts[a, 0] - pts[o, 0]) * (pts[b, 1] - pts[o, 1]) - \
               (pts[a, 1] - pts[o, 1]) * (pts[b, 0] - pts[o, 0])

    lower, upper = [], []
    for i in order:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], i) <= 0:
            lower.pop()
        lower.append(i)
    for i in order[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], i) <= 0:
            upper.pop()
        upper.append(i)
    return np.array(lower[:-1] + upper[:-1], dtype=np.int64)


@parallel_kernel
def _fan(start, vert, tri, poly):
    # polygon f's triangles start at start[f] - 2 f: no prefix sums needed
    for f in prange(len(start) - 1):
        s = start[f]
        t = s - start[0] - 2 * f
        for k in range(s + 1, start[f + 1] - 1):
            tri[t, 0] = vert[s]
            tri[t, 1] = vert[k]
            tri[t, 2] = vert[k + 1]
            poly[t] = f
            t += 1


def fan_triangles(start: np.ndarray, vert: np.ndarray):
    """Fan every convex polygon from its first vertex.

    Returns (T, 3) int64 vertex indices and (T,) int64 index of the polygon of each triangle.
    """
    n_tri = int(len(vert) - 2 * (len(start) - 1))
    if n_tri == len(start) - 1:
        # triangles only: the vertex list already is the triangle list
        return vert.reshape(-1, 3), np.arange(n_tri, dtype=np.int64)
    tri = np.empty((max(n_tri, 0), 3), np.int64)
    poly = np.empty(max(n_tri, 0), np.int64)
    _fan(start, vert, tri, poly)
    return tri, poly


@kernel
def _edge_keys(start, vert, ids, keys):
    """Undirected edge key * 2 + direction bit for every polygon edge; -1 for a loop edge."""
    n = np.int64(ids.max()) + 1
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        for k in range(s, e):
            a = ids[vert[k]]
            b = ids[vert[k + 1]] if k + 1 < e else ids[vert[s]]
            if a == b:
                keys[k] = -1
            elif a < b:
                keys[k] = (a * n + b) * 2
            else:
                keys[k] = (b * n + a) * 2 + 1


@kernel
def _paired(sorted_keys):
    m = len(sorted_keys)
    if m % 2 or (m and sorted_keys[0] < 0):
        return False
    for i in range(0, m, 2):
        a, b = sorted_keys[i], sorted_keys[i + 1]
        # the same undirected edge, once in each direction, and no third use
        if (a >> 1) != (b >> 1) or (a & 1) != 0 or (b & 1) != 1:
            return False
    return True


def edge_pairing(start, vert, ids) -> bool:
    """Every edge (after mapping vertices through ``ids``) used once each way."""
    keys = np.empty(len(vert), np.int64)
    _edge_keys(start, vert, np.ascontiguousarray(ids, dtype=np.int64), keys)
    keys.sort()
    return bool(_paired(keys))


@kernel
def _runs(order, q, out):
    cur = -1
    for i in range(len(order)):
        j = order[i]
        if i == 0 or q[j, 0] != q[order[i - 1], 0] or q[j, 1] != q[order[i - 1], 1] \
                or q[j, 2] != q[order[i - 1], 2]:
            cur += 1
        out[j] = cur


def merge_coincident(positions: np.ndarray, decimals: int = 9) -> np.ndarray:
    """(V,) int64 id per vertex, equal for vertices at the same (rounded) position."""
    q = np.round(np.asarray(positions, np.float64), decimals) + 0.0  # -0.0 == 0.0
    order = np.lexsort((q[:, 2], q[:, 1], q[:, 0]))
    out = np.empty(len(q), np.int64)
    _runs(order, q, out)
    return out


@parallel_kernel
def _used_bounds(points, vert, lo, hi):
    """Row c of lo and hi: the bounds of chunk c of ``vert`` (the caller combines them)."""
    n_chunks = lo.shape[0]
    step = (len(vert) + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        x0 = y0 = z0 = np.inf
        x1 = y1 = z1 = -np.inf
        for k in range(c * step, min((c + 1) * step, len(vert))):
            v = vert[k]
            x, y, z = points[v, 0], points[v, 1], points[v, 2]
            # comparisons, so that a NaN is passed over
            if x < x0:
                x0 = x
            if x > x1:
                x1 = x
            if y < y0:
                y0 = y
            if y > y1:
                y1 = y
            if z < z0:
                z0 = z
            if z > z1:
                z1 = z
        lo[c, 0], lo[c, 1], lo[c, 2] = x0, y0, z0
        hi[c, 0], hi[c, 1], hi[c, 2] = x1, y1, z1


def used_bounds(points: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(2, 3) min and max over the vertices that polygons use (the first 3 columns)."""
    if len(vert) == 0:
        return np.zeros((2, 3))
    n_chunks = 8
    lo = np.empty((n_chunks, 3))
    hi = np.empty((n_chunks, 3))
    _used_bounds(np.ascontiguousarray(points), np.ascontiguousarray(vert), lo, hi)
    return np.array([lo.min(axis=0), hi.max(axis=0)])
