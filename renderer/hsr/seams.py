"""Closing the seams that splitting opens: T-junctions (§10.3.5, Fig. 10.25).

A polygon cut by a plane gets a new vertex on each edge the plane crosses. A neighbour that
shares that edge but is not cut keeps it whole, so the new vertex lies in the middle of the
neighbour's edge: a T-junction. Projected and snapped to the pixel grid, the piece's two
edges and the neighbour's one no longer run along exactly the same line, and pixels along
the seam are covered by neither polygon (or by both): they show what lies behind, which the
z-buffer of the unsplit surface never does. Inserting every such vertex into each edge it
lies on makes the seam one shared chain of identical vertices again, so the rasteriser's fill
rule covers each of its pixels exactly once.

The vertices that can cause a T-junction are those the splits made (rows ``first_new`` on);
a hashed uniform grid over them, its cells about a typical edge long, finds for each polygon
edge the few near enough to test. An
inserted vertex copies x, y and z of the vertex it matches bit for bit (both sides of the
seam then project to the same pixel coordinates) and takes its clip w and attributes from
its own polygon's edge at that point, interpolated with the projective weight of w as
``geometry.split_by_plane`` does: a seam between faces of different colours or texture
coordinates keeps each side's.
"""
from __future__ import annotations

import numpy as np

from ..kernels.arrays import grow_floats, grow_ints
from ..kernels.scalars import larger, smaller
from ..runtime.jit import inline_kernel, kernel

# an edge whose box covers more grid cells than this is walked cell block by cell block
_BOX_CELLS = 64
# the grid's cells are hashed into a table of about this many slots per new vertex
_SLOTS_PER_VERTEX = 2


@inline_kernel
def _slot(i, j, k, mask):
    """The hash-table slot of grid cell (i, j, k)."""
    return ((i * 73856093) ^ (j * 19349663) ^ (k * 83492791)) & mask


@inline_kernel
def _cell(x, lo, h):
    """The grid coordinate of x (cells of side h from lo; below lo counts as cell 0)."""
    return larger(int((x - lo) / h), 0)


@inline_kernel
def _vertex_slot(X, w, lo, h, mask):
    """The hash-table slot of the grid cell vertex row w falls in."""
    return _slot(_cell(X[w, 0], lo[0], h), _cell(X[w, 1], lo[1], h), _cell(X[w, 2], lo[2], h),
                 mask)


@kernel
def _grid_of_new(X, first_new, nv, h):
    """The new vertices bucketed by the grid cell of side h they fall in, the cells hashed
    into a table (CSR ``slot_start``, ``slot_vertex``): a slot may hold the vertices of
    several cells, which only costs tests. Returns the grid's origin, the table's mask and
    the two arrays."""
    lo = np.empty(3)
    for c in range(3):
        lo[c] = np.inf
    for w in range(first_new, nv):
        for c in range(3):
            lo[c] = smaller(lo[c], X[w, c])
    n_new = nv - first_new
    size = 1
    while size < _SLOTS_PER_VERTEX * n_new:
        size *= 2
    mask = size - 1
    count = np.zeros(size + 1, np.int64)
    for w in range(first_new, nv):
        count[_vertex_slot(X, w, lo, h, mask) + 1] += 1
    slot_start = np.cumsum(count)
    fill = slot_start[:-1].copy()
    slot_vertex = np.empty(n_new, np.int64)
    for w in range(first_new, nv):
        q = _vertex_slot(X, w, lo, h, mask)
        slot_vertex[fill[q]] = w
        fill[q] += 1
    return lo, mask, slot_start, slot_vertex


@inline_kernel
def _on_edge(X, u, v, w, eps):
    """The parameter t in (0, 1) at which vertex w lies on the segment from u to v, farther
    than eps from both ends and within eps of the segment, else -1."""
    ex, ey, ez = X[v, 0] - X[u, 0], X[v, 1] - X[u, 1], X[v, 2] - X[u, 2]
    dx, dy, dz = X[w, 0] - X[u, 0], X[w, 1] - X[u, 1], X[w, 2] - X[u, 2]
    length2 = ex * ex + ey * ey + ez * ez
    if length2 <= 0.0:
        return -1.0
    t = (dx * ex + dy * ey + dz * ez) / length2
    length = np.sqrt(length2)
    if t * length <= eps or (1.0 - t) * length <= eps:
        return -1.0
    rx, ry, rz = dx - t * ex, dy - t * ey, dz - t * ez
    if rx * rx + ry * ry + rz * rz > eps * eps:
        return -1.0
    return t


