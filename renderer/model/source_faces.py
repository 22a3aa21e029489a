"""The faces of a scene as its source gives them, and what flat shading lights each with.

A scene's faces are convex cells (``scene.py``); a source face is what its source wrote: an
OBJ, PLY or OFF face, a glTF triangle, a built-in's MKPOL cell. Most are one cell each; a
concave or twisted file face is cut into several (``load/polygons.py``), and
``Scene.face_polygon`` then says which source face each cell comes from: the cells of one
source face are consecutive, numbered 0, 1, ... in the scene's order (None when every cell
is a source face of its own, which costs nothing).

Flat shading lights each source face once (SPEC §6): at its area centroid, with the normal
of the whole face (the sum of its cells' Newell vectors, which is the face's own Newell
normal) and, for colours per vertex, the mean of its vertices' colours; its cells, and the
pieces clipping and the BSP and depth-sort splits cut them into, inherit that colour. The
tables here give every cell its source face's numbers, so that the cells of one face are
lit with the same numbers and come out in one colour to the last bit.
"""
from __future__ import annotations

import numpy as np

from ..kernels.geometry import normalising_frame
from ..kernels.scalars import larger
from ..runtime.blocks import over_items
from ..runtime.jit import items_kernel, kernel
from .derived import derived


def runs(face_polygon: np.ndarray) -> np.ndarray:
    """(P + 1,) int64 CSR offsets of the runs of cells of each source face."""
    cut = np.flatnonzero(np.diff(face_polygon)) + 1
    return np.concatenate([[0], cut, [len(face_polygon)]]).astype(np.int64)


def renumbered(face_polygon: np.ndarray | None) -> np.ndarray | None:
    """The source faces of a subset of cells (in their order) numbered 0, 1, ... again;
    None when every cell is then a source face of its own."""
    if face_polygon is None or len(face_polygon) == 0:
        return None
    out = np.zeros(len(face_polygon), np.int64)
    np.cumsum(np.diff(face_polygon) != 0, out=out[1:])
    return None if out[-1] == len(out) - 1 else out


def check(face_polygon, n_faces: int) -> str | None:
    """What is wrong with a ``face_polygon`` for ``n_faces`` cells, or None."""
    a = np.asarray(face_polygon)
    if a.ndim != 1 or len(a) != n_faces:
        return f"face polygons have shape {a.shape}, expected ({n_faces},)"
    if n_faces and (a[0] != 0 or not np.all((np.diff(a) == 0) | (np.diff(a) == 1))):
        return "face polygons must number the runs of cells 0, 1, 2, ..."
    return None


def polygon_sizes(scene) -> np.ndarray:
    """(P,) int64 corners of each source face: of a face cut into k cells without new
    vertices (a triangulation, a bridge walked twice included), its cells' corners less
    2 (k - 1), since each of the k - 1 cuts gives its two ends to both sides."""
    sizes = scene.face_sizes
    if scene.face_polygon is None:
        return sizes
    start = runs(scene.face_polygon)
    cells = np.diff(start)
    return np.add.reduceat(sizes, start[:-1]) - 2 * (cells - 1)


def polygon_counts(scene, face_start: np.ndarray) -> np.ndarray:
    """(G,) the source faces among each group of consecutive cells (CSR ``face_start``,
    e.g. a scene's parts): a source face split between two groups counts in each."""
    if scene.face_polygon is None:
        return np.diff(face_start)
    fp = scene.face_polygon
    out = np.zeros(len(face_start) - 1, np.int64)
    for g in range(len(out)):  # one step per group (part), not per face
        lo, hi = face_start[g], face_start[g + 1]
        if hi > lo:
            out[g] = fp[hi - 1] - fp[lo] + 1
    return out


# ---- what flat shading lights a face with --------------------------------------------------

