"""Exact visible fragments: front-to-back with the apparent boundary (§10.3.4, Script 10.3.7).

Polygons come nearest first (a reversed depth-sort, or a BSP front-to-back traversal). Each
polygon p keeps p - B, where B, the apparent boundary, is the union of everything drawn
before it; the non-empty remainders are the visible fragments, disjoint, and together they
cover exactly the union of the input's projections. Vector exporters draw them in any order.

The apparent boundary is never built whole: only the part of B inside p matters, and that is
the union of the earlier polygons whose projections overlap p's (B grows by whole polygons,
since the fragment drawn for q joined to B is q itself). A numba kernel lists those pairs
(a uniform grid over the xy boxes, then the separating-axis test on the integer points, which
tells the neighbours of a mesh, touching along an edge, from overlapping polygons exactly),
so the work per polygon follows its local depth complexity and the run does not become
quadratic; polygons that nothing earlier overlaps are visible whole, with their exact
coordinates, without a boolean operation.

The others are all convex, and so are their occluders: ``convex_rest`` cuts each by its
occluders' edges in a kernel. Most of them vanish (hidden) or keep one convex piece (a
corner cut off), which is their fragment, in exact coordinates. Only a rest of several
pieces, a polygon torn by occluders into a non-convex or holed shape, goes to the boolean
library, whose union of the pieces joins them into rings (a small share of the overlapped
polygons of a mesh, more in a soup of intersecting triangles; bench/README.md "Figures behind
the code's choices"): the one loop over polygons in Python is the sequence of those Clipper
calls, which has no vectorised interface.

The boolean library: pyclipper (Clipper 1, Vatti's algorithm on integer coordinates),
chosen over shapely 2 (GEOS OverlayNG), which was slower on the same subtractions and gave
the same areas (bench/README.md "Figures behind the code's choices"). Clipper works on
integers, so it never fails
on nearly degenerate input and its error is a known quantum (about 1e-9 of the picture).
Coordinates are mapped to integers of magnitude at most 2**29, inside Clipper's fast range
and small enough for exact int64 areas. Intersections rounded to that grid can leave rings
about one quantum wide along collinear edges: ``CleanPolygons`` and a width test (twice the
area over the perimeter) drop rings, and input polygons, thinner than 2 quanta. Vertices of
the result that are images of input vertices get those vertices' exact coordinates back.

Fragments are polygons with holes, possibly in several pieces: each fragment is a set of rings
(outer rings counter-clockwise, holes clockwise in the xy frame) to be filled with the
even-odd (or non-zero) rule, e.g. one SVG path per fragment.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pyclipper

from ..kernels.arrays import grow_ints
from ..model.batch import Polys, contiguous_attr
from ..errors import WorkLimitError
from ..kernels.grid import cell_range, grid_insert, grid_over, xy_boxes
from ..kernels.scalars import smaller
from ..runtime.jit import kernel
from ..tolerance import TOL
from .convex_rest import ONE_PIECE, PIECES, convex_apart, convex_pieces, convex_rests

_QUANTA = float(2 ** 29)
# rings of at least this area are not thin (``_is_sliver``): none is longer than the
# picture's perimeter, 8 (2^29 + 1) quanta, and the bound has a margin of 2.83
_THICK_AREA = 8.0 * (_QUANTA + 1.0) * 1.415 * 2.0


@dataclass(frozen=True)
class Fragments:
    """Visible parts of polygons, in the image plane of the batch they came from.

    xy : (R, 2) float64, ring vertices, in the batch's space (NPC or device).
    z : (R,) float64, depth of each ring vertex on its source polygon's plane.
    attr : (R, K) float64, the source polygon's attributes at each ring vertex,
        interpolated perspective-correctly (barycentric in the polygon's fan, weighted by 1/w).
    ring_start : (n_rings + 1,) int64, CSR offsets of the rings into ``xy``.
    frag_start : (F + 1,) int64, CSR offsets of each fragment's rings into ``ring_start``.
    face : (F,) int64, scene face of each fragment.
    source : (F,) int64, index of the fragment's polygon in the input batch.
    """

    xy: np.ndarray
    z: np.ndarray
    attr: np.ndarray
    ring_start: np.ndarray
    frag_start: np.ndarray
    face: np.ndarray
    source: np.ndarray
    space: str
    attr_names: tuple = ()
    stats: dict = field(default_factory=dict, compare=False)

    @property
    def n_fragments(self) -> int:
        return len(self.frag_start) - 1

    def rings(self, i: int) -> list:
        """The rings of fragment i as (m, 2) arrays (for tests and debugging)."""
        return [self.xy[self.ring_start[r]:self.ring_start[r + 1]]
                for r in range(self.frag_start[i], self.frag_start[i + 1])]

    def areas(self) -> np.ndarray:
        """(F,) area of each fragment (outer rings minus holes)."""
        x, y = self.xy[:, 0], self.xy[:, 1]
        nxt = np.arange(1, len(x) + 1)
        nxt[self.ring_start[1:] - 1] = self.ring_start[:-1]
        cross = x * y[nxt] - x[nxt] * y
        ring = np.add.reduceat(cross, self.ring_start[:-1]) / 2 if len(cross) else np.zeros(0)
        ring_area = np.zeros(len(self.ring_start) - 1)
        ring_area[:len(ring)] = ring
        out = np.zeros(self.n_fragments)
        frag_of_ring = np.repeat(np.arange(self.n_fragments), np.diff(self.frag_start))
        np.add.at(out, frag_of_ring, ring_area)
        return out


@kernel
def _earlier_overlaps(box, alive, P, S, gx0, gy0, cell, nx, ny, max_pairs):
    """Pairs (i, j), j < i, of convex polygons whose xy projections overlap, grouped by i.

    box : (n, 4) xmin, xmax, ymin, ymax of each polygon; P : (N, 2) its points, polygon i
    being P[S[i]:S[i + 1]], counter-clockwise. Boxes are pruned by the grid, then the exact
    separating-axis test (``convex_apart``) drops pairs that only touch. Returns the CSR
    offsets per i, the js, and True when the search stopped at more than ``max_pairs``
    pairs.
    """
    n = box.shape[0]
    head = -np.ones(nx * ny, np.int64)
    e_next = np.empty(4 * n + 16, np.int64)
    e_poly = np.empty(4 * n + 16, np.int64)
    ne = 0
    stamp = -np.ones(n, np.int64)
    start = np.zeros(n + 1, np.int64)
    js = np.empty(4 * n + 16, np.int64)
    nj = 0
    for i in range(n):
        if nj > max_pairs:
            return start, js[:nj], True
        if not alive[i]:
            start[i + 1] = nj
            continue
        i0, i1, j0, j1 = cell_range(box[i, 0], box[i, 1], box[i, 2], box[i, 3], gx0, gy0, cell,
                                    nx, ny)
        # the earlier polygons are all in the grid already: query, then insert i
        for cy in range(j0, j1 + 1):
            for cx in range(i0, i1 + 1):
                en = head[cy * nx + cx]
                while en >= 0:
                    j = e_poly[en]
                    en = e_next[en]
                    if stamp[j] == i:
                        continue
                    stamp[j] = i
                    if (box[j, 0] < box[i, 1] and box[i, 0] < box[j, 1]
                            and box[j, 2] < box[i, 3] and box[i, 2] < box[j, 3]
                            and not convex_apart(P, S[i], S[i + 1], P, S[j], S[j + 1],
                                                 0.0)):
                        js = grow_ints(js, nj + 1)
                        js[nj] = j
                        nj += 1
        start[i + 1] = nj
        e_next, e_poly, ne = grid_insert(head, e_next, e_poly, ne, i, i0, i1, j0, j1, nx)
    return start, js[:nj], False


@kernel
def _lift(xy, src, X, A, S, PV, z_out, attr_out):
    """Depth and attributes of image points on their source polygons.

    Each point is located in its convex polygon's fan from the first vertex (the triangle
    whose smallest barycentric coordinate is largest, so points on edges and just outside by
    rounding are handled); barycentric weights in the image are turned perspective-correct by
    dividing by the vertices' clip w (the last column; 1 for parallel projections).
    """
    K = A.shape[1]
    for r in range(xy.shape[0]):
        f = src[r]
        s, e = S[f], S[f + 1]
        px, py = xy[r, 0], xy[r, 1]
        best = -np.inf
        b0 = b1 = b2 = 0.0
        t1 = t2 = -1
        v0 = PV[s]
        for k in range(s + 1, e - 1):
            va, vb = PV[k], PV[k + 1]
            x0, y0 = X[v0, 0], X[v0, 1]
            d = (X[va, 0] - x0) * (X[vb, 1] - y0) - (X[vb, 0] - x0) * (X[va, 1] - y0)
            if d == 0.0:
                continue
            wa = ((px - x0) * (X[vb, 1] - y0) - (X[vb, 0] - x0) * (py - y0)) / d
            wb = ((X[va, 0] - x0) * (py - y0) - (px - x0) * (X[va, 1] - y0)) / d
            w0 = 1.0 - wa - wb
            worst = smaller(w0, smaller(wa, wb))
            if worst > best:
                best = worst
                b0, b1, b2 = w0, wa, wb
                t1, t2 = va, vb
        if t1 < 0:
            z_out[r] = X[v0, 2]
            for k in range(K):
                attr_out[r, k] = A[v0, k]
            continue
        z_out[r] = b0 * X[v0, 2] + b1 * X[t1, 2] + b2 * X[t2, 2]
        q0, q1, q2 = b0, b1, b2
        if X[v0, 3] > 0.0 and X[t1, 3] > 0.0 and X[t2, 3] > 0.0:
            q0, q1, q2 = b0 / X[v0, 3], b1 / X[t1, 3], b2 / X[t2, 3]
            total = q0 + q1 + q2
            if total != 0.0:
                q0, q1, q2 = q0 / total, q1 / total, q2 / total
        for k in range(K):
            attr_out[r, k] = q0 * A[v0, k] + q1 * A[t1, k] + q2 * A[t2, k]


def _oriented_int_paths(polys: Polys):
    """Each polygon's xy, counter-clockwise, as integer Clipper paths and as floats.

    Returns (N, 2) int64 and (N, 2) float64 points in CSR order, (F,) int64 exact twice-areas
    before reorienting, and the centre and scale of the integer mapping.
    """
    xy = polys.xyzw[:, :2]
    used = xy[polys.vert] if len(polys.vert) else np.zeros((0, 2))
    lo = used.min(axis=0) if len(used) else np.zeros(2)
    hi = used.max(axis=0) if len(used) else np.ones(2)
    centre = (lo + hi) / 2.0
    half = float(np.max(hi - lo)) / 2.0
    # a picture narrower than any float resolution shows nothing: map it to one point
    scale = _QUANTA / half if half > 1e-290 else 1.0
    ixy = np.rint((used - centre) * scale).astype(np.int64)
    sizes = np.diff(polys.start)
    # exact twice-areas in int64: a fan from the first vertex keeps every product below 2^61
    # and, the polygons being convex, every partial sum below the whole
    nxt = _next_in_ring(polys.start)
    rel = ixy - ixy[np.repeat(polys.start[:-1], sizes)]
    cross = rel[:, 0] * rel[nxt, 1] - rel[nxt, 0] * rel[:, 1]
    area2 = _polygon_sums(cross, polys.start)
    # reverse clockwise polygons so that non-zero filling of overlapping clips is a union
    pos = np.arange(len(ixy)) - np.repeat(polys.start[:-1], sizes)
    rev = np.repeat(area2 < 0, sizes)
    take = np.where(rev, np.repeat(polys.start[1:], sizes) - 1 - pos, np.arange(len(ixy)))
    return ixy[take], used[take], area2, centre, scale


PAIRS_BASE = 3_000_000
PAIRS_PER_POLYGON = 2


def pair_limit(n: int, budget: float = 1.0) -> int:
    """The overlapping pairs allowed among n polygons, which is the work of the boolean
    operations: meshes have a fraction of n log2 n, random soups a few times n log2 n; the
    base lets a soup of a thousand triangles through and stops the ten-thousand one
    (bench/README.md "Figures behind the code's choices")."""
    return int(min(budget * (PAIRS_BASE + PAIRS_PER_POLYGON * n * np.log2(n + 2)), 2 ** 62))


def visible_fragments(polys: Polys, max_pairs: int | None = None) -> Fragments:
    """The visible fragments of polygons ordered front-to-back (Script 10.3.7).

    Parameters
    ----------
    polys : Polys, space 'npc' or 'device', convex polygons ordered NEAREST FIRST (e.g. a
        depth-sorted batch reversed, or ``BSPTree.order(eye, front_to_back=True)`` after
        projection). Only x and y decide visibility; z and w are used to lift the attributes.
    max_pairs : int, optional; more overlapping pairs than this raise ``WorkLimitError``
        before any boolean operation. Default ``pair_limit(n)``.

    Returns
    -------
    Fragments, one per polygon with a visible part, in input order; each keeps its source
    polygon's ``face``. ``stats``: polygons, fragments, rings, pairs (earlier polygons whose
    projections overlap a later one's), clipped (polygons that some earlier one overlaps),
    booleans (those whose rest needed a Clipper operation), seconds.
    """
    if polys.space not in ("npc", "device"):
        raise ValueError(f"visible fragments are computed in the image plane (NPC or device), "
                         f"not {polys.space!r}")
    t0 = time.perf_counter()
    n = polys.n_faces
    K = polys.attr.shape[1] if polys.attr.ndim == 2 else 0
    if n == 0 or len(polys.vert) == 0:
        return Fragments(np.zeros((0, 2)), np.zeros(0), np.zeros((0, K)), np.zeros(1, np.int64),
                         np.zeros(1, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64),
                         polys.space, polys.attr_names, {"polygons": n, "fragments": 0,
                                                         "rings": 0, "pairs": 0, "clipped": 0,
                                                         "seconds": time.perf_counter() - t0})
    ixy, fxy, area2, centre, scale = _oriented_int_paths(polys)
    # polygons thinner than 2 integer units (seen edge-on, or slivers) hide and show nothing
    edge = ixy[_next_in_ring(polys.start)] - ixy
    perimeter = _polygon_sums(np.hypot(edge[:, 0], edge[:, 1]), polys.start)
    alive = np.abs(area2) > TOL.sliver_width * perimeter
    box = xy_boxes(ixy, polys.start)
    # boxes all at one point still get a cell one quantum wide
    gx0, gy0, cell, nx, ny = grid_over(box[alive], 1.0)
    if max_pairs is None:
        max_pairs = pair_limit(n)
    start, js, over = _earlier_overlaps(box, alive, ixy.astype(np.float64), polys.start, gx0,
                                        gy0, cell, nx, ny, int(min(max_pairs, 2 ** 62)))
    if over:
        raise WorkLimitError(
            f"visible fragments stopped at {len(js):,} overlapping pairs of {n:,} polygons "
            f"(limit {max_pairs:,}): the polygons overlap too much for exact fragments; use a "
            "raster picture (--hsr zbuffer), or --hsr-budget to allow more work")

    # the rest of each overlapped polygon: convex pieces where that suffices (none: hidden,
    # one: its exact outline), Clipper's difference where several pieces would have to be
    # joined into rings
    todo = np.flatnonzero(alive & (np.diff(start) > 0))
    outcome, piece_xy, piece_start = convex_rests(
        fxy, polys.start, todo, start, js, TOL.fragment_on_line / scale,
        TOL.sliver_width / scale, TOL.fragment_pieces)
    several = todo[outcome == PIECES]
    clip_rings, clip_src = _joined_rests(fxy, ixy, polys.start, several, start, js, centre,
                                         scale)
    clip_rings = _to_floats(clip_rings, ixy, fxy, centre, scale)
    whole = np.flatnonzero(alive & (np.diff(start) == 0))
    one = todo[outcome == ONE_PIECE]
    # every fragment's rings from one pool of points: whole polygons, one-piece rests, the
    # rings of Clipper's rests
    clip_len = np.array([len(r) for r in clip_rings], np.int64)
    pool = np.concatenate([fxy, piece_xy] + clip_rings)
    ring_src = np.concatenate([whole, one, clip_src])
    ring_from = np.concatenate([polys.start[:-1][whole],
                                len(fxy) + piece_start[:-1][outcome == ONE_PIECE],
                                len(fxy) + len(piece_xy) + np.cumsum(clip_len) - clip_len])
    ring_len = np.concatenate([np.diff(polys.start)[whole],
                               np.diff(piece_start)[outcome == ONE_PIECE], clip_len])
    # fragments in input order, each polygon's rings together (a stable sort keeps Clipper's)
    by_src = np.argsort(ring_src, kind="stable")
    ring_src, ring_from, ring_len = ring_src[by_src], ring_from[by_src], ring_len[by_src]
    ring_start = np.zeros(len(ring_len) + 1, np.int64)
    np.cumsum(ring_len, out=ring_start[1:])
    xy = pool[np.repeat(ring_from - ring_start[:-1], ring_len) + np.arange(ring_start[-1])]
    first = np.ones(len(ring_src), bool)
    first[1:] = ring_src[1:] != ring_src[:-1]
    frag_start = np.append(np.flatnonzero(first), len(ring_src)).astype(np.int64)
    frag_src = ring_src[first]
    clipped = len(todo)
    source = np.asarray(frag_src, dtype=np.int64)
    src_of_vertex = np.repeat(np.repeat(source, np.diff(frag_start)), ring_len)
    z = np.empty(len(xy))
    attr = np.empty((len(xy), K))
    _lift(np.ascontiguousarray(xy), src_of_vertex, np.ascontiguousarray(polys.xyzw, dtype=float),
          contiguous_attr(polys),
          polys.start, polys.vert, z, attr)
    stats = {"polygons": n, "fragments": len(source), "rings": len(ring_len),
             "pairs": int(len(js)), "clipped": clipped, "booleans": len(several),
             "seconds": time.perf_counter() - t0}
    return Fragments(xy, z, attr, ring_start, frag_start, polys.face[source].copy(), source,
                     polys.space, polys.attr_names, stats)


def _joined_rests(fxy, ixy, S, polys, start, js, centre, scale):
    """The rests of ``polys`` that are several convex pieces, as Clipper's rings: the union
    of the pieces on the integer points, which joins them along their cuts, or, for a
    polygon torn into more than ``TOL.fragment_pieces_joined`` pieces, the difference of the
    polygon and all its occluders. ([rings as (m, 2) int64], (R,) int64 polygon of each)."""
    if len(polys) == 0:
        return [], np.zeros(0, np.int64)
    count, pts, piece_start, owner = convex_pieces(
        fxy, S, polys, start, js, TOL.fragment_on_line / scale, TOL.sliver_width / scale,
        TOL.fragment_pieces_joined)
    ipts = np.rint((pts - centre) * scale).astype(np.int64)
    first = np.searchsorted(owner, np.arange(len(polys) + 1))
    rings, src, torn = [], [], []
    pc = pyclipper.Pyclipper()
    for t, i in enumerate(polys.tolist()):
        if count[t] < 0:
            torn.append(i)
            continue
        pc.Clear()
        added = 0
        for k in range(first[t], first[t + 1]):
            try:
                pc.AddPath(ipts[piece_start[k]:piece_start[k + 1]].tolist(),
                           pyclipper.PT_SUBJECT, True)
                added += 1
            except pyclipper.ClipperException:
                pass  # a piece flat on the integer points: nothing of it is seen
        if not added:
            continue
        joined = pc.Execute(pyclipper.CT_UNION, pyclipper.PFT_NONZERO, pyclipper.PFT_NONZERO)
        for r in pyclipper.CleanPolygons(joined, TOL.clean_distance):
            if not _is_sliver(r):
                rings.append(np.asarray(r, dtype=np.int64))
                src.append(i)
    more, more_src = _clipper_rests(ixy, S, np.asarray(torn, np.int64), start, js)
    return rings + more, np.concatenate([np.asarray(src, np.int64), more_src])


def _clipper_rests(ixy, S, polys, start, js):
    """Clipper's difference of each polygon of ``polys`` and its occluders, on the integer
    points: ([rings as (m, 2) int64], (R,) int64 polygon of each ring)."""
    rings, src = [], []
    pc = pyclipper.Pyclipper()
    for i in polys.tolist():
        pc.Clear()
        pc.AddPath(ixy[S[i]:S[i + 1]].tolist(), pyclipper.PT_SUBJECT, True)
        pc.AddPaths([ixy[S[j]:S[j + 1]].tolist() for j in js[start[i]:start[i + 1]].tolist()],
                    pyclipper.PT_CLIP, True)
        rest = pc.Execute(pyclipper.CT_DIFFERENCE, pyclipper.PFT_NONZERO,
                          pyclipper.PFT_NONZERO)
        # intersections rounded to the integer grid can leave rings about one quantum wide
        # along collinear edges: drop vertices within ~1.4 quanta of their neighbours' line
        for r in pyclipper.CleanPolygons(rest, TOL.clean_distance):
            if not _is_sliver(r):
                rings.append(np.asarray(r, dtype=np.int64))
                src.append(i)
    return rings, np.asarray(src, dtype=np.int64)


def _polygon_sums(values: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(F,) sum of each polygon's values (CSR ``start``; int64 sums stay exact)."""
    if len(values) == 0:
        return np.zeros(len(start) - 1, values.dtype)
    if np.all(start[1:] > start[:-1]):
        return np.add.reduceat(values, start[:-1])
    out = np.zeros(len(start) - 1, values.dtype)
    np.add.at(out, np.repeat(np.arange(len(start) - 1), np.diff(start)), values)
    return out


