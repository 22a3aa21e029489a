"""The edges of a drawing, visible and hidden, exactly, in object space (hidden-line removal).

The edges drawn are those the picture's outlines draw (``shading/outline.py``), taken from
the scene's own edges: an edge of the scene (two faces' corners at the same two vertices,
matched by position) is a line of the drawing when

- it is a boundary: one face has it (the surface ends there), or more than two do;
- it is a crease: its two faces meet at more than the crease angle (``--crease``, 45 deg);
- it is a contour: one face turns its front to the viewer and the other its back, or is
  seen edge-on (a face seen edge-on shows the outline its neighbours meet at).

So a dense mesh's drawing carries its contour and its creases, not the edges of its
tessellation, which meet within the crease angle with one side towards the viewer.

Each such edge is clipped to the view volume in clip coordinates (the planes the view
clips at), then, in device coordinates (pixels in x and y, NPC depth in z, larger nearer),
split where the polygons of the view hide it: a point of the edge is hidden where it lies
inside a polygon's projection or on its boundary (within ``TOL.edge_on_line`` pixels) and
that polygon's plane is nearer there (by more than ``TOL.edge_depth``). The edge's own faces,
in whose planes it lies, are never nearer; an edge that runs along an occluder's boundary
in the picture is hidden, for there either the occluder's own line is drawn or, on the cut
between two pieces of one face (an isometric view lines such edges up), nothing is. Along
a segment both are linear in its parameter, so a convex polygon hides one interval of it
(Cyrus-Beck), and the hidden part is the union of those intervals: exact, and independent
of the order the backend gives (the polygons are the batch after culling, the pieces of the
depth-sort's or the BSP tree's splits tiling the same faces). A polygon seen edge-on covers
nothing. Polygons are found through a uniform grid over their boxes, each segment looking
up the cells along its length.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.arrays import grow
from ..model.derived import derived
from ..kernels.grid import cell_range, grid_insert, grid_over, xy_boxes
from ..kernels.scalars import larger, smaller
from ..runtime.jit import inline_kernel, kernel
from ..tolerance import TOL


@dataclass(frozen=True)
class SceneEdges:
    """The scene's edges: ends ``a``, ``b`` (vertex indices into its positions), the faces
    ``f0`` and ``f1`` beside it (``f1`` is -1 for a boundary, -2 where more than two faces
    meet)."""

    a: np.ndarray
    b: np.ndarray
    f0: np.ndarray
    f1: np.ndarray

    @property
    def n_edges(self) -> int:
        return len(self.a)


@dataclass(frozen=True)
class EdgeSegments:
    """Pieces of the drawing's edges in device coordinates: ``xy`` (S, 2, 2) the two ends of
    each piece (pixels, y down), ``hidden`` (S,) bool, ``edge`` (S,) the scene edge each
    piece is part of."""

    xy: np.ndarray
    hidden: np.ndarray
    edge: np.ndarray

    def visible(self) -> np.ndarray:
        return self.xy[~self.hidden]

    def hidden_pieces(self) -> np.ndarray:
        return self.xy[self.hidden]


def scene_edges(scene, vid: np.ndarray) -> SceneEdges:
    """The scene's edges over its corners' merged vertex ids ``vid`` (``outline.Joints``)."""
    return _scene_edges(scene, id(vid), vid=vid)[0]


@derived
def _scene_edges(scene, vid_id: int, vid: np.ndarray) -> tuple:
    """``scene_edges`` of the ids named by their id, kept with them (so that the id stays
    theirs while the edges are kept)."""
    start = np.asarray(scene.poly_start, np.int64)
    sizes = np.diff(start)
    n = len(vid)
    nxt = np.arange(1, n + 1)
    nxt[start[1:] - 1] = start[:-1]
    face = np.repeat(np.arange(len(sizes), dtype=np.int64), sizes)
    i, j = np.asarray(vid, np.int64), np.asarray(vid, np.int64)[nxt]
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    keep = lo != hi
    corner = np.flatnonzero(keep)
    order = corner[np.lexsort((face[corner], hi[corner], lo[corner]))]
    k_lo, k_hi = lo[order], hi[order]
    first = np.ones(len(order), bool)
    first[1:] = (k_lo[1:] != k_lo[:-1]) | (k_hi[1:] != k_hi[:-1])
    group = np.flatnonzero(first)
    count = np.diff(np.append(group, len(order)))
    c0 = order[group]
    f0 = face[c0]
    f1 = np.where(count == 2, face[order[np.minimum(group + 1, len(order) - 1)]], -1)
    f1 = np.where(count > 2, -2, f1)
    # a face that has one edge twice (a fold back onto itself) is beside it once
    f1 = np.where((count == 2) & (f1 == f0), -1, f1)
    pv = np.asarray(scene.poly_vert, np.int64)
    out = SceneEdges(a=pv[c0], b=pv[nxt[c0]], f0=f0, f1=f1)
    return out, vid


def facing(scene, clip_from_world: np.ndarray) -> np.ndarray:
    """(F,) int8 the side each face turns to the viewer: 1 its front (its projection turns
    counter-clockwise in NPC, as the cull stage decides it; or a corner is behind the eye),
    -1 its back, 0 neither: seen edge-on (its projection narrower than
    ``TOL.face_edge_on`` of its size), where its edges with a front face are the outline
    of the picture as a contour's are."""
    h = np.column_stack([scene.positions, np.ones(len(scene.positions))]) @ np.asarray(
        clip_from_world, np.float64).T
    out = np.empty(scene.n_faces, np.int8)
    _facing(np.ascontiguousarray(h), np.asarray(scene.poly_start, np.int64),
            np.ascontiguousarray(scene.poly_vert, np.int64), float(TOL.face_edge_on), out)
    return out