@items_kernel
def _centroids_and_normals(points, centre, half, start, vert, run, out_point, out_normal, lo,
                           hi):
    """Area centroid and unit normal of each source face (cells run[i]:run[i + 1]), on the
    points moved by -centre and divided by ``half`` (where products neither underflow nor
    overflow), the centroid moved back: each cell fanned from its first corner, the
    triangles weighted by their areas; the normal the sum of their area vectors. A face of
    no area takes the mean of its corners and a zero normal. Faces lo..hi-1 (a block of
    ``over_items``)."""
    for i in range(lo, hi):
        ax = ay = az = 0.0
        wx = wy = wz = 0.0
        total = 0.0
        mx = my = mz = 0.0
        n_corners = 0
        for f in range(run[i], run[i + 1]):
            s, e = start[f], start[f + 1]
            v0 = vert[s]
            x0 = (points[v0, 0] - centre[0]) / half
            y0 = (points[v0, 1] - centre[1]) / half
            z0 = (points[v0, 2] - centre[2]) / half
            for k in range(s, e):
                v = vert[k]
                mx += (points[v, 0] - centre[0]) / half
                my += (points[v, 1] - centre[1]) / half
                mz += (points[v, 2] - centre[2]) / half
                n_corners += 1
            for k in range(s + 1, e - 1):
                v1, v2 = vert[k], vert[k + 1]
                x1 = (points[v1, 0] - centre[0]) / half
                y1 = (points[v1, 1] - centre[1]) / half
                z1 = (points[v1, 2] - centre[2]) / half
                x2 = (points[v2, 0] - centre[0]) / half
                y2 = (points[v2, 1] - centre[1]) / half
                z2 = (points[v2, 2] - centre[2]) / half
                cx = (y1 - y0) * (z2 - z0) - (z1 - z0) * (y2 - y0)
                cy = (z1 - z0) * (x2 - x0) - (x1 - x0) * (z2 - z0)
                cz = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
                ax += cx
                ay += cy
                az += cz
                area = np.sqrt(cx * cx + cy * cy + cz * cz)
                total += area
                wx += area * (x0 + x1 + x2)
                wy += area * (y0 + y1 + y2)
                wz += area * (z0 + z1 + z2)
        if total > 0.0:
            px, py, pz = wx / (3.0 * total), wy / (3.0 * total), wz / (3.0 * total)
        else:
            px, py, pz = mx / n_corners, my / n_corners, mz / n_corners
        out_point[i, 0] = centre[0] + px * half
        out_point[i, 1] = centre[1] + py * half
        out_point[i, 2] = centre[2] + pz * half
        big = larger(abs(ax), abs(ay), abs(az))
        if big > 0.0:
            ax, ay, az = ax / big, ay / big, az / big
            length = np.sqrt(ax * ax + ay * ay + az * az)
            ax, ay, az = ax / length, ay / length, az / length
        out_normal[i, 0], out_normal[i, 1], out_normal[i, 2] = ax, ay, az


@derived
def _per_polygon(scene):
    """(P, 3) area centroids and (P, 3) unit normals of the source faces, and the runs of
    their cells."""
    start = np.ascontiguousarray(scene.poly_start, np.int64)
    run = (runs(scene.face_polygon) if scene.face_polygon is not None
           else np.arange(scene.n_faces + 1, dtype=np.int64))
    pts = np.ascontiguousarray(scene.positions, np.float64)
    centre, half = normalising_frame(*scene.point_range())
    point = np.empty((len(run) - 1, 3))
    normal = np.empty((len(run) - 1, 3))
    over_items(_centroids_and_normals, len(run) - 1, pts, centre, half, start,
               np.ascontiguousarray(scene.poly_vert, np.int64), run, point, normal)
    return (point, normal, run)


@derived
def lit_points(scene) -> np.ndarray:
    """(F, 3) where flat shading lights each cell: its source face's area centroid."""
    point, _, run = _per_polygon(scene)
    return point if scene.face_polygon is None else point[scene.face_polygon]


def lit_normals(scene) -> np.ndarray:
    """(F, 3) the unit normal flat shading lights each cell with: its own (Newell) for a
    cell that is a source face, else its source face's."""
    if scene.face_polygon is None:
        return scene.unit_normals()
    return _cell_normals(scene)


@derived
def _cell_normals(scene) -> np.ndarray:
    _, normal, _ = _per_polygon(scene)
    return normal[scene.face_polygon]


@kernel
def _polygon_colour_means(colours, start, vert, run, stamp, out):
    """Row i: the mean of the colours of source face i's distinct vertices (a vertex two of
    its cells share counts once: ``stamp[v]`` is the last face that counted v)."""
    n = colours.shape[1]
    for i in range(len(run) - 1):
        for c in range(n):
            out[i, c] = 0.0
        count = 0
        for k in range(start[run[i]], start[run[i + 1]]):
            v = vert[k]
            if stamp[v] == i:
                continue
            stamp[v] = i
            count += 1
            for c in range(n):
                out[i, c] += colours[v, c]
        for c in range(n):
            out[i, c] /= larger(count, 1)


def vertex_colour_means(scene, colours: np.ndarray) -> np.ndarray | None:
    """(F, C) for each cell the mean of its source face's distinct vertices' ``colours``
    (V, C), or None when every cell is a source face (its own corners then)."""
    if scene.face_polygon is None:
        return None
    run = runs(scene.face_polygon)
    out = np.empty((len(run) - 1, colours.shape[1]))
    _polygon_colour_means(np.ascontiguousarray(colours, np.float64),
                          np.ascontiguousarray(scene.poly_start, np.int64),
                          np.ascontiguousarray(scene.poly_vert, np.int64), run,
                          np.full(scene.n_vertices, -1, np.int64), out)
    return out[scene.face_polygon]