@kernel
def _find(X, S, PV, first_new, nv, eps, h):
    """Every (polygon, edge, t, vertex) where a new vertex lies inside a polygon's edge, in
    polygon and edge order. Returns the four arrays and their length."""
    lo, mask, slot_start, slot_vertex = _grid_of_new(X, first_new, nv, h)
    stamp = np.full(nv - first_new, -1, np.int64)
    hit_poly = np.empty(16, np.int64)
    hit_edge = np.empty(16, np.int64)
    hit_t = np.empty(16)
    hit_vertex = np.empty(16, np.int64)
    n_hits = 0
    edge_id = 0
    for p in range(len(S) - 1):
        s, e = S[p], S[p + 1]
        m = e - s
        for k in range(m):
            u = PV[s + k]
            v = PV[s + (k + 1) % m]
            edge_id += 1
            # the cells the edge's box (grown by eps) covers, or for a long edge the blocks
            # of cells around points along it a cell apart
            i0 = _cell(smaller(X[u, 0], X[v, 0]) - eps, lo[0], h)
            i1 = _cell(larger(X[u, 0], X[v, 0]) + eps, lo[0], h)
            j0 = _cell(smaller(X[u, 1], X[v, 1]) - eps, lo[1], h)
            j1 = _cell(larger(X[u, 1], X[v, 1]) + eps, lo[1], h)
            k0 = _cell(smaller(X[u, 2], X[v, 2]) - eps, lo[2], h)
            k1 = _cell(larger(X[u, 2], X[v, 2]) + eps, lo[2], h)
            steps = 0
            if (i1 - i0 + 1) * (j1 - j0 + 1) * (k1 - k0 + 1) > _BOX_CELLS:
                steps = larger(i1 - i0, j1 - j0, k1 - k0) + 1
            for step in range(steps + 1):
                if steps > 0:
                    f = step / steps
                    ci = _cell(X[u, 0] + f * (X[v, 0] - X[u, 0]), lo[0], h)
                    cj = _cell(X[u, 1] + f * (X[v, 1] - X[u, 1]), lo[1], h)
                    ck = _cell(X[u, 2] + f * (X[v, 2] - X[u, 2]), lo[2], h)
                    a0, a1, b0, b1, c0, c1 = ci - 1, ci + 1, cj - 1, cj + 1, ck - 1, ck + 1
                else:
                    a0, a1, b0, b1, c0, c1 = i0, i1, j0, j1, k0, k1
                for ck in range(larger(c0, 0), c1 + 1):
                    for cj in range(larger(b0, 0), b1 + 1):
                        for ci in range(larger(a0, 0), a1 + 1):
                            q0 = _slot(ci, cj, ck, mask)
                            for q in range(slot_start[q0], slot_start[q0 + 1]):
                                w = slot_vertex[q]
                                if stamp[w - first_new] == edge_id or w == u or w == v:
                                    continue
                                stamp[w - first_new] = edge_id
                                t = _on_edge(X, u, v, w, eps)
                                if t < 0.0:
                                    continue
                                hit_poly = grow_ints(hit_poly, n_hits + 1)
                                hit_edge = grow_ints(hit_edge, n_hits + 1)
                                hit_t = grow_floats(hit_t, n_hits + 1)
                                hit_vertex = grow_ints(hit_vertex, n_hits + 1)
                                hit_poly[n_hits] = p
                                hit_edge[n_hits] = k
                                hit_t[n_hits] = t
                                hit_vertex[n_hits] = w
                                n_hits += 1
    return hit_poly, hit_edge, hit_t, hit_vertex, n_hits