@kernel
def _facing(h, start, vert, edge_on, out):
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        behind = False
        area = 0.0
        perimeter = 0.0
        for k in range(s, e):
            p, q = vert[k], vert[k + 1 if k + 1 < e else s]
            if h[p, 3] <= 0.0 or h[q, 3] <= 0.0:
                behind = True
                break
            px, py = h[p, 0] / h[p, 3], h[p, 1] / h[p, 3]
            qx, qy = h[q, 0] / h[q, 3], h[q, 1] / h[q, 3]
            area += px * qy - qx * py
            perimeter += np.sqrt((qx - px) ** 2 + (qy - py) ** 2)
        if behind or area > edge_on * perimeter * perimeter:
            out[f] = 1
        elif area < -edge_on * perimeter * perimeter:
            out[f] = -1
        else:
            out[f] = 0


def drawn_edges(edges: SceneEdges, plane: np.ndarray, cos_edge: float,
                side: np.ndarray) -> np.ndarray:
    """(E,) bool: the edges that are lines of the drawing (boundaries, creases, contours:
    faces turning different sides to the viewer, ``facing``). ``plane``: the faces' unit
    normals in its first three columns (``outline.Joints``)."""
    two = edges.f1 >= 0
    g = np.where(two, edges.f1, 0)
    cosine = np.einsum("ij,ij->i", plane[edges.f0, :3], plane[g, :3])
    crease = cosine < cos_edge
    contour = side[edges.f0] != side[g]
    return ~two | crease | contour


