"""The convex cells of a scene (renderer/model/cells.py, Script 10.8.4 ``SplitCells``).

Within a part, faces joined by shared (coincident) vertices make a piece; a piece that is
closed, consistently oriented and convex along every edge is one cell, a *body* (Tietze's
theorem: it bounds a convex solid), as ``extract_bodies`` gives the 3-cells of a solid
complex; any other piece is a surface whose cells are its polygons (``extract_polygons``).
Cells are named ``<part>/<k>``, k counting the part's cells from 0 in face order.
"""
from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import vrender
from vrender.renderer.load import load_scene
from vrender.renderer.model import operations
from vrender.renderer.model.cells import cells, group_boxes
from vrender.renderer.model.scene import make_scene

from scenes_for_tests import box, scene_from

HOUSE = load_scene("house")
JEWEL = load_scene("jewel")


def boxes_scene(boxes, parts=None, name="boxes"):
    """A scene of closed boxes ((lo, hi) each), the boxes grouped into parts by ``parts``
    (a list of box counts; one part when None)."""
    verts, faces = [], []
    for lo, hi in boxes:
        v, f = box(lo, hi)
        faces += [list(np.add(q, len(verts))) for q in f]
        verts += list(v)
    start = np.arange(0, 4 * len(faces) + 1, 4)
    extra = {}
    if parts is not None:
        extra["part_start"] = np.concatenate([[0], np.cumsum(parts) * 6])
        extra["part_names"] = tuple(f"p{i}" for i in range(len(parts)))
    return make_scene(name, np.array(verts, float), start, np.concatenate(faces), **extra)


# ---- moved from tests/test_operations.py ----------------------------------------------------

def test_the_cells_of_an_mkpol_surface_are_its_polygons():
    c = operations.cells(HOUSE)
    assert c.n_cells == HOUSE.n_faces == 161 and not c.cell_body.any()
    assert c.names[:2] == ["front/0", "front/1"] and c.names[-1] == "ground/139"


def test_the_cells_of_convex_solids_are_bodies():
    c = operations.cells(JEWEL)
    assert c.names == ["convex1/0", "convex2/0", "convex3/0"] and c.cell_body.all()
    assert c.cell_faces.tolist() == [6, 18, 42]


def test_a_part_of_two_boxes_has_two_bodies_and_a_dented_box_only_polygons():
    v1, f1 = box((0, 0, 0), (1, 1, 1))
    v2, f2 = box((3, 0, 0), (4, 2, 1))
    two = scene_from(np.vstack([v1, v2]), list(f1) + [list(np.add(f, 8)) for f in f2])
    c = operations.cells(two)
    assert c.n_cells == 2 and c.cell_body.all() and c.cell_faces.tolist() == [6, 6]
    dented = trimesh.creation.box()
    dented.vertices[0] *= 0.2  # a corner pushed in: closed, but concave along its edges
    c = operations.cells(vrender.load(dented))
    assert c.n_cells == 12 and not c.cell_body.any()
    # a box made of triangles split per face, as glTF writers do, is still one body
    c = operations.cells(vrender.load(trimesh.creation.box().subdivide()))
    assert c.n_cells == 1 and c.cell_body.all()


@given(st.lists(st.tuples(st.floats(0.1, 2.0), st.floats(0.1, 2.0), st.floats(0.1, 2.0)),
                min_size=1, max_size=6), st.integers(0, 5))
def test_separate_boxes_in_one_part_are_one_body_each_until_one_is_dented(sizes, dent):
    verts, faces = [], []
    for i, size in enumerate(sizes):
        v, f = box((3.0 * i, 0, 0), (3.0 * i + size[0], size[1], size[2]))
        faces += [list(np.add(q, len(verts))) for q in f]
        verts += list(v)
    verts = np.array(verts)
    c = operations.cells(scene_from(verts, faces))
    assert c.n_cells == len(sizes) and c.cell_body.all()
    assert c.cell_faces.tolist() == [6] * len(sizes)
    # push one corner of one box inwards: its faces are no longer planar quads, so as
    # triangles the box is closed but concave, and its cells are its 12 triangles
    k = dent % len(sizes)
    tri = [t for q in faces for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]
    moved = verts.copy()
    lo, hi = moved[8 * k], moved[8 * k + 6]
    moved[8 * k] = lo + 0.4 * (hi - lo)
    c = operations.cells(scene_from(moved, tri))
    assert c.n_cells == 12 + (len(sizes) - 1) and c.cell_body.sum() == len(sizes) - 1


# ---- what makes a piece a body -------------------------------------------------------------

def test_boxes_touching_along_a_face_are_one_body_each_in_their_own_parts_only():
    """Parts are never joined into one piece: two unit boxes side by side (four vertices in
    common) are two bodies as two parts; as one part they are one piece whose shared square
    is used by four faces, not closed as one solid, so its cells are its 12 polygons."""
    side_by_side = [((0, 0, 0), (1, 1, 1)), ((1, 0, 0), (2, 1, 1))]
    two_parts = cells(boxes_scene(side_by_side, parts=[1, 1]))
    assert two_parts.names == ["p0/0", "p1/0"] and two_parts.cell_body.all()
    one_part = cells(boxes_scene(side_by_side))
    assert one_part.n_cells == 12 and not one_part.cell_body.any()


def test_an_open_box_and_a_box_with_one_face_turned_are_surfaces_of_polygons():
    v, f = box()
    opened = cells(scene_from(v, f[1:]))
    assert opened.n_cells == 5 and not opened.cell_body.any()
    turned = [list(q) for q in f]
    turned[2] = turned[2][::-1]  # inconsistently oriented: an edge used twice the same way
    c = cells(scene_from(v, turned))
    assert c.n_cells == 6 and not c.cell_body.any()
    assert cells(scene_from(v, f)).cell_body.tolist() == [True]


