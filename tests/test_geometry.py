"""The shared kernels (geometry, grid, arrays) against slow, obviously correct numpy and
shapely references, on random convex polygons."""
import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from vrender.renderer.kernels import arrays as arrays_mod
from vrender.renderer.kernels import geometry as g
from vrender.renderer.kernels import grid
from vrender.renderer.tolerance import TOL, Tolerances

SETTINGS = settings(max_examples=naive.examples(40), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

coord = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)


@st.composite
def convex_polygons(draw, n_max=9):
    """(m, 3) float64 vertices of a planar convex polygon, counter-clockwise about its normal:
    a regular-ish polygon squashed, turned and moved at random."""
    m = draw(st.integers(3, n_max))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=m, max_size=m)))
    angle = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
    flat = np.column_stack([np.cos(angle), draw(st.floats(0.1, 1.0)) * np.sin(angle),
                            np.zeros(m)])
    q, _ = np.linalg.qr(draw(arrays(np.float64, (3, 3), elements=st.floats(-1, 1))) +
                        3 * np.eye(3))
    return flat @ q.T * draw(st.floats(0.01, 2.0)) + draw(arrays(np.float64, 3,
                                                                 elements=coord))


@st.composite
def meshes(draw):
    """Points and CSR faces (3 to 6 corners, any indices, repeats allowed)."""
    n_pts = draw(st.integers(3, 12))
    pts = draw(arrays(np.float64, (n_pts, 3), elements=coord))
    sizes = draw(st.lists(st.integers(3, 6), min_size=1, max_size=8))
    vert = np.array(draw(st.lists(st.integers(0, n_pts - 1), min_size=sum(sizes),
                                  max_size=sum(sizes))), np.int64)
    start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return pts, start, vert


def batch_of(polygons, extra=2):
    """Flat batch X (V, 4) with w = 1, A (V, 2), S, PV, F of the polygons, with room for
    ``extra`` more polygons (and their vertices) after them."""
    pts = np.concatenate(polygons)
    sizes = [len(p) for p in polygons]
    n_v, n_i = len(pts), sum(sizes)
    X = np.ones((n_v + 2 * extra, 4))
    X[:n_v, :3] = pts
    A = np.zeros((n_v + 2 * extra, 2))
    A[:n_v] = pts[:, :2] * 3.0 + 1.0
    S = np.zeros(len(polygons) + extra + 1, np.int64)
    S[1:len(polygons) + 1] = np.cumsum(sizes)
    PV = np.zeros(n_i + 2 * n_i + 4 * extra, np.int64)
    PV[:n_i] = np.arange(n_i)
    F = np.zeros(len(polygons) + extra, np.int64)
    F[:len(polygons)] = 10 + np.arange(len(polygons))
    return X, A, S, PV, F