def _next_in_ring(start: np.ndarray) -> np.ndarray:
    """(N,) index of the next vertex of each vertex's polygon, wrapping around (CSR order)."""
    nxt = np.arange(1, start[-1] + 1)
    nxt[start[1:] - 1] = start[:-1]
    return nxt


def _is_sliver(ring) -> bool:
    """A ring with under 3 vertices or thinner (2 area / perimeter) than
    ``TOL.sliver_width`` integer units."""
    if len(ring) < 3:
        return True
    area = abs(pyclipper.Area(ring))
    if area >= _THICK_AREA:
        return False
    r = np.asarray(ring, dtype=np.float64)
    perimeter = np.sum(np.hypot(*(np.roll(r, -1, axis=0) - r).T))
    return 2.0 * area < TOL.sliver_width * perimeter


def _key(ixy: np.ndarray) -> np.ndarray:
    # |x|, |y| <= 2^29: one int64 per point
    return (ixy[:, 0] + (1 << 30)) * (1 << 31) + (ixy[:, 1] + (1 << 30))


def _to_floats(rings, ixy, fxy, centre, scale):
    """Rings back to the batch's coordinates.

    Integer rings (Clipper's output) are mapped back, except that a vertex on an input
    vertex's integer image gets that vertex's exact coordinates, so fragments keep the
    polygons' own corners and meet the fragments that needed no clipping exactly there.
    """
    ints = [k for k, r in enumerate(rings) if r.dtype == np.int64]
    if not ints:
        return rings
    keys = _key(ixy)
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    out = list(rings)
    pts = np.concatenate([rings[k] for k in ints])
    k_pts = _key(pts)
    pos = np.minimum(np.searchsorted(sorted_keys, k_pts), len(sorted_keys) - 1)
    hit = sorted_keys[pos] == k_pts
    back = pts / scale + centre
    back[hit] = fxy[order[pos[hit]]]
    bounds = np.cumsum([0] + [len(rings[k]) for k in ints])
    for n, k in enumerate(ints):
        out[k] = back[bounds[n]:bounds[n + 1]]
    return out
