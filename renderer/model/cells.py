"""The convex cells of a scene (Script 10.8.4, ``SplitCells``).

The scene keeps the boundary polygons of its complexes, so the convex cells are found from
them. Within a part, faces joined by shared vertices (coincident positions merged) make a
connected piece; a piece that is closed, consistently oriented and convex along every edge
(then, by Tietze's theorem, it bounds a convex solid) is one cell, a *body*, as
``extract_bodies`` gives the 3-cells of a solid complex (the three solids of ``jewel``, a
box); any other piece is a surface, whose convex cells are its polygons, as
``extract_polygons`` gives the 2-cells (the wall and ground cells of ``house``, each
triangle of a scanned mesh such as the bunny). A cell is named ``<part>/<k>``, k counting
the part's cells from 0 in face order. ``render cells SCENE`` lists them; ``--only``,
``--exclude`` and ``--explode-parts cells`` use them (``renderer/model/operations.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kernels.geometry import merge_coincident
from ..kernels.scalars import larger
from ..runtime.jit import kernel
from .derived import derived
from .scene import Scene

#: how far a vertex may stand in front of a neighbouring face's plane, relative to the size
#: of its piece, and still count as convex there: coplanar faces (a quad split in two
#: triangles) come out about 1e-16 off after rounding; real dents are far larger
CONVEX_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Cells:
    """The convex cells of a scene.

    face_cell : (F,) int64 cell of each face, cells numbered in face order.
    cell_part : (C,) int64 part of each cell.
    cell_body : (C,) bool, True for a body (a closed convex piece), False for one polygon.
    cell_faces : (C,) int64 faces in each cell.
    cell_index : (C,) int64 number of each cell among its part's, from 0.
    part_names : the scene's part names; ``names`` are the cells' ``<part>/<k>``.
    """

    face_cell: np.ndarray
    cell_part: np.ndarray
    cell_body: np.ndarray
    cell_faces: np.ndarray
    cell_index: np.ndarray
    part_names: tuple

    @property
    def n_cells(self) -> int:
        return len(self.cell_part)

    @property
    def names(self) -> list:
        """The C names ``<part>/<k>`` (made when asked: a scan has a cell per triangle)."""
        return [f"{self.part_names[p]}/{k}"
                for p, k in zip(self.cell_part.tolist(), self.cell_index.tolist())]


@kernel
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@kernel
def _pieces(start, node, n_nodes, out):
    """Connected pieces of faces: faces sharing a node (a part's merged vertex) are joined.
    Writes each face's piece, numbered from 0 in order of first face; returns the count."""
    parent = np.arange(n_nodes)
    for f in range(len(start) - 1):
        a = _find(parent, node[start[f]])
        for k in range(start[f] + 1, start[f + 1]):
            b = _find(parent, node[k])
            if a != b:
                parent[b] = a
    label = np.full(n_nodes, -1, np.int64)
    count = 0
    for f in range(len(start) - 1):
        r = _find(parent, node[start[f]])
        if label[r] < 0:
            label[r] = count
            count += 1
        out[f] = label[r]
    return count


@kernel
def _concave_pieces(start, vert, positions, normal, pairs, piece, tol, out):
    """out[p] = True where some face g next to a face f (pairs (f, g) sharing an edge) has a
    vertex more than tol[p] in front of f's plane: piece p is not convex along that edge."""
    for i in range(len(pairs)):
        f, g = pairs[i, 0], pairs[i, 1]
        p = piece[f]
        if out[p]:
            continue
        s = start[f]
        n = start[f + 1] - s
        cx = cy = cz = 0.0
        for k in range(s, s + n):
            cx += positions[vert[k], 0]
            cy += positions[vert[k], 1]
            cz += positions[vert[k], 2]
        cx /= n
        cy /= n
        cz /= n
        for k in range(start[g], start[g + 1]):
            v = vert[k]
            d = (normal[f, 0] * (positions[v, 0] - cx) + normal[f, 1] * (positions[v, 1] - cy)
                 + normal[f, 2] * (positions[v, 2] - cz))
            if d > tol[p]:
                out[p] = True
                break


@kernel
def _group_bounds(positions, start, vert, group, lo, hi):
    """Rows g of lo and hi: the bounds of the vertices of the faces in group g."""
    for f in range(len(start) - 1):
        g = group[f]
        for k in range(start[f], start[f + 1]):
            v = vert[k]
            for c in range(3):
                x = positions[v, c]
                if x < lo[g, c]:
                    lo[g, c] = x
                if x > hi[g, c]:
                    hi[g, c] = x


def group_boxes(scene: Scene, group: np.ndarray, n_groups: int) -> np.ndarray:
    """(G, 2, 3) min and max corner of each group's vertices (``group`` per face)."""
    lo = np.full((n_groups, 3), np.inf)
    hi = np.full((n_groups, 3), -np.inf)
    _group_bounds(scene.positions, scene.poly_start, scene.poly_vert,
                  np.ascontiguousarray(group, dtype=np.int64), lo, hi)
    return np.stack([lo, hi], axis=1)


@derived
def cells(scene: Scene) -> Cells:
    """The scene's convex cells (see the module's docstring)."""
    F = scene.n_faces
    start, vert = scene.poly_start, scene.poly_vert
    sizes = np.diff(start)
    part_of_face = np.repeat(np.arange(len(scene.part_start) - 1), np.diff(scene.part_start))
    face_of_corner = np.repeat(np.arange(F), sizes)
    # a node is a merged vertex within one part: parts are never joined into one piece
    merged = merge_coincident(scene.positions)
    if len(scene.part_start) == 2:
        node = merged[vert]  # one part: the merged vertices themselves
    else:
        key = part_of_face[face_of_corner] * (int(merged.max()) + 1) + merged[vert]
        _, node = np.unique(key, return_inverse=True)
        node = node.reshape(-1).astype(np.int64)
    piece = np.empty(F, np.int64)
    n_pieces = _pieces(start, node, int(node.max()) + 1, piece)
    body = _closed_convex_pieces(scene, node, piece, n_pieces, face_of_corner)
    # cells in face order: one per body piece, one per face of any other piece
    # pieces are numbered in order of their first face
    first_face_of_piece = np.flatnonzero(np.diff(np.maximum.accumulate(piece),
                                                 prepend=-1))
    opens_cell = ~body[piece] | (first_face_of_piece[piece] == np.arange(F))
    face_cell = np.cumsum(opens_cell) - 1
    cell_first = np.flatnonzero(opens_cell)
    cell_part = part_of_face[cell_first]
    cell_body = body[piece[cell_first]]
    cell_faces = np.bincount(face_cell, minlength=len(cell_first)).astype(np.int64)
    # k counts the cells of each part from 0
    part_first_cell = np.searchsorted(cell_part, np.arange(len(scene.part_names)))
    k = np.arange(len(cell_first)) - part_first_cell[cell_part]
    return Cells(face_cell=face_cell.astype(np.int64), cell_part=cell_part,
                 cell_body=cell_body, cell_faces=cell_faces, cell_index=k.astype(np.int64),
                 part_names=tuple(scene.part_names))


@kernel
def _edge_keys(start, node, keys):
    """Per corner: its edge to the next corner of the face, as the undirected key * 2 + the
    direction bit; -1 for an edge from a node to itself."""
    n = np.int64(0)  # one more than the largest node
    for k in range(len(node)):
        n = larger(n, np.int64(node[k]) + 1)
    for f in range(len(start) - 1):
        s, e = start[f], start[f + 1]
        for k in range(s, e):
            a = node[k]
            b = node[k + 1] if k + 1 < e else node[s]
            if a == b:
                keys[k] = -1
            elif a < b:
                keys[k] = (a * n + b) * 2
            else:
                keys[k] = (b * n + a) * 2 + 1


@kernel
def _edge_pairs(sorted_keys, order, face_of_corner, piece, spoiled, pairs):
    """Walk the sorted edge keys: an edge used exactly once each way joins its two faces
    (both (f, g) and (g, f) written to pairs); any other use spoils its piece (not closed
    and consistently oriented). Returns the rows of pairs written."""
    m = len(sorted_keys)
    i = 0
    n_pairs = 0
    while i < m:
        j = i + 1
        while j < m and (sorted_keys[j] >> 1) == (sorted_keys[i] >> 1):
            j += 1
        if (sorted_keys[i] >= 0 and j - i == 2 and (sorted_keys[i] & 1) == 0
                and (sorted_keys[i + 1] & 1) == 1):
            f, g = face_of_corner[order[i]], face_of_corner[order[i + 1]]
            pairs[n_pairs, 0], pairs[n_pairs, 1] = f, g
            pairs[n_pairs + 1, 0], pairs[n_pairs + 1, 1] = g, f
            n_pairs += 2
        else:
            for k in range(i, j):
                spoiled[piece[face_of_corner[order[k]]]] = True
        i = j
    return n_pairs


def _closed_convex_pieces(scene, node, piece, n_pieces, face_of_corner) -> np.ndarray:
    """(n_pieces,) bool: closed, every edge used once each way, and convex along every edge."""
    start, vert = scene.poly_start, scene.poly_vert
    keys = np.empty(len(vert), np.int64)
    _edge_keys(start, node, keys)
    order = np.argsort(keys)
    spoiled = np.zeros(n_pieces, bool)
    pairs = np.empty((len(vert), 2), np.int64)
    n_pairs = _edge_pairs(keys[order], order, face_of_corner, piece, spoiled, pairs)
    # convex along every edge: the face across it lies behind this face's plane
    box = group_boxes(scene, piece, n_pieces)
    tol = CONVEX_TOLERANCE * np.linalg.norm(box[:, 1] - box[:, 0], axis=1)
    concave = spoiled.copy()
    _concave_pieces(start, vert, scene.positions, scene.unit_normals(), pairs[:n_pairs],
                    piece, tol, concave)
    return ~concave