def shoelace(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


# ---- Newell normals ---------------------------------------------------------------------

@SETTINGS
@given(meshes())
def test_newell_normals_are_the_reference_sums(mesh):
    pts, start, vert = mesh
    out = g.newell_normals(pts, start, vert)
    for f in range(len(start) - 1):
        ref, _ = naive._plane(pts[vert[start[f]:start[f + 1]]])
        np.testing.assert_allclose(out[f], ref, rtol=1e-12, atol=1e-12)


@SETTINGS
@given(meshes())
def test_a_faces_plane_holds_its_unit_normal_and_passes_through_its_centre(mesh):
    """face_normals_and_planes: the same unit normals whether the planes are asked for or
    not, and each plane's offset the normal's dot product with the face's centroid
    (face_centroids), to the bit."""
    pts, start, vert = mesh
    unit, plane = g.face_normals_and_planes(pts, start, vert)
    assert np.array_equal(unit, g.unit_face_normals(pts, start, vert))
    assert np.array_equal(plane[:, :3], unit)
    c = g.face_centroids(pts, start, vert)
    offset = unit[:, 0] * c[:, 0] + unit[:, 1] * c[:, 1] + unit[:, 2] * c[:, 2]
    assert np.array_equal(plane[:, 3], offset)
    norms = np.linalg.norm(unit, axis=1)
    assert np.all((np.abs(norms - 1.0) < 1e-12) | (norms == 0.0))


@SETTINGS
@given(convex_polygons())
def test_newell_normal_is_twice_the_area_along_the_turning_axis(poly):
    m = len(poly)
    n = np.array(g.newell_normal(poly, np.arange(m), 0, m))
    fan = sum(np.cross(poly[k] - poly[0], poly[k + 1] - poly[0]) for k in range(1, m - 1))
    np.testing.assert_allclose(n, fan, rtol=1e-9, atol=1e-12)


@SETTINGS
@given(meshes())
def test_vertex_normal_sums_add_the_face_normals_in_face_order(mesh):
    pts, start, vert = mesh
    face_of = np.repeat(np.arange(len(start) - 1), np.diff(start))
    ref = np.zeros((len(pts), 3))
    np.add.at(ref, vert, g.newell_normals(pts, start, vert)[face_of])
    # the same additions in the same order: the same bits
    assert np.array_equal(g.vertex_normal_sums(pts, start, vert), ref)


@SETTINGS
@given(meshes(), st.floats(-300, 300))
def test_vertex_normals_are_unit_or_zero_and_scale_free(mesh, log_scale):
    pts, start, vert = mesh
    n = g.vertex_normals(pts, start, vert)
    length = np.linalg.norm(n, axis=1)
    assert np.all((np.abs(length - 1) < 1e-12) | (length == 0))
    unused = np.setdiff1d(np.arange(len(pts)), vert)
    assert not n[unused].any()
    scaled = g.vertex_normals(pts * 2.0 ** round(log_scale / 3), start, vert)
    np.testing.assert_allclose(scaled, n, atol=1e-9)


def test_vertex_normals_of_a_cube_point_along_the_diagonals():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4],
             [1, 5, 7, 3]]
    start = np.arange(0, 25, 4, dtype=np.int64)
    n = g.vertex_normals(corners, start, np.array(quads, np.int64).ravel())
    np.testing.assert_allclose(n, (corners - 0.5) * 2 / np.sqrt(3), atol=1e-15)


# ---- planes, boxes, splits, overlaps -------------------------------------------------------

@SETTINGS
@given(convex_polygons())
def test_plane_box_holds_the_unit_plane_and_the_exact_box(poly):
    X, A, S, PV, F = batch_of([poly])
    row = np.empty(g.PLANE_BOX_WIDTH)
    area2 = g.plane_box(X, S, PV, 0, row)
    normal = row[[g.PLANE_A, g.PLANE_B, g.PLANE_C]]
    whole = g.newell_normals(poly, np.array([0, len(poly)]), np.arange(len(poly)))
    assert area2 == np.sqrt(np.sum(whole * whole))
    assert abs(np.linalg.norm(normal) - 1.0) < 1e-12
    assert np.all(np.abs(poly @ normal + row[g.PLANE_D]) < 1e-12)
    assert row[g.XMIN] == poly[:, 0].min() and row[g.XMAX] == poly[:, 0].max()
    assert row[g.YMIN] == poly[:, 1].min() and row[g.YMAX] == poly[:, 1].max()
    assert row[g.ZMIN] == poly[:, 2].min() and row[g.ZMAX] == poly[:, 2].max()


@SETTINGS
@given(convex_polygons(), arrays(np.float64, 3, elements=st.floats(-1, 1)),
       st.floats(-0.5, 0.5), st.sampled_from([0.0, 1e-9, 1e-3]))