@settings(max_examples=30, deadline=None)
@given(st.integers(-8, 12), st.floats(0.05, 0.45))
def test_convexity_is_judged_relative_to_the_size_of_the_piece(exponent, dent):
    """The same box at any scale is one body, and the same dent at any scale makes it
    polygons: the tolerance follows the piece's size, not an absolute length."""
    scale = 10.0 ** exponent
    v, f = box()
    tri = [t for q in f for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]
    assert cells(scene_from(v * scale, tri)).cell_body.tolist() == [True]
    dented = v.copy()
    dented[6] = dented[6] - dent  # the corner (1, 1, 1) pushed in along the diagonal
    c = cells(scene_from(dented * scale, tri))
    assert c.n_cells == 12 and not c.cell_body.any()


@pytest.mark.xfail(strict=True, reason=(
    "cells() joins faces at vertices merged by merge_coincident, which rounds the world "
    "coordinates to TOL.coincident_decimals = 9 absolute decimals: every corner of a box "
    "under 1e-9 across rounds to one point, its edges all collapse, and the closed convex "
    "box is taken for 6 separate polygons (the scene's closed test still says closed; the "
    "README's limit is a scene at least 1e-150 across)"))
@pytest.mark.parametrize("exponent", [-10, -40, -140])
def test_a_box_smaller_than_a_nanometre_is_still_one_body(exponent):
    v, f = box()
    scene = scene_from(v * 10.0 ** exponent, f)
    assert scene.closed
    assert cells(scene).cell_body.tolist() == [True]


# ---- numbering and the tables --------------------------------------------------------------

@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 3), st.booleans()), min_size=1, max_size=5),
       st.data())
def test_cells_are_numbered_in_face_order_from_zero_in_each_part(layout, data):
    """Parts of closed boxes (bodies) and of open ones (polygons), in any mix: a cell's
    faces are consecutive, its part is the part of its faces, k counts from 0 per part."""
    boxes, parts, open_faces = [], [], []
    x = 0.0
    for n_boxes, opened in layout:
        for _ in range(n_boxes):
            boxes.append(((x, 0.0, 0.0), (x + 1.0, 1.0, 1.0)))
            x += 2.0
        parts.append(n_boxes)
        open_faces.append(opened)
    scene = boxes_scene(boxes, parts)
    if any(open_faces):
        # drop the top face of every box of an opened part
        keep = np.ones(scene.n_faces, bool)
        first = 0
        for n_boxes, opened in zip(parts, open_faces):
            if opened:
                keep[[6 * (first + b) + 1 for b in range(n_boxes)]] = False
            first += n_boxes
        faces = [scene.poly_vert[scene.poly_start[i]:scene.poly_start[i + 1]]
                 for i in np.flatnonzero(keep)]
        sizes = np.array([5 if o else 6 for o in open_faces]) * np.array(parts)
        scene = make_scene("mixed", scene.positions, np.arange(0, 4 * len(faces) + 1, 4),
                           np.concatenate(faces), part_start=np.r_[0, np.cumsum(sizes)],
                           part_names=tuple(f"p{i}" for i in range(len(parts))))
    c = cells(scene)
    expected_cells = sum(5 * n if o else n for n, o in zip(parts, open_faces))
    assert c.n_cells == expected_cells
    assert c.cell_body.sum() == sum(n for n, o in zip(parts, open_faces) if not o)
    # faces in order: face_cell never goes down and steps by one
    assert c.face_cell[0] == 0 and set(np.diff(c.face_cell).tolist()) <= {0, 1}
    assert np.array_equal(c.cell_faces, np.bincount(c.face_cell))
    part_of_face = np.repeat(np.arange(len(parts)), np.diff(scene.part_start))
    assert np.array_equal(c.cell_part[c.face_cell], part_of_face)
    for p, name in enumerate(scene.part_names):
        mine = np.flatnonzero(c.cell_part == p)
        assert c.cell_index[mine].tolist() == list(range(len(mine)))
        assert [c.names[i] for i in mine] == [f"{name}/{k}" for k in range(len(mine))]
    assert np.array_equal(c.cell_faces[c.cell_body], np.full(c.cell_body.sum(), 6))
    assert cells(scene) is c  # found once, kept with the scene


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(3, 30), st.just(3)),
              elements=st.floats(-1e6, 1e6)), st.integers(1, 4), st.data())
def test_group_boxes_are_the_bounds_of_each_groups_vertices(points, n_groups, data):
    n = len(points)
    # triangles over the points, each given a group
    n_faces = n // 3
    group = np.array(data.draw(st.lists(st.integers(0, n_groups - 1), min_size=n_faces,
                                        max_size=n_faces)), np.int64)
    # group_boxes reads only the positions and the face table
    vert = data.draw(st.permutations(range(n)))[:3 * n_faces]

    class Faces:
        positions = points
        poly_start = np.arange(0, 3 * n_faces + 1, 3, dtype=np.int64)
        poly_vert = np.asarray(vert, np.int64)

    got = group_boxes(Faces, group, n_groups)
    for g in range(n_groups):
        mine = Faces.poly_vert.reshape(-1, 3)[group == g].ravel()
        if len(mine):
            assert np.array_equal(got[g, 0], points[mine].min(axis=0))
            assert np.array_equal(got[g, 1], points[mine].max(axis=0))
        else:  # an empty group's box is empty: min +inf, max -inf
            assert np.all(got[g, 0] == np.inf) and np.all(got[g, 1] == -np.inf)