def clipped_segments(positions, a, b, clip_from_world, planes, workstation):
    """The segments from positions[a] to positions[b] clipped to the view volume's
    ``planes`` (rows p, inside where p . (x, y, z, w) >= 0) in clip coordinates, then in
    device coordinates: ((S, 2, 3) x, y, NPC z of both ends; (S,) index into a and b)."""
    m = np.asarray(clip_from_world, np.float64)
    ha = np.column_stack([positions[a], np.ones(len(a))]) @ m.T
    hb = np.column_stack([positions[b], np.ones(len(b))]) @ m.T
    d0 = ha @ planes.T
    d1 = hb @ planes.T
    t0 = np.zeros(len(a))
    t1 = np.ones(len(a))
    gone = np.zeros(len(a), bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for p in range(len(planes)):
            u, v = d0[:, p], d1[:, p]
            gone |= (u < 0) & (v < 0)
            t = u / (u - v)
            t0 = np.where((u < 0) & (v >= 0), np.maximum(t0, t), t0)
            t1 = np.where((v < 0) & (u >= 0), np.minimum(t1, t), t1)
    keep = np.flatnonzero(~gone & (t0 < t1))
    ends = np.empty((len(keep), 2, 3))
    for k, t in enumerate((t0[keep], t1[keep])):
        h = ha[keep] + t[:, None] * (hb[keep] - ha[keep])
        xyz = h[:, :3] / h[:, 3:4]
        ends[:, k, :2] = workstation.apply(xyz[:, :2])
        ends[:, k, 2] = xyz[:, 2]
    return ends, keep


def hide(seg: np.ndarray, dev_xyz: np.ndarray, start: np.ndarray, vert: np.ndarray):
    """The pieces of segments ``seg`` ((S, 2, 3) device ends) that the convex device
    polygons (``dev_xyz[vert[start[f]:start[f + 1]]]``) hide or leave visible: (P,) segment
    of each piece, (P, 2) its parameters t0 < t1 along it, (P,) bool hidden."""
    n = len(start) - 1
    xyz = np.ascontiguousarray(dev_xyz[vert] if len(vert) else np.zeros((0, 3)), np.float64)
    start = np.ascontiguousarray(start, np.int64)
    box = xy_boxes(xyz[:, :2], start) if n else np.zeros((0, 4))
    ok = np.isfinite(box).all(axis=1) if n else np.zeros(0, bool)
    gx0, gy0, cell, nx, ny = grid_over(box[ok], 1.0)
    return _hide(np.ascontiguousarray(seg, np.float64), xyz, start, box, ok, gx0, gy0, cell,
                 nx, ny, float(TOL.edge_on_line), float(TOL.edge_depth))


@kernel
def _hide(seg, P, S, box, ok, gx0, gy0, cell, nx, ny, eps_xy, eps_z):
    """Each segment of ``seg`` cut into its visible and hidden pieces by the polygons
    (CSR ``P``, ``S``) whose projection strictly holds it where their plane is nearer."""
    grid = (gx0, gy0, cell, nx, ny)
    plane, head, e_next, e_poly = _polygon_planes(P, S, box, ok, grid, eps_xy)
    n = S.shape[0] - 1
    stamp = -np.ones(n, np.int64)
    lo = np.empty(64)
    hi = np.empty(64)
    out = (np.empty(seg.shape[0] + 16, np.int64), np.empty((seg.shape[0] + 16, 2)),
           np.empty(seg.shape[0] + 16, np.int64))
    npieces = 0
    for s_ in range(seg.shape[0]):
        a = (seg[s_, 0, 0], seg[s_, 0, 1], seg[s_, 0, 2])
        b = (seg[s_, 1, 0], seg[s_, 1, 1], seg[s_, 1, 2])
        length = np.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2)
        steps = int(length / cell) + 1
        nh = 0
        for st in range(steps):
            u0 = st / steps
            u1 = (st + 1) / steps
            x0 = a[0] + u0 * (b[0] - a[0])
            x1 = a[0] + u1 * (b[0] - a[0])
            y0 = a[1] + u0 * (b[1] - a[1])
            y1 = a[1] + u1 * (b[1] - a[1])
            i0, i1, j0, j1 = cell_range(smaller(x0, x1), larger(x0, x1), smaller(y0, y1),
                                        larger(y0, y1), gx0, gy0, cell, nx, ny)
            for cy_ in range(j0, j1 + 1):
                for cx_ in range(i0, i1 + 1):
                    en = head[cy_ * nx + cx_]
                    while en >= 0:
                        f = e_poly[en]
                        en = e_next[en]
                        if stamp[f] == s_:
                            continue
                        stamp[f] = s_
                        if (box[f, 1] < smaller(a[0], b[0]) or box[f, 0] > larger(a[0], b[0])
                                or box[f, 3] < smaller(a[1], b[1])
                                or box[f, 2] > larger(a[1], b[1])):
                            continue
                        t0, t1 = _hidden_part(f, a, b, P, S, plane, eps_xy, eps_z)
                        if t0 >= t1:
                            continue
                        if nh == lo.shape[0]:
                            lo = grow(lo, 2 * nh)
                            hi = grow(hi, 2 * nh)
                        lo[nh] = t0
                        hi[nh] = t1
                        nh += 1
        out, npieces = _pieces(s_, lo, hi, nh, out, npieces)
    out_seg, out_t, out_h = out
    return out_seg[:npieces], out_t[:npieces], out_h[:npieces] == 1


