"""The convex solids of Script 10.3.1 (back-face culling): a cube and its "jewels".

    DEF Jewel (arg::IsPol) = R:<2,3>:(PI/4):arg & R:<3,1>:(PI/4):arg & R:<1,2>:(PI/4):arg;
    DEF convex1 = T:<1,2,3>:<-0.5,-0.5,-0.5>:(CUBOID:<1,1,1>);
    DEF convex2 = Jewel:convex1;
    DEF convex3 = Jewel:convex2;

A convex polyhedron is kept as the set of half-spaces n . x <= d bounding it; rotating it
rotates the normals, and ``&`` (intersection) joins the sets. The boundary is then computed
exactly from the half-spaces: every vertex is where three planes meet inside all others,
every face the vertices on one plane, ordered counter-clockwise about its outward normal.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from vrender.renderer.model.scene import Material, make_scene

from .house import gather_parts, rotation

# relative to the solid's size (about 1): well above rounding, well below any real feature
_TOL = 1e-9

COLORS = {
    "convex1": Material(name="convex1", diffuse=(0.85, 0.25, 0.2)),
    "convex2": Material(name="convex2", diffuse=(0.25, 0.7, 0.3)),
    "convex3": Material(name="convex3", diffuse=(0.25, 0.4, 0.9)),
}


def cube_halfspaces(size: float = 1.0):
    """Half-spaces of the cube of side ``size`` centred at the origin: (6, 3) normals, (6,) d."""
    normals = np.vstack([np.eye(3), -np.eye(3)])
    return normals, np.full(6, size / 2.0)


def rotate_halfspaces(normals, offsets, i, j, angle):
    """R:<i,j>:angle applied to a polyhedron given by half-spaces (normals rotate, d stays)."""
    return normals @ rotation(i, j, angle).T, offsets.copy()


def intersect(*halfspace_sets):
    """``&`` of convex polyhedra: the union of their half-spaces, duplicates removed."""
    normals = np.vstack([n for n, _ in halfspace_sets])
    offsets = np.concatenate([d for _, d in halfspace_sets])
    return unique_halfspaces(normals, offsets)


def unique_halfspaces(normals, offsets):
    length = np.linalg.norm(normals, axis=1)
    normals, offsets = normals / length[:, None], offsets / length
    keep_n, keep_d = [], []
    for n, d in zip(normals, offsets):
        if not any(np.allclose(n, m, atol=_TOL) and abs(d - e) <= _TOL
                   for m, e in zip(keep_n, keep_d)):
            keep_n.append(n)
            keep_d.append(d)
    return np.array(keep_n), np.array(keep_d)


def jewel(normals, offsets):
    """Jewel(P) = R<2,3>(pi/4) P & R<3,1>(pi/4) P & R<1,2>(pi/4) P."""
    a = math.pi / 4
    return intersect(rotate_halfspaces(normals, offsets, 2, 3, a),
                     rotate_halfspaces(normals, offsets, 3, 1, a),
                     rotate_halfspaces(normals, offsets, 1, 2, a))


def polyhedron(normals, offsets):
    """Boundary of the bounded polyhedron {x : normals @ x <= offsets}.

    Returns (V, 3) float64 vertices, and a list of int64 index arrays, one per face, each
    counter-clockwise seen from outside, and the index of each face's plane. Planes that touch
    the solid in fewer than three vertices (redundant ones) make no face.
    """
    n_planes = len(normals)
    triples = np.array(list(itertools.combinations(range(n_planes), 3)), np.int64)
    mats = normals[triples]
    det = np.linalg.det(mats)
    ok = np.abs(det) > 1e-12
    triples, mats = triples[ok], mats[ok]
    points = np.linalg.solve(mats, offsets[triples][:, :, None])[:, :, 0]
    inside = np.all(points @ normals.T <= offsets + _TOL, axis=1)
    points = points[inside]
    # several triples meet at one vertex where more than three planes do: merge them
    vertices = []
    for p in points:
        if not any(np.max(np.abs(p - q)) <= 1e-7 for q in vertices):
            vertices.append(p)
    vertices = np.array(vertices)
    on_plane = np.abs(vertices @ normals.T - offsets) <= 1e-7
    faces, planes = [], []
    for k in range(n_planes):
        idx = np.nonzero(on_plane[:, k])[0]
        if len(idx) < 3:
            continue
        n = normals[k]
        centre = vertices[idx].mean(axis=0)
        # in-plane frame (u, v) with u x v = n: increasing angle is counter-clockwise about n
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(helper, n)
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        rel = vertices[idx] - centre
        angle = np.arctan2(rel @ v, rel @ u)
        faces.append(idx[np.argsort(angle)])
        planes.append(k)
    return vertices, faces, planes


def convex_halfspaces(level: int):
    """Half-spaces of convex1 (level 1, the unit cube), convex2 or convex3."""
    normals, offsets = cube_halfspaces()
    for _ in range(level - 1):
        normals, offsets = jewel(normals, offsets)
    return normals, offsets


def _scene(name, solids):
    """Scene of solids [(part name, vertices, faces, material)], one part each."""
    positions, poly_start, verts, face_mat, part_start, names = gather_parts(
        [(part, pts, faces, k) for k, (part, pts, faces, _) in enumerate(solids)])
    return make_scene(name, positions, poly_start, verts, face_mat,
                      tuple(mat for *_, mat in solids), part_start=part_start,
                      part_names=names)


def convex_solid(level: int):
    """(V, 3) vertices and faces of convex<level>."""
    vertices, faces, _ = polyhedron(*convex_halfspaces(level))
    return vertices, faces


def convex(level: int):
    """Built-in scene convex1, convex2 or convex3: one closed convex solid."""
    name = f"convex{level}"
    pts, faces = convex_solid(level)
    return _scene(name, [(name, pts, faces, COLORS[name])])


def jewel_scene():
    """convex1, convex2 and convex3 side by side along x, centres 1.5 apart, as three parts.

    Each Jewel lies inside its R<2,3> copy, whose x extent is that of its argument, so every
    solid spans at most x in [-0.5, 0.5] about its centre and the gaps are at least 0.5.
    """
    solids = []
    for level in (1, 2, 3):
        name = f"convex{level}"
        pts, faces = convex_solid(level)
        solids.append((name, pts + np.array([1.5 * (level - 1), 0.0, 0.0]), faces, COLORS[name]))
    return _scene("jewel", solids)