def test_split_by_plane_keeps_area_orientation_faces_and_sides(poly, normal, offset, eps):
    assume(np.linalg.norm(normal) > 0.1)
    a, b, c = normal / np.linalg.norm(normal)
    d = offset - (a * poly[:, 0] + b * poly[:, 1] + c * poly[:, 2]).mean()
    dist = poly @ (a, b, c) + d
    # a polygon the plane cuts by more than the rounding of the distances: a plane through
    # the polygon's own plane leaves only rounding noise, whose signs say nothing, and the
    # backends classify such a polygon as on the plane before they would split it
    noise = 1e-12 * (1.0 + np.abs(poly).max())
    assume(dist.max() > eps + noise and dist.min() < -eps - noise)
    X, A, S, PV, F = batch_of([poly])
    m = len(poly)
    nv = g.split_by_plane((X, A, S, PV, F), 0, (a, b, c, d), eps, m, 1,
                          (np.empty(m), np.empty(m, np.int64)))
    assert m <= nv <= m + 2
    assert F[1] == F[2] == F[0]
    above, below = (X[PV[S[k]:S[k + 1]], :3] for k in (1, 2))
    assert np.all(above @ (a, b, c) + d >= -eps - 1e-12)
    assert np.all(below @ (a, b, c) + d <= eps + 1e-12)
    n0 = np.array(g.newell_normal(poly, np.arange(m), 0, m))
    whole = np.linalg.norm(n0)
    parts = 0.0
    for piece in (above, below):
        if len(piece) >= 3:
            n = np.array(g.newell_normal(piece, np.arange(len(piece)), 0, len(piece)))
            assert n @ n0 >= -1e-12 * whole * whole  # never turned over
            parts += np.linalg.norm(n)
    # vertices within eps of the plane go to both pieces: the pieces overlap in the slab
    assert abs(parts - whole) <= 1e-9 * whole + 8 * eps * np.ptp(poly, axis=0).max()
    # attributes follow the positions (affine here, w = 1)
    new = X[m:nv]
    np.testing.assert_allclose(A[m:nv], new[:, :2] * 3.0 + 1.0, atol=1e-9)


@SETTINGS
@given(convex_polygons(), convex_polygons())
def test_overlap_xy_is_a_positive_common_area(p, q):
    X, A, S, PV, F = batch_of([p, q], extra=0)
    common = shapely.Polygon(p[:, :2]).intersection(shapely.Polygon(q[:, :2])).area
    gap = shapely.Polygon(p[:, :2]).distance(shapely.Polygon(q[:, :2]))
    got = g.overlap_xy(X, S, PV, 0, 1, 0.0)
    if common > 1e-9:
        assert got
    if gap > 1e-9:
        assert not got
    assert got == g.overlap_xy(X, S, PV, 1, 0, 0.0)


def test_overlap_xy_ignores_touching_and_thin_overlaps():
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    X, A, S, PV, F = batch_of([square, square + [1, 0, 0]], extra=0)
    assert not g.overlap_xy(X, S, PV, 0, 1, 0.0)
    X, A, S, PV, F = batch_of([square, square + [1 - 1e-10, 0, 0]], extra=0)
    assert g.overlap_xy(X, S, PV, 0, 1, 0.0)
    assert not g.overlap_xy(X, S, PV, 0, 1, TOL.npc_on_plane)


@given(arrays(np.float64, st.integers(0, 6), elements=st.floats(-1e300, 1e300)))
def test_power_of_two_extent(values):
    s = g.power_of_two_extent(values)
    m = np.abs(values).max() if values.size else 0.0
    assert np.log2(s) == round(np.log2(s))
    assert (s == 1.0) if m == 0 else (m <= s < 2 * m)


# ---- the grid ------------------------------------------------------------------------------

@SETTINGS
@given(st.integers(1, 30).flatmap(lambda n: arrays(np.float64, (n, 2, 2), elements=coord)))
def test_grid_lists_every_polygon_in_every_cell_its_box_meets(corners):
    box = np.column_stack([corners[:, :, 0].min(1), corners[:, :, 0].max(1),
                           corners[:, :, 1].min(1), corners[:, :, 1].max(1)])
    gx0, gy0, cell, nx, ny = grid.grid_over(box, 1e-12)
    assert cell > 0 and nx * ny <= 4 * len(box) + 2 * (nx + ny) + 1
    head = -np.ones(nx * ny, np.int64)
    e_next = np.empty(0, np.int64)
    e_poly = np.empty(0, np.int64)
    ne = 0
    ranges = []
    for f, (x0, x1, y0, y1) in enumerate(box):
        r = grid.cell_range(x0, x1, y0, y1, gx0, gy0, cell, nx, ny)
        ranges.append(r)
        e_next, e_poly, ne = grid.grid_insert(head, e_next, e_poly, ne, f, *r, nx)
    listed = {}
    for c in range(nx * ny):
        e = head[c]
        while e >= 0:
            listed.setdefault(c, []).append(e_poly[e])
            e = e_next[e]
    for f, (i0, i1, j0, j1) in enumerate(ranges):
        # the box's corners are in its cells' span
        assert gx0 + i0 * cell <= box[f, 0] + 1e-12 and box[f, 1] < gx0 + (i1 + 1) * cell
        assert gy0 + j0 * cell <= box[f, 2] + 1e-12 and box[f, 3] < gy0 + (j1 + 1) * cell
        cells = {j * nx + i for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)}
        assert cells == {c for c, fs in listed.items() if f in fs}
    assert ne == sum((i1 - i0 + 1) * (j1 - j0 + 1) for i0, i1, j0, j1 in ranges)