@kernel
def _polygon_planes(P, S, box, ok, grid, eps_xy):
    """Each polygon's plane z = pa x + pb y + pc and orientation, (F, 4), and the grid of
    their boxes (head, next, polygon); a polygon seen edge-on (narrower than ``eps_xy``)
    covers nothing (``ok`` cleared)."""
    gx0, gy0, cell, nx, ny = grid
    n = S.shape[0] - 1
    head = -np.ones(nx * ny, np.int64)
    e_next = np.empty(4 * n + 16, np.int64)
    e_poly = np.empty(4 * n + 16, np.int64)
    ne = 0
    plane = np.zeros((n, 4))
    for f in range(n):
        if not ok[f]:
            continue
        s, e = S[f], S[f + 1]
        nxx = 0.0
        nyy = 0.0
        nzz = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        perimeter = 0.0
        for k in range(s, e):
            q = k + 1 if k + 1 < e else s
            nxx += (P[k, 1] - P[q, 1]) * (P[k, 2] + P[q, 2])
            nyy += (P[k, 2] - P[q, 2]) * (P[k, 0] + P[q, 0])
            nzz += (P[k, 0] - P[q, 0]) * (P[k, 1] + P[q, 1])
            perimeter += np.sqrt((P[q, 0] - P[k, 0]) ** 2 + (P[q, 1] - P[k, 1]) ** 2)
            cx += P[k, 0]
            cy += P[k, 1]
            cz += P[k, 2]
        m = e - s
        # seen edge-on (narrower than the boundary's tolerance: nzz is twice the area): it
        # covers nothing, and its plane is not a plane of the picture
        if abs(nzz) <= 2.0 * eps_xy * perimeter or m < 3:
            ok[f] = False
            continue
        cx /= m
        cy /= m
        cz /= m
        plane[f, 0] = -nxx / nzz
        plane[f, 1] = -nyy / nzz
        plane[f, 2] = cz - plane[f, 0] * cx - plane[f, 1] * cy
        plane[f, 3] = 1.0 if nzz > 0.0 else -1.0  # nzz: twice the signed area
        i0, i1, j0, j1 = cell_range(box[f, 0], box[f, 1], box[f, 2], box[f, 3], gx0, gy0,
                                    cell, nx, ny)
        e_next, e_poly, ne = grid_insert(head, e_next, e_poly, ne, f, i0, i1, j0, j1, nx)
    return plane, head, e_next, e_poly


@kernel
def _hidden_part(f, a, b, P, S, plane, eps_xy, eps_z):
    """The parameters (t0, t1) of the segment a -> b that polygon ``f`` hides (none when
    t0 >= t1): inside each of its edges' half-planes or on its line (Cyrus-Beck), then
    where its plane is nearer (larger z) than the segment."""
    ax, ay, az = a
    bx, by, bz = b
    t0 = 0.0
    t1 = 1.0
    s, e = S[f], S[f + 1]
    orient = plane[f, 3]
    for k in range(s, e):
        q = k + 1 if k + 1 < e else s
        ex = P[q, 0] - P[k, 0]
        ey = P[q, 1] - P[k, 1]
        el = np.sqrt(ex * ex + ey * ey)
        if el == 0.0:
            continue
        # distance inside (left of the edge for orient 1); on the edge counts as inside
        da = orient * (ex * (ay - P[k, 1]) - ey * (ax - P[k, 0])) / el
        db = orient * (ex * (by - P[k, 1]) - ey * (bx - P[k, 0])) / el
        t0, t1 = _where_positive(t0, t1, da + eps_xy, db + eps_xy)
        if t0 >= t1:
            return t0, t1
    ga = plane[f, 0] * ax + plane[f, 1] * ay + plane[f, 2] - az - eps_z
    gb = plane[f, 0] * bx + plane[f, 1] * by + plane[f, 2] - bz - eps_z
    return _where_positive(t0, t1, ga, gb)


