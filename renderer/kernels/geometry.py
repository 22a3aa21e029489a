"""Polygon geometry shared by several stages, as kernels over flat CSR arrays.

Polygons are CSR-style: polygon f has the vertices ``vert[start[f]:start[f + 1]]`` of a
(V, >= 3) float64 array of points, in order. Here: Newell normals (of one polygon, of all,
and summed at the vertices), the unit plane and box of a polygon, its split by a plane, the
overlap of two convex xy projections, degeneracy, triangle fans, edge pairing, coincident
vertices and bounds.
"""
from __future__ import annotations

import numpy as np

from .scalars import bits_of, larger, smaller
from .sort import heap_sort
from ..runtime.blocks import ITEMS, over_items
from ..runtime.jit import inline_kernel, items_kernel, kernel
from ..tolerance import TOL

# ---- Newell normals -------------------------------------------------------------------------

@inline_kernel
def newell_normal(points, vert, s, e):
    """Newell's normal (nx, ny, nz) of the polygon ``vert[s:e]``: robust for any planar or
    nearly planar polygon, length twice its area, counter-clockwise turning about it."""
    nx = ny = nz = 0.0
    for k in range(s, e):
        a = vert[k]
        b = vert[k + 1] if k + 1 < e else vert[s]
        nx += (points[a, 1] - points[b, 1]) * (points[a, 2] + points[b, 2])
        ny += (points[a, 2] - points[b, 2]) * (points[a, 0] + points[b, 0])
        nz += (points[a, 0] - points[b, 0]) * (points[a, 1] + points[b, 1])
    return nx, ny, nz


@inline_kernel
def newell_normal_about(points, vert, s, e, centre, scale):
    """``newell_normal`` of the polygon ``vert[s:e]`` on its points moved by -centre and
    divided by ``scale`` (where Newell's sums lose least, and neither underflow nor
    overflow), each point moved once as it is read."""
    nx = ny = nz = 0.0
    v = vert[s]
    x0 = (points[v, 0] - centre[0]) / scale
    y0 = (points[v, 1] - centre[1]) / scale
    z0 = (points[v, 2] - centre[2]) / scale
    ax, ay, az = x0, y0, z0
    for k in range(s, e):
        if k + 1 < e:
            v = vert[k + 1]
            bx = (points[v, 0] - centre[0]) / scale
            by = (points[v, 1] - centre[1]) / scale
            bz = (points[v, 2] - centre[2]) / scale
        else:
            bx, by, bz = x0, y0, z0
        nx += (ay - by) * (az + bz)
        ny += (az - bz) * (ax + bx)
        nz += (ax - bx) * (ay + by)
        ax, ay, az = bx, by, bz
    return nx, ny, nz


@inline_kernel
def vertex_sum_and_box(points, vert, s, e):
    """Sum (cx, cy, cz) and bounding box (x0, x1, y0, y1, z0, z1) of the vertices
    ``vert[s:e]``: the centroid is the sum over e - s."""
    cx = cy = cz = 0.0
    x0 = y0 = z0 = np.inf
    x1 = y1 = z1 = -np.inf
    for k in range(s, e):
        v = vert[k]
        x, y, z = points[v, 0], points[v, 1], points[v, 2]
        cx += x
        cy += y
        cz += z
        x0 = smaller(x0, x)
        x1 = larger(x1, x)
        y0 = smaller(y0, y)
        y1 = larger(y1, y)
        z0 = smaller(z0, z)
        z1 = larger(z1, z)
    return cx, cy, cz, x0, x1, y0, y1, z0, z1


@kernel
def _newell(points, start, vert, out):
    for f in range(len(start) - 1):
        out[f, 0], out[f, 1], out[f, 2] = newell_normal(points, vert, start[f], start[f + 1])