def test_xy_boxes_of_csr_points():
    xy = np.array([[0, 0], [2, 1], [1, 3], [5, 5], [4, 6], [6, 4.5]], float)
    box = grid.xy_boxes(xy, np.array([0, 3, 6]))
    assert box.tolist() == [[0, 2, 0, 3], [4, 6, 4.5, 6]]


# ---- growable arrays and tolerances --------------------------------------------------------

@pytest.mark.parametrize("grow, a", [
    (arrays_mod.grow_ints, np.arange(5, dtype=np.int64)),
    (arrays_mod.grow_floats, np.arange(5.0)),
    (arrays_mod.grow_rows, np.arange(10.0).reshape(5, 2)),
    (arrays_mod.grow_int_rows, np.arange(10, dtype=np.int64).reshape(5, 2)),
])
def test_grow_keeps_the_rows_and_returns_the_array_when_it_is_large_enough(grow, a):
    assert grow(a, 5) is a
    for need in (6, 100):
        b = grow(a, need)
        assert len(b) >= need and b.dtype == a.dtype and b.shape[1:] == a.shape[1:]
        assert np.array_equal(b[:5], a)


def test_tolerances_are_one_frozen_object_with_the_values_pictures_were_made_with():
    with pytest.raises(AttributeError):
        TOL.npc_on_plane = 1.0
    assert TOL == Tolerances()
    assert (TOL.npc_on_plane, TOL.edge_on, TOL.world_on_plane, TOL.plane_rounding,
            TOL.world_degenerate_area, TOL.eye_side, TOL.degenerate_area,
            TOL.coincident_decimals, TOL.planarity, TOL.convex_turn, TOL.winding,
            TOL.ear_area, TOL.sliver_width, TOL.clean_distance) == (
        1e-9, 1e-12, 1e-9, 1e-12, 1e-14, 1e-9, 4e-14, 9, 1e-5, 1e-9, 1e-6, 1e-12, 2.0, 1.415)


def test_a_mesh_without_normals_beside_one_with_them_gets_its_faces_normals(tmp_path, models):
    """glTF: the parts a file gives no normals, when other parts have them, get the
    area-weighted normals of their faces, close to the file's own for the same mesh."""
    import json
    import shutil

    from vrender.renderer.load import load_scene

    for f in (models / "khronos-suzanne").iterdir():
        shutil.copy(f, tmp_path / f.name)
    path = tmp_path / "Suzanne.gltf"
    doc = json.loads(path.read_text())
    bare = json.loads(json.dumps(doc["meshes"][0]))
    for prim in bare["primitives"]:
        del prim["attributes"]["NORMAL"]
    doc["meshes"].append(bare)
    doc["nodes"].append({"mesh": 1, "name": "bare", "translation": [3.0, 0.0, 0.0]})
    doc["scenes"][0]["nodes"].append(1)
    path.write_text(json.dumps(doc))
    scene = load_scene(str(path))
    assert len(scene.part_names) == 2
    first, second = np.split(scene.vertex_normals, 2)
    assert np.allclose(np.linalg.norm(second, axis=1), 1.0)
    # the same mesh: the normals of its faces agree with the file's smooth normals
    assert np.median(np.einsum("ij,ij->i", first, second)) > 0.95