@kernel
def _insert(X, A, S, PV, nv, hit_poly, hit_edge, hit_t, hit_vertex, n_hits, eps):
    """The batch with the hits inserted into their edges, in order of t along each edge;
    each inserted vertex a new row (position copied, attributes of its own edge). Returns
    the arrays, the number of vertices inserted, and for each the two vertices of its edge
    and the weight its attributes were interpolated with."""
    K = A.shape[1]
    n_poly = len(S) - 1
    X2 = np.empty((nv + n_hits, X.shape[1]))
    A2 = np.empty((nv + n_hits, K))
    parent = np.empty((n_hits, 2), np.int64)
    weight = np.empty(n_hits)
    X2[:nv] = X[:nv]
    A2[:nv] = A[:nv]
    S2 = np.empty(n_poly + 1, np.int64)
    PV2 = np.empty(S[n_poly] + n_hits, np.int64)
    # hits come in polygon and edge order; sort each edge's run by t
    r = 0
    while r < n_hits:
        r_end = r + 1
        while r_end < n_hits and hit_poly[r_end] == hit_poly[r] and \
                hit_edge[r_end] == hit_edge[r]:
            r_end += 1
        for a in range(r + 1, r_end):
            ta, wa = hit_t[a], hit_vertex[a]
            b = a - 1
            while b >= r and hit_t[b] > ta:
                hit_t[b + 1] = hit_t[b]
                hit_vertex[b + 1] = hit_vertex[b]
                b -= 1
            hit_t[b + 1] = ta
            hit_vertex[b + 1] = wa
        r = r_end
    out = 0
    r = 0
    row = nv
    for p in range(n_poly):
        S2[p] = out
        s, e = S[p], S[p + 1]
        m = e - s
        for k in range(m):
            u = PV[s + k]
            PV2[out] = u
            out += 1
            v = PV[s + (k + 1) % m]
            length = np.sqrt((X[v, 0] - X[u, 0]) ** 2 + (X[v, 1] - X[u, 1]) ** 2
                             + (X[v, 2] - X[u, 2]) ** 2)
            t_last = -1.0
            while r < n_hits and hit_poly[r] == p and hit_edge[r] == k:
                t = hit_t[r]
                w = hit_vertex[r]
                r += 1
                if (t - t_last) * length <= eps:
                    # cut vertices of two splits at one point: the first stands for both
                    # (an edge shorter than eps would have no direction)
                    continue
                t_last = t
                for c in range(3):
                    X2[row, c] = X[w, c]
                wu, wv = X[u, 3], X[v, 3]
                g = t
                if wu > 0.0 and wv > 0.0:
                    g = (t / wv) / ((1.0 - t) / wu + t / wv)
                    X2[row, 3] = 1.0 / ((1.0 - t) / wu + t / wv)
                else:
                    X2[row, 3] = wu + t * (wv - wu)
                for c in range(K):
                    A2[row, c] = A[u, c] + g * (A[v, c] - A[u, c])
                parent[row - nv, 0], parent[row - nv, 1] = u, v
                weight[row - nv] = g
                PV2[out] = row
                out += 1
                row += 1
    S2[n_poly] = out
    return X2[:row], A2[:row], S2, PV2[:out], row - nv, parent[:row - nv], weight[:row - nv]


def close_t_junctions(X, A, S, PV, first_new: int, eps: float, origins: bool = False):
    """Insert every vertex of rows ``first_new`` on that lies inside a polygon's edge.

    Parameters
    ----------
    X : (V, 4) float64 positions (x, y, z, w), A : (V, K) float64 attributes, S : (F + 1,)
        int64 CSR starts, PV : (S[-1],) int64 vertex indices: a batch's flat arrays after a
        splitting kernel; rows ``first_new`` to V - 1 are the vertices the splits made.
    eps : float, distance within which a vertex is on an edge, in the units of X (the
        splitting's on-plane distance: a cut vertex lies within rounding of its edge).

    origins : also return, for each inserted vertex (rows V on), the two vertices of the
        edge it was inserted into ((n, 2) int64) and its attributes' weight between them.

    Returns
    -------
    X, A, S, PV with the same polygons in the same order, and the number of vertices
    inserted (and with ``origins`` the two arrays).
    """
    nv = X.shape[0]
    none = (np.zeros((0, 2), np.int64), np.zeros(0)) if origins else ()
    if nv <= first_new or len(S) < 2:
        return (X, A, S, PV, 0) + none
    # cells about as large as a typical edge: an edge's box covers a few, and each holds
    # the few cut vertices near it; at least 2^-20 of the span, so coordinates stay small
    ends = PV[np.r_[1:len(PV), 0]]
    ends[S[1:] - 1] = PV[S[:-1]]
    mean_edge = float(np.mean(np.linalg.norm(X[ends, :3] - X[PV, :3], axis=1)))
    span = float(np.max(np.ptp(X[first_new:, :3], axis=0)))
    h = max(mean_edge, span * 2.0 ** -20, np.finfo(float).tiny)
    hits = _find(X, S, PV, int(first_new), nv, float(eps), h)
    n_hits = int(hits[-1])
    if n_hits == 0:
        return (X, A, S, PV, 0) + none
    X2, A2, S2, PV2, n_inserted, parent, weight = _insert(X, A, S, PV, nv, *hits, float(eps))
    return (X2, A2, S2, PV2, int(n_inserted)) + ((parent, weight) if origins else ())