def newell_normals(points: np.ndarray, start: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(F, 3) float64 Newell normals of CSR polygons; the length is twice the area."""
    out = np.empty((len(start) - 1, 3))
    _newell(np.ascontiguousarray(points[:, :3], dtype=np.float64), start, vert, out)
    return out


@kernel
def _vertex_normal_sums(points, start, vert, out):
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        nx, ny, nz = newell_normal(points, vert, s, e)
        for k in range(s, e):
            v = vert[k]
            out[v, 0] += nx
            out[v, 1] += ny
            out[v, 2] += nz


def vertex_normal_sums(points: np.ndarray, start: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(V, 3) float64: at each vertex the sum of the Newell normals of the faces around it,
    each twice its face's area (an area-weighted sum); zero for a vertex no face uses.

    points : (V, >= 3) float64, taken as they are (``normalised_points`` first keeps huge or
    tiny scenes from overflowing or underflowing); start : (F + 1,) int64; vert : (N,) int64.
    """
    pts = np.ascontiguousarray(np.asarray(points)[:, :3], dtype=np.float64)
    out = np.zeros((len(pts), 3))
    _vertex_normal_sums(pts, np.ascontiguousarray(start, dtype=np.int64),
                        np.ascontiguousarray(vert, dtype=np.int64), out)
    return out


def vertex_normals(points: np.ndarray, start: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(V, 3) float64 unit vertex normals for smooth shading: the area-weighted average of the
    Newell normals of the faces around each vertex, computed on ``normalised_points`` (the
    same directions, whatever the scene's scale); zero where there is none."""
    return unit_vectors(vertex_normal_sums(normalised_points(points), start, vert))


# ---- points and vectors ---------------------------------------------------------------------

def normalised_points(points: np.ndarray) -> np.ndarray:
    """(V, 3) points moved and scaled uniformly into [-1, 1]^3 (centre of the bounding box
    to the origin, largest extent to 2).

    Newell normals of these are those of the originals times a positive constant, and
    their products neither overflow for coordinates near 1e150 nor underflow for tiny ones.
    """
    pts = np.asarray(points, dtype=np.float64)[:, :3]
    if len(pts) == 0:
        return np.zeros((0, 3))
    centre, half = normalising_frame(pts.min(axis=0), pts.max(axis=0))
    return (pts - centre) / half


def normalising_frame(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre, half) of the box lo..hi: ``normalised_points`` moves points by -centre and
    divides them by half, its largest half-extent (1 for a box of no extent)."""
    half = float(np.max(hi - lo)) / 2.0
    return (lo + hi) / 2.0, half if half > 0 else 1.0


def unit_vectors(v: np.ndarray) -> np.ndarray:
    """(n, 3) rows scaled to unit length, zero rows left zero; no overflow or underflow
    whatever the rows' magnitude (each row is first divided by its largest component)."""
    v = np.asarray(v, dtype=np.float64)
    big = np.abs(v).max(axis=1, keepdims=True) if len(v) else np.zeros((0, 1))
    v = v / np.where(big > 0, big, 1.0)
    length = np.sqrt(np.einsum("ij,ij->i", v, v))[:, None]
    return v / np.where(length > 0, length, 1.0)


def power_of_two_extent(values: np.ndarray) -> float:
    """The power of two at or above the largest |value| (1 for an empty or all-zero set, or
    one with a value that is not finite). Dividing by it is exact, so a kernel can work at
    unit scale and its results be scaled back bit for bit."""
    m = float(np.abs(values).max()) if values.size else 0.0
    if not (m > 0.0 and np.isfinite(m)):
        return 1.0
    return float(2.0 ** np.ceil(np.log2(m)))


# ---- faces ----------------------------------------------------------------------------------

def degenerate_faces(points, start, vert) -> np.ndarray:
    """(F,) bool: faces with zero area (relative to the size of the whole point set) or a
    vertex repeated consecutively."""
    # twice the area over half the extent squared: a dimensionless number of order 1 for a
    # face as big as the scene
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :3])
    if len(pts) == 0:
        return np.ones(len(start) - 1, bool)
    return check_faces(pts, start, vert, pts.min(axis=0), pts.max(axis=0))[3]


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


@items_kernel
def _fan(start, vert, tri, poly, lo, hi):
    """The fans of polygons lo..hi-1 (a block of ``over_items``), from their first vertex."""
    # polygon f's triangles start at start[f] - 2 f: no prefix sums needed
    for f in range(lo, hi):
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
    over_items(_fan, len(start) - 1, start, vert, tri, poly)
    return tri, poly


@kernel
def _runs(order, q, out):
    cur = -1
    for i in range(len(order)):
        j = order[i]
        if i == 0 or q[j, 0] != q[order[i - 1], 0] or q[j, 1] != q[order[i - 1], 1] \
                or q[j, 2] != q[order[i - 1], 2]:
            cur += 1
        out[j] = cur


def merge_coincident(positions: np.ndarray,
                     decimals: int = TOL.coincident_decimals) -> np.ndarray:
    """(V,) int64 id per vertex, equal for vertices at the same position rounded to
    ``decimals`` decimals."""
    q = np.round(np.asarray(positions, np.float64), decimals) + 0.0  # -0.0 == 0.0
    order = np.lexsort((q[:, 2], q[:, 1], q[:, 0]))
    out = np.empty(len(q), np.int64)
    _runs(order, q, out)
    return out


@items_kernel
def _used_bounds(points, vert, lo, hi):
    """(x min, y min, z min, x max, y max, z max) of the points vert[lo:hi] (a block of
    ``over_items``; the caller combines the blocks')."""
    x0 = y0 = z0 = np.inf
    x1 = y1 = z1 = -np.inf
    for k in range(lo, hi):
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
    return x0, y0, z0, x1, y1, z1


def used_bounds(points: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(2, 3) min and max over the vertices that polygons use (the first 3 columns)."""
    if len(vert) == 0:
        return np.zeros((2, 3))
    blocks = np.array(over_items(_used_bounds, len(vert), np.ascontiguousarray(points),
                                 np.ascontiguousarray(vert)))
    return np.array([blocks[:, :3].min(axis=0), blocks[:, 3:].max(axis=0)])


# ---- planes, boxes and splits in a flat batch (the hidden-surface kernels) ------------------
#
# The hidden-surface kernels keep a batch as X (V, 4) positions (x, y, z, w), A (V, K)
# attributes, S (P + 1,) CSR offsets, PV (N,) vertex indices and F (P,) face ids, and one
# row of a (P, PLANE_BOX_WIDTH) float64 table per polygon: its unit plane, then its box.

PLANE_A, PLANE_B, PLANE_C, PLANE_D, XMIN, XMAX, YMIN, YMAX, ZMIN, ZMAX = range(10)
PLANE_BOX_WIDTH = 10


@kernel
def plane_box(X, S, PV, f, out):
    """Unit Newell plane a x + b y + c z + d = 0 through the centroid of polygon f's vertices,
    and its bounding box, into ``out[:PLANE_BOX_WIDTH]``; returns twice the polygon's area
    (0: no plane, the normal is left zero)."""
    s, e = S[f], S[f + 1]
    nx, ny, nz = newell_normal(X, PV, s, e)
    cx, cy, cz, x0, x1, y0, y1, z0, z1 = vertex_sum_and_box(X, PV, s, e)
    out[XMIN], out[XMAX], out[YMIN], out[YMAX], out[ZMIN], out[ZMAX] = x0, x1, y0, y1, z0, z1
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        nx, ny, nz = nx / length, ny / length, nz / length
    out[PLANE_A], out[PLANE_B], out[PLANE_C] = nx, ny, nz
    out[PLANE_D] = -(nx * cx + ny * cy + nz * cz) / larger(e - s, 1)
    return length


@inline_kernel
def edge_cut(X, va, vb, di, dj):
    """Where a plane crosses the edge from vertex va to vb, at signed distances di and dj
    of opposite signs: (t, u, w), t the parameter of the position, u that of the
    attributes (the projective weight of the last column, clip w, so that they stay
    perspective-correct; u = t in world space, where w = 1) and w the new vertex's w."""
    t = di / (di - dj)
    wa, wb = X[va, 3], X[vb, 3]
    if wa > 0.0 and wb > 0.0:
        inv_w = (1.0 - t) / wa + t / wb
        return t, (t / wb) / inv_w, 1.0 / inv_w
    return t, t, wa + t * (wb - wa)


@kernel
def split_by_plane(batch, f, plane, eps, nv, npoly, scratch):
    """Cut convex polygon f of the batch (X, A, S, PV, F) by the plane (a, b, c, d)
    (Fig. 10.25).

    Appends the piece above the plane as polygon ``npoly`` and the piece below it as
    ``npoly + 1``, each keeping f's orientation and face id; vertices within eps of the plane
    belong to both pieces, and a crossing edge (ends farther than eps on opposite sides) gets
    one new vertex, row ``nv`` on, shared by both. Capacity for 2 more vertices, 2 polygons
    and 2 m + 4 indices must be there (``arrays.room_for_pieces``), and the scratch arrays
    (dist, cut), (m,) float64 and int64. Returns the new vertex count. Positions are
    interpolated linearly in the batch's space, attributes with the projective weight of the
    last column (clip w), which is 1 in world space.
    """
    X, A, S, PV, F = batch
    a, b, c, d = plane
    dist, cut = scratch
    s, e = S[f], S[f + 1]
    m = e - s
    K = A.shape[1]
    for i in range(m):
        v = PV[s + i]
        dist[i] = a * X[v, 0] + b * X[v, 1] + c * X[v, 2] + d
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        di, dj = dist[i], dist[j]
        cut[i] = -1
        if (di > eps and dj < -eps) or (di < -eps and dj > eps):
            va, vb = PV[s + i], PV[s + j]
            t, u, w = edge_cut(X, va, vb, di, dj)
            for k in range(3):
                X[nv, k] = X[va, k] + t * (X[vb, k] - X[va, k])
            X[nv, 3] = w
            for k in range(K):
                A[nv, k] = A[va, k] + u * (A[vb, k] - A[va, k])
            cut[i] = nv
            nv += 1
    out = S[npoly]
    for piece in range(2):
        # above: the vertices at >= -eps; below (side -1): those at <= eps
        side = 1.0 if piece == 0 else -1.0
        for i in range(m):
            if side * dist[i] >= -eps:
                PV[out] = PV[s + i]
                out += 1
            if cut[i] >= 0:
                PV[out] = cut[i]
                out += 1
        S[npoly + piece + 1] = out
    F[npoly] = F[f]
    F[npoly + 1] = F[f]
    return nv


@kernel
def overlap_xy(X, S, PV, p, q, eps):
    """Whether the xy projections of convex polygons p and q overlap (separating axes).

    Projections that only touch, or whose common part is no wider than eps, do not overlap;
    a polygon seen edge-on projects to a segment and overlaps nothing.
    """
    for r in range(2):
        f = p if r == 0 else q
        s, e = S[f], S[f + 1]
        for k in range(s, e):
            v0 = PV[k]
            v1 = PV[k + 1] if k + 1 < e else PV[s]
            ex = X[v1, 0] - X[v0, 0]
            ey = X[v1, 1] - X[v0, 1]
            length = np.sqrt(ex * ex + ey * ey)
            # a zero (or subnormal) edge has no direction to test along: 0 / 0
            if length <= 1e-300:
                continue
            ax, ay = -ey / length, ex / length
            lo1 = lo2 = np.inf
            hi1 = hi2 = -np.inf
            for kk in range(S[p], S[p + 1]):
                v = PV[kk]
                t = ax * X[v, 0] + ay * X[v, 1]
                lo1 = smaller(lo1, t)
                hi1 = larger(hi1, t)
            for kk in range(S[q], S[q + 1]):
                v = PV[kk]
                t = ax * X[v, 0] + ay * X[v, 1]
                lo2 = smaller(lo2, t)
                hi2 = larger(hi2, t)
            if hi1 <= lo2 + eps or hi2 <= lo1 + eps:
                return False
    return True


# ---- whole-scene checks (``scene.make_scene``), one pass each over flat arrays -------------

#: the chunks a box of points is folded over (``point_box``): the same eight for a loader
#: that folds its points into the box as it writes them (``load/gltf.py``), so that the two
#: boxes agree to the bit, the sign of a zero bound included
BOX_CHUNKS = 8


@items_kernel
def _point_ranges(points, lo, hi, bad, first, last):
    """Rows first..last-1 of lo, hi: the boxes of those chunks of the (V, 3) points (chunk c
    of ``lo.shape[0]``); bad[c]: the chunk's first point with a coordinate that is not
    finite, or -1 (the caller combines the chunks)."""
    n_points = points.shape[0]
    step = (n_points + lo.shape[0] - 1) // lo.shape[0]
    for c in range(first, last):
        # the bounds kept as numbers and written once: chunks' rows share cache lines, and
        # a store per point from each thread would pass those lines between the cores
        first_bad = np.int64(-1)
        lo0, lo1, lo2 = np.inf, np.inf, np.inf
        hi0, hi1, hi2 = -np.inf, -np.inf, -np.inf
        c0 = np.int64(c)
        for v in range(c0 * step, smaller((c0 + 1) * step, n_points)):
            x, y, z = points[v, 0], points[v, 1], points[v, 2]
            fx, fy, fz = np.isfinite(x), np.isfinite(y), np.isfinite(z)
            if fx:
                lo0, hi0 = smaller(lo0, x), larger(hi0, x)
            if fy:
                lo1, hi1 = smaller(lo1, y), larger(hi1, y)
            if fz:
                lo2, hi2 = smaller(lo2, z), larger(hi2, z)
            if first_bad < 0 and not (fx and fy and fz):
                first_bad = v
        lo[c, 0], lo[c, 1], lo[c, 2] = lo0, lo1, lo2
        hi[c, 0], hi[c, 1], hi[c, 2] = hi0, hi1, hi2
        bad[c] = first_bad


def box_chunks():
    """(lo, hi, bad): the (BOX_CHUNKS, 3) bounds and (BOX_CHUNKS,) first non-finite points
    of an empty box's chunks, for a kernel that folds points into them in order (the first
    row of chunk c of V points is c * ceil(V / BOX_CHUNKS), as ``point_box`` splits them)."""
    lo = np.full((BOX_CHUNKS, 3), np.inf)
    return lo, -lo, np.full(BOX_CHUNKS, -1, np.int64)


def combined_box(lo: np.ndarray, hi: np.ndarray, bad: np.ndarray):
    """``point_box``'s answer from the chunks' bounds and first non-finite points."""
    found = bad[bad >= 0]
    return lo.min(axis=0), hi.max(axis=0), int(found.min()) if len(found) else -1


def point_box(points: np.ndarray):
    """((3,) min, (3,) max, first non-finite point or -1) of (V, 3) float64 points, in one
    pass (the box of the finite coordinates)."""
    lo, hi = np.empty((BOX_CHUNKS, 3)), np.empty((BOX_CHUNKS, 3))
    bad = np.empty(BOX_CHUNKS, np.int64)
    # a block of chunks (one for a small set: no dispatch); the chunks, not the blocks,
    # decide the order the bounds are folded in
    over_items(_point_ranges, BOX_CHUNKS, points, lo, hi, bad,
               min_block=1 if len(points) > ITEMS else BOX_CHUNKS)
    return combined_box(lo, hi, bad)


#: the starting values of the kernels' smallest and largest index (constants in their code)
INT64_MAX = np.int64(np.iinfo(np.int64).max)
INT64_MIN = np.int64(np.iinfo(np.int64).min)


@inline_kernel
def degenerate_triangle(points, a, b, d, per_area_unit, min_area2):
    """Whether the triangle of points a, b, d is degenerate: a corner repeated, or twice its
    area times ``per_area_unit`` at most ``min_area2``; False when a corner is not a row of
    ``points`` (its caller refuses the scene for that). Twice the area is the length of the
    cross product of two sides, which needs no centre (differences of points) and a third
    of Newell's products; it is scaled to area units before squaring, where the square of a
    tiny scene's area would underflow."""
    n = np.uint64(points.shape[0])
    # unsigned: one comparison each (a negative index is a huge unsigned one), and rows
    # read without the wrap-around a signed index would need
    i, j, k = np.uint64(a), np.uint64(b), np.uint64(d)
    if not ((i < n) & (j < n) & (k < n)):
        return False
    if (i == j) | (j == k) | (k == i):
        return True
    ux, uy = points[j, 0] - points[i, 0], points[j, 1] - points[i, 1]
    wx, wy = points[k, 0] - points[i, 0], points[k, 1] - points[i, 1]
    nz = (ux * wy - uy * wx) * per_area_unit
    limit = min_area2 * min_area2
    # the z component alone decides most faces: the sum of the three squares below is at
    # least its square (a sum of non-negative numbers never rounds below one of them, and
    # a NaN fails the comparison), so the answer is the one the whole sum gives
    if nz * nz > limit:
        return False
    uz, wz = points[j, 2] - points[i, 2], points[k, 2] - points[i, 2]
    nx = (uy * wz - uz * wy) * per_area_unit
    ny = (uz * wx - ux * wz) * per_area_unit
    return nx * nx + ny * ny + nz * nz <= limit


@items_kernel
def _check_faces(points, centre, per_area_unit, min_area2, start, vert, bad, lo, hi):
    """One pass over CSR faces lo..hi-1 (a block of ``over_items``): (the smallest vertex
    index, the largest, the smallest face size) of the block. ``bad[f]``: face f is
    degenerate, twice its area (Newell, on the points moved by -centre) times
    ``per_area_unit`` at most ``min_area2`` or a vertex repeated next to itself; False for a
    face whose offsets leave ``vert`` or whose indices leave the points (the caller refuses
    those first). A triangle is tested by ``degenerate_triangle``: Newell's vector with
    fewer roundings."""
    n_points = points.shape[0]
    c = (centre[0], centre[1], centre[2])
    lo_index = INT64_MAX
    hi_index = INT64_MIN
    smallest = INT64_MAX
    for f in range(lo, hi):
        s, e = start[f], start[f + 1]
        smallest = smaller(smallest, e - s)
        bad[f] = False
        if s < 0 or e > len(vert) or e <= s:
            continue
        if e - s == 3:
            a, b, d = vert[s], vert[s + 1], vert[s + 2]
            lo_index = smaller(lo_index, a, b, d)
            hi_index = larger(hi_index, a, b, d)
            bad[f] = degenerate_triangle(points, a, b, d, per_area_unit, min_area2)
            continue
        inside = True
        for k in range(s, e):
            v = vert[k]
            lo_index = smaller(lo_index, v)
            hi_index = larger(hi_index, v)
            inside &= (v >= 0) & (v < n_points)
        if not inside:
            continue
        repeated = False
        for k in range(s, e):
            repeated |= vert[k] == (vert[k + 1] if k + 1 < e else vert[s])
        nx, ny, nz = newell_normal_about(points, vert, s, e, c, 1.0)
        # in area units before squaring: the square of a tiny scene's area would underflow
        nx, ny, nz = nx * per_area_unit, ny * per_area_unit, nz * per_area_unit
        bad[f] = repeated or nx * nx + ny * ny + nz * nz <= min_area2 * min_area2
    return lo_index, hi_index, smallest


@items_kernel
def _check_triangles(points, per_area_unit, min_area2, vert, bad, lo, hi):
    """``_check_faces`` of the triangles lo..hi-1, triangle f the corners
    ``vert[3f:3f + 3]``: the same answers without reading offsets or sizes, nor asking of
    each face whether it is one; (the smallest vertex index, the largest) of the block."""
    lo_index = INT64_MAX
    hi_index = INT64_MIN
    three = np.uintp(3)
    for f in range(lo, hi):
        a, b, d = vert[three * f], vert[three * f + np.uintp(1)], vert[three * f + np.uintp(2)]
        lo_index = smaller(lo_index, smaller(a, smaller(b, d)))
        hi_index = larger(hi_index, larger(a, larger(b, d)))
        bad[f] = degenerate_triangle(points, a, b, d, per_area_unit, min_area2)
    return lo_index, hi_index


def area_unit_factor(n_points: int, lo: np.ndarray, hi: np.ndarray) -> float:
    """What ``check_faces`` multiplies twice a face's area by: one over half the box's
    extent squared (a scene of no extent, or none of its points, takes 1)."""
    half = float(np.max(hi - lo)) / 2.0 if n_points else 0.0
    half = half if half > 0 else 1.0
    # a scene too small or too large for areas (make_scene refuses it after these checks)
    # has its square underflow or overflow: its flags are then meaningless, not an error
    area_unit = half * half
    return 1.0 / area_unit if area_unit > 0 else np.inf


def check_faces(points: np.ndarray, start: np.ndarray, vert: np.ndarray, lo: np.ndarray,
                hi: np.ndarray, triangles: bool = False):
    """(smallest vertex index, largest vertex index, smallest face size, (F,) bool
    degenerate faces) of CSR polygons over (V, 3) float64 points whose box ``lo``, ``hi`` is
    known (``point_box``), in one pass over the faces and no copy of the points.

    The faces' areas are taken about the box's centre (where Newell's sums lose least) in
    units of half the extent squared (``area_unit_factor``), which is the test on
    ``normalised_points`` up to rounding; coordinates within +-MAX_COORDINATE and extents
    above MIN_EXTENT (``scene.make_scene``) keep the products in range. The degenerate flags
    hold only for faces whose offsets and indices are in range: a caller refuses the others
    first. ``triangles``: the faces are the triangles ``vert[3f:3f + 3]``, whatever
    ``start`` says (it is not read).
    """
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    per_area_unit = area_unit_factor(len(points), lo, hi)
    vert = np.ascontiguousarray(vert, dtype=np.int64)
    if triangles:
        bad = np.empty(len(vert) // 3, np.bool_)
        blocks = over_items(_check_triangles, len(bad), points, per_area_unit,
                            TOL.degenerate_area, vert, bad)
        smallest = 3 if len(bad) else np.iinfo(np.int64).max
        return min(b[0] for b in blocks), max(b[1] for b in blocks), smallest, bad
    bad = np.empty(len(start) - 1, np.bool_)
    blocks = over_items(_check_faces, len(bad), points, np.asarray((lo + hi) / 2.0, np.float64),
                        per_area_unit, TOL.degenerate_area,
                        np.ascontiguousarray(start, dtype=np.int64), vert, bad)
    return (min(b[0] for b in blocks), max(b[1] for b in blocks), min(b[2] for b in blocks),
            bad)


@items_kernel
def _unit_newell(points, centre, half, start, vert, unit, plane, lo, hi):
    """Unit Newell normal of each face lo..hi-1 (a block of ``over_items``; zero for a
    degenerate one) of the points moved by -centre and divided by ``half``
    (``normalised_points`` without its copy), scaled as ``unit_vectors`` scales: by the
    largest component first, so that nothing underflows. When ``plane`` has rows, row f is
    also face f's plane through its centre: the unit normal n and n . c, c the mean of its
    vertices (summed in order, then divided, as ``face_centroids`` takes it)."""
    # the centre as three numbers: read once, not again after each row written
    c = (centre[0], centre[1], centre[2])
    planes = plane.shape[0] > 0
    for f in range(lo, hi):
        s, e = start[f], start[f + 1]
        nx, ny, nz = newell_normal_about(points, vert, s, e, c, half)
        big = larger(abs(nx), abs(ny), abs(nz))
        if big > 0.0:
            nx, ny, nz = nx / big, ny / big, nz / big
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            nx, ny, nz = nx / length, ny / length, nz / length
        unit[f, 0], unit[f, 1], unit[f, 2] = nx, ny, nz
        if planes:
            v = vert[s]
            cx, cy, cz = points[v, 0], points[v, 1], points[v, 2]
            for k in range(s + 1, e):
                v = vert[k]
                cx += points[v, 0]
                cy += points[v, 1]
                cz += points[v, 2]
            cx, cy, cz = cx / (e - s), cy / (e - s), cz / (e - s)
            plane[f, 0], plane[f, 1], plane[f, 2] = nx, ny, nz
            plane[f, 3] = nx * cx + ny * cy + nz * cz


def face_normals_and_planes(points: np.ndarray, start: np.ndarray, vert: np.ndarray,
                            box=None, planes: bool = True):
    """((F, 3) float64 unit Newell normals of CSR polygons (zero for a degenerate one),
    (F, 4) float64 their planes through the faces' centres, ``plane[f, :3] . x =
    plane[f, 3]``, or None without ``planes``), in one pass: the normals are the numbers of
    ``unit_vectors(newell_normals(...))`` on ``normalised_points``, normalising each point
    as it is read. ``box``: the (lo, hi) of ``point_box(points)`` when it is known."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64)[:, :3])
    n = len(start) - 1
    unit = np.empty((n, 3))
    plane = np.empty((n if planes else 0, 4))
    if len(pts) == 0:
        unit[:] = 0.0
        plane[:] = 0.0
        return unit, plane if planes else None
    centre, half = normalising_frame(*(box if box is not None else point_box(pts)[:2]))
    over_items(_unit_newell, n, pts, centre, half, np.ascontiguousarray(start, dtype=np.int64),
               np.ascontiguousarray(vert, dtype=np.int64), unit, plane)
    return unit, plane if planes else None


def unit_face_normals(points: np.ndarray, start: np.ndarray, vert: np.ndarray,
                      box=None) -> np.ndarray:
    """(F, 3) float64 unit Newell normals of CSR polygons (``face_normals_and_planes``)."""
    return face_normals_and_planes(points, start, vert, box, planes=False)[0]


# ---- closed and oriented (``scene.is_closed_oriented``) ------------------------------------

#: a vertex with more edges than this has them sorted, and the way back binary-searched;
#: below it a scan of the few edges is quicker than either
SCAN_DEGREE = 16


@kernel
def _out_edges(start, vert, ids, n_ids, offset, target):
    """The directed edges a -> b of every polygon (vertices mapped through ``ids``, or taken
    as they are when ``ids`` is empty), grouped by a: ``target[offset[a]:offset[a + 1]]``
    (a counting sort). False, before grouping, when an edge is a loop (a == b), which a
    closed oriented surface does not allow, or when an id is outside 0..n_ids-1 (a caller's
    bound that was wrong). Each corner starts one edge and ends one, so every vertex starts
    as many edges as it ends: that needs no count."""
    identity = len(ids) == 0
    for k in range(n_ids + 1):
        offset[k] = 0
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        for k in range(s, e):
            j = k + 1 if k + 1 < e else s
            a = vert[k] if identity else ids[vert[k]]
            b = vert[j] if identity else ids[vert[j]]
            if a == b or a < 0 or b < 0 or a >= n_ids or b >= n_ids:
                return False  # a loop, or an id beyond the bound it was given
            offset[a + 1] += 1
    for a in range(n_ids):
        offset[a + 1] += offset[a]
    # offset[a] is group a's next place while it fills, its end once filled: moved up by one
    # afterwards, it is where each group starts again (no copy of it to fill from)
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        for k in range(s, e):
            j = k + 1 if k + 1 < e else s
            a = vert[k] if identity else ids[vert[k]]
            target[offset[a]] = vert[j] if identity else ids[vert[j]]
            offset[a] += 1
    for a in range(n_ids, 0, -1):
        offset[a] = offset[a - 1]
    offset[0] = 0
    return True


@inline_kernel
def _count_in(target, s, e, value):
    """How often ``value`` is among ``target[s:e]`` (sorted when longer than SCAN_DEGREE)."""
    if e - s <= SCAN_DEGREE:
        n = 0
        for j in range(s, e):
            n += target[j] == value
        return n
    lo, hi = s, e
    while lo < hi:  # the first place not below value
        mid = (lo + hi) >> 1
        if target[mid] < value:
            lo = mid + 1
        else:
            hi = mid
    hi = lo
    while hi < e and target[hi] == value:
        hi += 1
    return hi - lo


@items_kernel
def _sort_long_groups(offset, target, lo, hi):
    """The groups of vertices lo..hi-1 (a block of ``over_items``) longer than SCAN_DEGREE
    sorted in place, for ``_count_in`` to search."""
    for a in range(lo, hi):
        s, e = offset[a], offset[a + 1]
        if e - s > SCAN_DEGREE:
            heap_sort(target, s, e)


@items_kernel
def _each_edge_once_each_way(offset, target, lo, hi):
    """Every edge a -> b from the vertices lo..hi-1 (a block of ``over_items``, once every
    long group is sorted) has exactly one edge b -> a.

    That every edge appears once is implied, so it is not counted: an edge a -> b listed k
    times leaves its way back b -> a, if there is one, with k edges a -> b to count."""
    for a in range(lo, hi):
        s, e = offset[a], offset[a + 1]
        for i in range(s, e):
            b = target[i]
            if _count_in(target, offset[b], offset[b + 1], np.int64(a)) != 1:
                return False
    return True


def edges_paired(start: np.ndarray, vert: np.ndarray, ids: np.ndarray | None = None,
                 n_ids: int | None = None) -> bool:
    """Every edge (after mapping vertices through ``ids``, (V,) int64 in 0..n-1; the vertices
    themselves when None) used exactly once in each direction, the closed-mesh test, in
    linear time (the edges grouped by their first vertex rather than sorted). ``n_ids``: a
    bound on the ids (the number of vertices), found when not given."""
    ids = np.zeros(0, np.int64) if ids is None else np.ascontiguousarray(ids, dtype=np.int64)
    if n_ids is None:
        named = ids if len(ids) else vert
        n_ids = int(named.max()) + 1 if len(named) else 0
    offset = np.empty(n_ids + 1, np.int64)
    # the grouped ends are vertex ids: four bytes each while they fit, half the traffic
    target = np.empty(len(vert), np.int32 if n_ids < 2 ** 31 else np.int64)
    if not _out_edges(start, vert, ids, n_ids, offset, target):
        return False
    # every long group is sorted before any block reads it
    over_items(_sort_long_groups, n_ids, offset, target)
    return all(over_items(_each_edge_once_each_way, n_ids, offset, target))


@items_kernel
def _hash_rounded(points, scale, table, here, out):
    """Id of every row of ``points`` (V, 3), equal for rows equal once rounded to
    1/``scale`` (numpy's ``round``: rint(x * scale) / scale, with -0.0 taken as 0.0),
    numbered in order of first appearance (open addressing on the rounded values' bit
    patterns, linear probing). ``here``: a (3,) float64 scratch row."""
    mask = len(table) - 1
    for k in range(len(table)):
        table[k] = -1
    n = 0
    for v in range(points.shape[0]):
        h = np.uint64(14695981039346656037)
        for j in range(3):
            here[j] = np.rint(points[v, j] * scale) / scale + 0.0
            h = (h ^ bits_of(here[j])) * np.uint64(1099511628211)
        h ^= h >> np.uint64(29)
        slot = np.int64(h & np.uint64(mask))
        while True:
            u = table[slot]
            if u < 0:
                table[slot] = v
                out[v] = n
                n += 1
                break
            same = True
            for j in range(3):
                if np.rint(points[u, j] * scale) / scale + 0.0 != here[j]:
                    same = False
            if same:
                out[v] = out[u]
                break
            slot = (slot + 1) & mask
    return n


def coincident_ids(positions: np.ndarray,
                   decimals: int = TOL.coincident_decimals) -> tuple[np.ndarray, int]:
    """((V,) int64 id per vertex, number of ids): vertices at the same position rounded to
    ``decimals`` decimals share one id, as with ``merge_coincident``, found by hashing in
    linear time (ids in order of first appearance, not of position)."""
    points = np.ascontiguousarray(np.asarray(positions, np.float64).reshape(-1, 3))
    size = 1 << max(4, int(2 * len(points)).bit_length())
    out = np.empty(len(points), np.int64)
    # the table holds vertex numbers: four bytes each while they fit, half the cache lines
    table = np.empty(size, np.int32 if len(points) < 2 ** 31 else np.int64)
    n = _hash_rounded(points, 10.0 ** decimals, table, np.empty(3), out)
    return out, int(n)


# ---- per-face and per-corner tables of a scene ---------------------------------------------

@items_kernel
def _centroids(points, start, vert, out, lo, hi):
    """Polygons lo..hi-1 (a block of ``over_items``): the mean of their vertices."""
    for f in range(lo, hi):
        s, e = start[f], start[f + 1]
        for j in range(3):
            # summed in order, then divided: the same numbers on every machine and thread count
            c = points[vert[s], j]
            for k in range(s + 1, e):
                c += points[vert[k], j]
            out[f, j] = c / (e - s)


def face_centroids(points: np.ndarray, start: np.ndarray, vert: np.ndarray) -> np.ndarray:
    """(F, 3) float64 mean of each polygon's vertices."""
    out = np.empty((len(start) - 1, 3))
    over_items(_centroids, len(out),
               np.ascontiguousarray(np.asarray(points)[:, :3], dtype=np.float64),
               np.ascontiguousarray(start, dtype=np.int64),
               np.ascontiguousarray(vert, dtype=np.int64), out)
    return out


@items_kernel
def _corner_faces(start, out, lo, hi):
    """Polygons lo..hi-1 (a block of ``over_items``): each corner's polygon."""
    for f in range(lo, hi):
        for k in range(start[f], start[f + 1]):
            out[k] = f


def corner_faces(start: np.ndarray) -> np.ndarray:
    """(N,) int64 polygon of each corner (each entry of the vertex list) of CSR polygons."""
    start = np.ascontiguousarray(start, dtype=np.int64)
    out = np.empty(int(start[-1] - start[0]) if len(start) else 0, np.int64)
    if len(start) > 1 and start[0] == 0:
        over_items(_corner_faces, len(start) - 1, start, out)
    else:
        out[:] = np.repeat(np.arange(len(start) - 1), np.diff(start))
    return out
