"""The example house of §10.8.2 (Scripts 10.8.1 and 10.8.2).

Walls are 2D MKPOL complexes embedded in 3D and turned into place; PLaSM's ``~`` composes
right to left, so ``T:1:14 ~ R:<1,2>:(PI/2) ~ R:<2,3>:(PI/2) ~ EMBED:1`` embeds first and
translates last. Each MKPOL cell is the convex hull of its listed points, counter-clockwise,
so faces keep the orientation the script gives them: the front wall (x = 14) and the side
wall at y = 0 face out of the house, the back wall (x = 0) and the side wall at y = 10 face
into it, the ground faces up. The house is an open surface, rendered two-sided.
"""
from __future__ import annotations

import math

import numpy as np

from vrender.renderer.kernels.geometry import convex_hull_2d
from vrender.renderer.model.scene import Material, make_scene

GOLD = Material(name="gold", diffuse=(0.73, 0.6, 0.1))
WHITE = Material(name="white", diffuse=(1.0, 1.0, 1.0))
BLUE = Material(name="blue", diffuse=(0.0, 0.0, 1.0))

# Script 10.8.1: points and 1-based cells of the front wall (10 x 7, a door and a window)
FRONT_POINTS = [(0, 0), (3, 0), (5, 0), (10, 0), (3, 5), (5, 5), (6, 5), (9, 5), (0, 7),
                (5.5, 7), (10, 7), (6, 2), (9, 2)]
FRONT_CELLS = [(1, 2, 5, 9), (3, 12, 7, 10, 6), (3, 4, 12, 13), (4, 13, 8, 11), (5, 6, 9, 10),
               (7, 8, 10, 11)]

# ... and of the side wall (14 x 7, two windows)
SIDE_POINTS = [(14, 0), (7, 0), (0, 0), (10, 2), (8, 2), (5, 2), (3, 2), (10, 5), (8, 5),
               (5, 5), (3, 5), (14, 7), (7, 7), (0, 7)]
SIDE_CELLS = [(1, 4, 8, 12), (1, 2, 4, 5), (2, 5, 6, 9, 10, 13), (2, 3, 6, 7), (3, 7, 11, 14),
              (8, 9, 12, 13), (10, 11, 13, 14)]


def mkpol_2d(points, cells):
    """MKPOL of a 2D complex: each cell the CCW convex hull of its (1-based) points.

    Returns (n, 2) float64 points and a list of index arrays, one per cell.
    """
    pts = np.asarray(points, np.float64)
    faces = []
    for cell in cells:
        idx = np.asarray(cell, np.int64) - 1
        faces.append(idx[convex_hull_2d(pts[idx])])
    return pts, faces


def embed(points2d: np.ndarray) -> np.ndarray:
    """EMBED:1, (n, 2) -> (n, 3) with z = 0."""
    return np.column_stack([points2d, np.zeros(len(points2d))])


def rotation(i: int, j: int, angle: float) -> np.ndarray:
    """R:<i,j>:angle, the (3, 3) rotation in the plane of axes i and j (1-based), i towards j."""
    m = np.eye(3)
    c, s = math.cos(angle), math.sin(angle)
    # exact quarter turns, so that walls land exactly on x = 0 / 14 and y = 0 / 10
    c, s = round(c, 15) + 0.0, round(s, 15) + 0.0
    i, j = i - 1, j - 1
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def translation(axis: int, amount: float) -> np.ndarray:
    t = np.zeros(3)
    t[axis - 1] = amount
    return t


def _place(points3d, *steps):
    """Apply steps given left to right as in PLaSM (``a ~ b ~ c``), so the last runs first."""
    p = points3d
    for step in reversed(steps):
        p = p @ step.T if step.ndim == 2 else p + step
    return p


def gather_parts(parts):
    """The arrays ``make_scene`` takes for parts [(name, (V, 3) points, faces as index
    arrays into the points, material index of every face or of all)], in order:
    (positions, poly_start, poly_vert, face_material, part_start, part_names)."""
    positions, verts, sizes, face_mat, part_sizes, names = [], [], [], [], [], []
    offset = 0
    for name, pts, faces, mat in parts:
        mats = [mat] * len(faces) if np.isscalar(mat) else list(mat)
        positions.append(pts)
        for f, m in zip(faces, mats):
            verts.append(np.asarray(f) + offset)
            sizes.append(len(f))
            face_mat.append(m)
        offset += len(pts)
        part_sizes.append(len(faces))
        names.append(name)
    return (np.concatenate(positions), np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
            np.concatenate(verts), np.asarray(face_mat, np.int32),
            np.concatenate([[0], np.cumsum(part_sizes)]).astype(np.int64), tuple(names))


def _checkerboard():
    """Script 10.8.1's ground: 14 x 10 unit squares, white where floor(x) + floor(y) is even.

    pattern0:n = QUOTE of <1,-1> repeated n times, solid on [2k, 2k+1]; pattern1:n the
    complementary <-1,1>; white = pattern0 x pattern0 + pattern1 x pattern1.
    """
    xs, ys = np.arange(15.0), np.arange(11.0)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.column_stack([gx.ravel(), gy.ravel()])

    def at(i, j):
        return i * len(ys) + j

    white_cells, blue_cells = [], []
    for i in range(14):
        for j in range(10):
            quad = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]  # CCW, facing +z
            (white_cells if (i + j) % 2 == 0 else blue_cells).append(quad)
    return points, white_cells, blue_cells


def house():
    """The house_model of Script 10.8.2 as a Scene.

    Parts in order: front (x = 14), back (x = 0), side0 (y = 0), side1 (y = 10), ground
    (z = 0). Materials: gold (walls), white and blue (ground squares).
    """
    quarter = math.pi / 2
    r12, r23 = rotation(1, 2, quarter), rotation(2, 3, quarter)
    front_pts, front_faces = mkpol_2d(FRONT_POINTS, FRONT_CELLS)
    side_pts, side_faces = mkpol_2d(SIDE_POINTS, SIDE_CELLS)
    back_pts = np.array([(0, 0), (10, 0), (10, 7), (0, 7)], np.float64)  # CUBOID:<10,7>
    back_faces = [np.arange(4)]
    ground_pts, white_cells, blue_cells = _checkerboard()

    parts = [
        ("front", _place(embed(front_pts), translation(1, 14), r12, r23), front_faces, 0),
        ("back", _place(embed(back_pts), r12, r23), back_faces, 0),
        ("side0", _place(embed(side_pts), r23), side_faces, 0),
        ("side1", _place(embed(side_pts), translation(2, 10), r23), side_faces, 0),
        # ground: white squares then blue ones, as the two STRUCTs of Script 10.8.1
        ("ground", embed(ground_pts), white_cells + blue_cells,
         [1] * len(white_cells) + [2] * len(blue_cells)),
    ]
    positions, poly_start, verts, face_mat, part_start, names = gather_parts(parts)
    return make_scene("house", positions, poly_start, verts, face_mat, (GOLD, WHITE, BLUE),
                      part_start=part_start, part_names=names, closed=False)