@inline_kernel
def _where_positive(t0, t1, da, db):
    """(t0, t1) narrowed to where the function linear from ``da`` at 0 to ``db`` at 1 is
    positive (empty, t0 >= t1, where it is nowhere)."""
    if da <= 0.0 and db <= 0.0:
        return 1.0, 0.0
    if da < 0.0:
        t0 = larger(t0, da / (da - db))
    elif db < 0.0:
        t1 = smaller(t1, da / (da - db))
    return t0, t1


@kernel
def _pieces(s_, lo, hi, nh, out, npieces):
    """Segment ``s_``'s pieces after ``npieces`` in ``out`` (segment, (t0, t1), hidden): the
    union of its hidden intervals ``lo``/``hi`` and the visible rest."""
    out_seg, out_t, out_h = out
    need = npieces + 2 * nh + 1
    if need > out_seg.shape[0]:
        out_seg = grow(out_seg, need)
        out_h = grow(out_h, need)
        out_t = grow(out_t, need)
    order = np.argsort(lo[:nh])
    t = 0.0
    k = 0
    while k < nh:
        a = lo[order[k]]
        b = hi[order[k]]
        k += 1
        while k < nh and lo[order[k]] <= b:
            b = larger(b, hi[order[k]])
            k += 1
        if a > t:
            out_seg[npieces] = s_
            out_t[npieces, 0] = t
            out_t[npieces, 1] = a
            out_h[npieces] = 0
            npieces += 1
        out_seg[npieces] = s_
        out_t[npieces, 0] = a
        out_t[npieces, 1] = b
        out_h[npieces] = 1
        npieces += 1
        t = b
    if t < 1.0:
        out_seg[npieces] = s_
        out_t[npieces, 0] = t
        out_t[npieces, 1] = 1.0
        out_h[npieces] = 0
        npieces += 1
    return (out_seg, out_t, out_h), npieces


def view_edges(scene, joints, clip_from_world, planes, workstation, polys) -> EdgeSegments:
    """The drawing's edges of one view, visible and hidden, in device coordinates.

    ``joints``: the scene's ``outline.Joints`` (merged vertex ids, face planes, the crease
    angle); ``planes``: the clipping planes of the view (rows of ``clip.PLANES``);
    ``polys``: the view's polygons after culling, in NPC or device coordinates.
    """
    from ..stages.project import to_device

    edges = scene_edges(scene, joints.vid)
    side = facing(scene, clip_from_world)
    drawn = np.flatnonzero(drawn_edges(edges, joints.plane, joints.cos_edge, side))
    seg, keep = clipped_segments(scene.positions, edges.a[drawn], edges.b[drawn],
                                 clip_from_world, planes, workstation)
    device = to_device(polys, workstation) if polys.space == "npc" else polys
    which, t, hidden = hide(seg, device.xyzw[:, :3], device.start, device.vert)
    a, b = seg[which, 0, :2], seg[which, 1, :2]
    d = b - a
    xy = np.stack([a + t[:, :1] * d, a + t[:, 1:] * d], axis=1)
    # pieces shorter than a thousandth of a pixel are rounding, not a drawing
    long_enough = np.hypot(*(xy[:, 1] - xy[:, 0]).T) > TOL.edge_piece
    return EdgeSegments(xy=xy[long_enough], hidden=hidden[long_enough],
                        edge=drawn[keep][which][long_enough])
