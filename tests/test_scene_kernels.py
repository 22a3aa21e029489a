"""The per-scene kernels (make_scene's checks, closedness, coincident vertices, face tables,
outline joints) against plain numpy statements of the same definitions."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from scenes_for_tests import box, scene_from, uv_sphere
from vrender.renderer.kernels import geometry as g
from vrender.renderer.shading import outline
from vrender.renderer.shading.normals import ANGLE_TOLERANCE, DEFAULT_CREASE_DEGREES
from vrender.renderer.model.scene import MIN_EXTENT, make_scene
from vrender.renderer.tolerance import TOL

SETTINGS = settings(max_examples=naive.examples(40), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
coord = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)


@st.composite
def meshes(draw):
    """Points (a few repeated exactly) and CSR faces of 3 to 6 corners over them."""
    n_pts = draw(st.integers(3, 12))
    pts = draw(arrays(np.float64, (n_pts, 3), elements=coord))
    copies = draw(st.lists(st.integers(0, n_pts - 1), max_size=4))
    pts = np.vstack([pts, pts[copies]]) if copies else pts
    sizes = draw(st.lists(st.integers(3, 6), min_size=1, max_size=10))
    vert = np.array(draw(st.lists(st.integers(0, len(pts) - 1), min_size=sum(sizes),
                                  max_size=sum(sizes))), np.int64)
    start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return pts, start, vert


def closed_meshes():
    """Closed oriented surfaces, as (points, start, vert): a box of quads, a sphere, the box
    with its vertices split per face (matched by position only)."""
    v, f = box()
    yield v, np.arange(0, 25, 4), np.asarray(f).reshape(-1)
    sphere = scene_from(*uv_sphere(6, 10))
    yield sphere.positions, sphere.poly_start, sphere.poly_vert
    faces = np.asarray(f)
    yield v[faces.reshape(-1)], np.arange(0, 25, 4), np.arange(24)


def edge_pairing_by_sorting(start, vert, ids) -> bool:
    """Every edge used once in each direction, by sorting the directed edges."""
    nxt = np.arange(1, len(vert) + 1)
    nxt[start[1:] - 1] = start[:-1]
    a, b = ids[vert], ids[vert[nxt]]
    if (a == b).any():
        return False
    directed = set()
    for e in zip(a.tolist(), b.tolist()):
        if e in directed:
            return False
        directed.add(e)
    return all((y, x) in directed for x, y in directed)


# ---- closedness ---------------------------------------------------------------------------

@SETTINGS
@given(meshes())
def test_edges_paired_is_the_sorting_test(mesh):
    pts, start, vert = mesh
    ids = np.arange(len(pts))
    assert g.edges_paired(start, vert, ids) == edge_pairing_by_sorting(start, vert, ids)
    # the vertices as they are, with or without their count
    assert g.edges_paired(start, vert) == edge_pairing_by_sorting(start, vert, ids)
    assert g.edges_paired(start, vert, None, len(pts)) == \
        edge_pairing_by_sorting(start, vert, ids)
    merged, _ = g.coincident_ids(pts)
    assert g.edges_paired(start, vert, merged) == edge_pairing_by_sorting(start, vert, merged)


def test_closed_surfaces_are_found_closed_and_a_flipped_face_is_not():
    from vrender.renderer.model.scene import is_closed_oriented

    for pts, start, vert in closed_meshes():
        assert is_closed_oriented(start, vert, pts)
        flipped = vert.copy()
        flipped[start[0]:start[1]] = flipped[start[0]:start[1]][::-1]
        assert not is_closed_oriented(start, flipped, pts)
        assert not is_closed_oriented(start[:-1], vert[:start[-2]], pts)


def test_a_fan_around_one_vertex_of_high_degree_is_paired():
    # a double cone of 200 triangles on each side: the apexes have degree 200
    n = 200
    ring = [(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n), 0.0)
            for k in range(n)]
    pts = np.array([(0, 0, 1.0), (0, 0, -1.0), *ring])
    top = [(0, 2 + k, 2 + (k + 1) % n) for k in range(n)]
    bottom = [(1, 2 + (k + 1) % n, 2 + k) for k in range(n)]
    vert = np.array(top + bottom, np.int64).reshape(-1)
    start = np.arange(0, len(vert) + 1, 3)
    assert g.edges_paired(start, vert, np.arange(len(pts)))
    assert g.edges_paired(start, vert)
    # a bound below the ids is refused, never written past
    assert not g.edges_paired(start, vert, None, len(pts) - 1)
    vert[:3] = vert[:3][::-1]
    assert not g.edges_paired(start, vert, np.arange(len(pts)))


@SETTINGS
@given(meshes(), st.integers(3, 9))
def test_coincident_ids_group_as_merge_coincident_does(mesh, decimals):
    pts = mesh[0]
    ids, n = g.coincident_ids(pts, decimals)
    ranks = g.merge_coincident(pts, decimals)
    assert n == ranks.max() + 1
    # the same partition: equal ids exactly where the ranks are equal
    assert np.array_equal(ids[:, None] == ids[None, :], ranks[:, None] == ranks[None, :])


@SETTINGS
@given(st.integers(0, 6), st.lists(st.integers(-4, 4), min_size=3, max_size=60),
       st.lists(st.sampled_from([0.0, 0.5, -0.5, 0.4999999, 0.5000001, 1e-3]), min_size=3,
                max_size=60))
def test_coincident_ids_round_as_numpy_rounds_at_the_quantum_edges(decimals, ks, fracs):
    """Coordinates on and beside the halves of the quantum 10^-decimals, and signed zeros:
    equal ids exactly where numpy's rounded rows (with -0.0 as 0.0) are equal, numbered in
    order of first appearance."""
    n = min(len(ks), len(fracs)) // 3 * 3
    q = 10.0 ** -decimals
    pts = ((np.array(ks[:n], float) + np.array(fracs[:n])) * q).reshape(-1, 3)
    pts = np.vstack([pts, -pts[::-1] * 0.0, pts[:1]])
    ids, n_ids = g.coincident_ids(pts, decimals)
    rounded = np.round(pts, decimals) + 0.0
    rows = [tuple(r) for r in rounded]
    first = {}
    expected = [first.setdefault(r, len(first)) for r in rows]
    assert n_ids == len(first)
    assert ids.tolist() == expected


@SETTINGS
@given(st.lists(st.integers(0, 9), max_size=80), st.integers(10, 14))
def test_grouping_by_key_is_a_stable_sort_with_every_key_a_run(keys, n_keys):
    from vrender.renderer.kernels.csr import group_by_key

    keys = np.array(keys, np.int64)
    order, start = group_by_key(keys, n_keys)
    assert np.array_equal(order, np.argsort(keys, kind="stable"))
    assert np.array_equal(np.diff(start), np.bincount(keys, minlength=n_keys))
    with pytest.raises(ValueError):
        group_by_key(np.array([0, n_keys]), n_keys)


@SETTINGS
@given(meshes(), st.sampled_from([0.0, 30.0, 45.0, 90.0, 180.0]))
def test_crease_normals_are_the_crease_angle_rule(mesh, crease):
    """Each corner's normal: the sum of the area-weighted normals of the faces at its
    position (rounded as coincident vertices are) whose unit normals meet its own face's
    within the crease angle, its own face always among them, made unit; the face's own unit
    normal when that sum is zero."""
    from vrender.renderer.shading.normals import crease_normals

    pts, start, vert = mesh
    out = crease_normals(pts, start, vert, crease)
    fn = g.newell_normals(g.normalised_points(pts), start, vert)
    length = np.linalg.norm(fn, axis=1)
    unit = np.divide(fn, length[:, None], out=np.zeros_like(fn), where=length[:, None] > 0)
    face_of = np.repeat(np.arange(len(start) - 1), np.diff(start))
    place = [tuple(r) for r in np.round(pts, TOL.coincident_decimals) + 0.0]
    cos_crease = math.cos(min(math.radians(crease) + ANGLE_TOLERANCE, math.pi))
    for k in range(len(vert)):
        f = face_of[k]
        at = [h for j, h in enumerate(face_of) if place[vert[j]] == place[vert[k]]]
        total = sum((fn[h] for h in at if h == f or unit[f] @ unit[h] >= cos_crease),
                    np.zeros(3))
        size = math.sqrt(total @ total)
        expected = total / size if size > 0 else unit[f]
        np.testing.assert_allclose(out[k], expected, rtol=0, atol=1e-12)


# ---- make_scene's one-pass checks ---------------------------------------------------------

@SETTINGS
@given(meshes())
def test_point_box_and_index_ranges_are_numpys(mesh):
    pts, start, vert = mesh
    lo, hi, bad = g.point_box(pts)
    assert bad == -1
    assert np.array_equal(lo, pts.min(axis=0)) and np.array_equal(hi, pts.max(axis=0))
    assert g.check_faces(pts, start, vert, lo, hi)[:3] == (vert.min(), vert.max(),
                                                           np.diff(start).min())


@SETTINGS
@given(meshes(), st.integers(-3, 3), st.sampled_from(["index", "offsets"]))
def test_the_face_checks_read_nothing_outside_and_report_what_is(mesh, shift, what):
    """Out-of-range indices and offsets are reported, never followed (a face they spoil is
    not called degenerate: make_scene refuses the scene for them first)."""
    pts, start, vert = mesh
    start, vert = start.copy(), vert.copy()
    if what == "index":
        vert[len(vert) // 2] = len(pts) + shift if shift >= 0 else shift
    else:
        start[len(start) // 2] = len(vert) + 5 + shift
    lo, hi, _ = g.point_box(pts)
    low, high, smallest, bad = g.check_faces(pts, start, vert, lo, hi)
    if what == "index":
        assert (low < 0) or (high >= len(pts))
    else:  # a face runs backwards, or the last one past the end
        assert smallest < 0 or start[-1] != len(vert)
    assert not bad[np.diff(start) < 0].any()


@SETTINGS
@given(meshes(), st.integers(-2, 2))
def test_the_pass_over_triangles_answers_as_the_pass_over_faces(mesh, shift):
    """check_faces of triangles (which reads no offsets) gives what its pass over CSR faces
    gives for the same triangles, a corner out of range or negative included."""
    pts, _, vert = mesh
    vert = vert[:len(vert) - len(vert) % 3].copy()
    if shift:
        vert[len(vert) // 2] = len(pts) - 1 + shift if shift > 0 else shift
    start = np.arange(0, len(vert) + 1, 3)
    lo, hi, _ = g.point_box(pts)
    by_triangles = g.check_faces(pts, start, vert, lo, hi, triangles=True)
    by_faces = g.check_faces(pts, start, vert, lo, hi)
    assert by_triangles[:3] == by_faces[:3]
    assert np.array_equal(by_triangles[3], by_faces[3])


def test_the_triangle_test_answers_as_the_whole_sum_of_squares():
    """``degenerate_triangle`` decides most faces by the square of one component: its
    answers are those of the test on the sum of all three squares, at a bound that cuts
    through the faces' areas and at bounds equal to a face's own."""
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(60, 3))
    pts[:20, 2] = 0.0  # faces in the plane z = 0, and faces across it
    tri = rng.integers(0, 60, size=(3000, 3))
    tri[:400] = rng.integers(0, 20, size=(400, 3))
    a, b, d = pts[tri[:, 0]], pts[tri[:, 1]], pts[tri[:, 2]]
    u, w = b - a, d - a
    unit = 0.37
    n = np.stack([(u[:, 1] * w[:, 2] - u[:, 2] * w[:, 1]) * unit,
                  (u[:, 2] * w[:, 0] - u[:, 0] * w[:, 2]) * unit,
                  (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]) * unit], axis=1)
    sums = n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1] + n[:, 2] * n[:, 2]
    repeated = (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 2] == tri[:, 0])
    for bound in [float(np.sqrt(np.median(sums)))] + [float(np.sqrt(x)) for x in sums[:40]]:
        expected = repeated | (sums <= bound * bound)
        got = [g.degenerate_triangle(pts, int(x), int(y), int(z), unit, bound)
               for x, y, z in tri]
        assert np.array_equal(got, expected)


def test_dropped_faces_move_each_part_back_by_those_dropped_before_it():
    """After make_scene drops degenerate faces, each part's offset counts the kept faces
    before it: parts wholly dropped, empty parts and the first and last faces included."""
    rng = np.random.default_rng(4)
    F = 300
    tri = np.arange(3 * F).reshape(F, 3)
    dropped = rng.random(F) < 0.3
    dropped[[0, 1, F - 1]] = True
    dropped[100:120] = True  # a part of its own below
    tri[dropped, 1] = tri[dropped, 0]  # a repeated corner: degenerate
    part_start = np.array([0, 2, 2, 50, 100, 120, 121, 250, F - 1, F])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = make_scene("parts", rng.normal(size=(3 * F, 3)), None, tri.reshape(-1),
                           part_start=part_start)
    assert scene.part_start.tolist() == [int((~dropped[:p]).sum()) for p in part_start]
    assert scene.n_faces == int((~dropped).sum())


def test_point_box_finds_the_first_point_that_is_not_finite():
    pts = np.zeros((1000, 3))
    pts[700, 2] = np.nan
    pts[401, 1] = -np.inf
    pts[999, 0] = 5.0
    lo, hi, bad = g.point_box(pts)
    assert bad == 401 and hi[0] == 5.0 and np.isfinite(lo).all()



@SETTINGS
@given(st.integers(1, 3 * 4096), st.lists(st.tuples(st.integers(0, 3 * 4096 - 1),
                                                   st.integers(0, 2),
                                                   st.sampled_from([np.nan, np.inf, -np.inf])),
                                         max_size=6), st.integers(0, 2 ** 32 - 1))
def test_the_box_of_points_over_chunks_is_numpys_of_the_finite_coordinates(n, spoiled, seed):
    """The box folded chunk by chunk on the render's threads is numpy's box of each column's
    finite values, and the first point with any coordinate not finite is found."""
    pts = np.random.default_rng(seed).normal(size=(n, 3)) * 10.0 ** np.arange(-1, 2)
    for row, column, value in spoiled:
        pts[row % n, column] = value
    lo, hi, bad = g.point_box(pts)
    finite = np.isfinite(pts)
    for c in range(3):
        column = pts[finite[:, c], c]
        assert lo[c] == (column.min() if len(column) else np.inf)
        assert hi[c] == (column.max() if len(column) else -np.inf)
    rows = np.flatnonzero(~finite.all(axis=1))
    assert bad == (rows[0] if len(rows) else -1)

@SETTINGS
@given(meshes())
def test_degenerate_faces_are_those_of_zero_area_or_a_repeated_corner(mesh):
    pts, start, vert = mesh
    # scenes spanning less than MIN_EXTENT are refused (their areas underflow)
    extent = float(np.ptp(pts, axis=0).max())
    assume(not 0.0 < extent < MIN_EXTENT)
    normals = g.newell_normals(g.normalised_points(pts), start, vert)
    area2 = np.sqrt(np.einsum("ij,ij->i", normals, normals))
    nxt = np.arange(1, len(vert) + 1)
    nxt[start[1:] - 1] = start[:-1]
    face_of = np.repeat(np.arange(len(start) - 1), np.diff(start))
    repeated = np.zeros(len(start) - 1, bool)
    repeated[face_of[vert == vert[nxt]]] = True
    expected = repeated | (area2 <= TOL.degenerate_area)
    # rounding may decide a face within a few ulps of the tolerance either way
    clear = np.abs(area2 - TOL.degenerate_area) > 1e-9 * TOL.degenerate_area
    assert np.array_equal(g.degenerate_faces(pts, start, vert)[clear], expected[clear])


def test_degenerate_faces_do_not_depend_on_the_scale():
    v, f = box()
    start, vert = np.arange(0, 25, 4), np.asarray(f).reshape(-1)
    sliver = np.vstack([v, [[0.5, 0.5, 1e-9], [0.5 + 1e-9, 0.5, 1e-9], [0.5, 0.5 + 1e-9, 1e-9]]])
    start = np.append(start, 27)
    vert = np.append(vert, [8, 9, 10])
    for k in (-460, -30, 0, 30, 460):
        assert g.degenerate_faces(sliver * 2.0 ** k, start, vert).tolist() == \
            [False] * 6 + [True]


@SETTINGS
@given(meshes())
def test_unit_face_normals_are_the_unit_newell_normals(mesh):
    pts, start, vert = mesh
    expected = g.unit_vectors(g.newell_normals(g.normalised_points(pts), start, vert))
    np.testing.assert_allclose(g.unit_face_normals(pts, start, vert), expected, rtol=0,
                               atol=4e-16)
    # the box make_scene found is the box the kernel would find
    box = g.point_box(pts)[:2]
    assert np.array_equal(g.unit_face_normals(pts, start, vert, box),
                          g.unit_face_normals(pts, start, vert))


def base_colours_by_numpy(mats, face_material, face_colors, vertex_colors, start, vert):
    """Script 10.6.1's base colour of each face: the material's, or the face's own colour,
    with the mean of its vertices' colours in place of the RGB (alpha times the opacity)."""
    base = mats[face_material] if face_colors is None else face_colors.astype(np.float64)
    if vertex_colors is None:
        return base
    vc = vertex_colors.astype(np.float64)
    if vc.shape[1] == 3:
        vc = np.column_stack([vc, np.ones(len(vc))])
    mean = np.add.reduceat(vc[vert], start[:-1], axis=0) / np.diff(start)[:, None]
    return np.column_stack([mean[:, :3], mean[:, 3] * base[:, 3]])


@SETTINGS
@given(meshes(), st.integers(1, 3), st.booleans(), st.sampled_from([None, 3, 4]),
       st.integers(0, 2**32 - 1))
def test_face_base_colours_are_the_material_face_or_mean_vertex_colours(
        mesh, n_materials, per_face, vertex_width, seed):
    from vrender.renderer.model.scene import Material, Scene
    from vrender.renderer.shading.shade import face_base_colours, face_rgb

    pts, start, vert = mesh
    rng = np.random.default_rng(seed)
    n_faces = len(start) - 1
    materials = tuple(Material(diffuse=tuple(rng.random(3)), transparency=float(rng.random()))
                      for _ in range(n_materials))
    face_material = rng.integers(0, n_materials, n_faces).astype(np.int32)
    face_colors = rng.random((n_faces, 4)).astype(np.float32) if per_face else None
    vertex_colors = (rng.random((len(pts), vertex_width)).astype(np.float32)
                     if vertex_width else None)
    scene = Scene(name="s", positions=pts, poly_start=start, poly_vert=vert,
                  face_material=face_material, materials=materials,
                  face_colors=face_colors, vertex_colors=vertex_colors, closed=False)
    mats = np.array([[*m.diffuse, 1.0 - m.transparency] for m in materials])
    expected = base_colours_by_numpy(mats, face_material, face_colors, vertex_colors, start,
                                     vert)
    np.testing.assert_allclose(face_base_colours(scene), expected, rtol=1e-15, atol=0)
    assert np.array_equal(face_rgb(scene), face_base_colours(scene)[:, :3])


@SETTINGS
@given(meshes())
def test_face_centroids_and_corner_faces(mesh):
    pts, start, vert = mesh
    expected = np.add.reduceat(pts[vert], start[:-1], axis=0) / np.diff(start)[:, None]
    np.testing.assert_allclose(g.face_centroids(pts, start, vert), expected, rtol=0,
                               atol=1e-15)
    assert np.array_equal(g.corner_faces(start),
                          np.repeat(np.arange(len(start) - 1), np.diff(start)))


# ---- outline joints -----------------------------------------------------------------------

def joints_by_pairs(scene, crease):
    """The faces each face continues smoothly, from every pair of corners at a common
    vertex: within sqrt(2) times the crease angle at one shared vertex, within the angle at
    more (the definition in outline.smooth_joints and outline.continues)."""
    ids = g.merge_coincident(scene.positions)[scene.poly_vert]
    face_of = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
    unit = scene.unit_normals()
    angle = math.radians(crease) + ANGLE_TOLERANCE
    cos_edge, cos_vertex = math.cos(angle), math.cos(min(math.sqrt(2) * angle, math.pi))
    count: dict = {}
    for a in range(len(ids)):
        for b in range(len(ids)):
            f, h = face_of[a], face_of[b]
            if ids[a] == ids[b] and f != h:
                count[f, h] = count.get((f, h), 0) + 1
    out = [[] for _ in range(scene.n_faces)]
    for (f, h), n in sorted(count.items()):
        d = unit[f] @ unit[h]
        if d >= cos_vertex and (n == 1 or d >= cos_edge):
            out[f].append(h)
    return out


@SETTINGS
@given(meshes(), st.sampled_from([DEFAULT_CREASE_DEGREES, 10.0, 80.0]))
def test_smooth_joints_are_the_pairs_of_corners_definition(mesh, crease):
    import warnings

    from vrender.renderer.errors import SceneError
    from vrender.renderer.model.scene import make_scene

    pts, start, vert = mesh
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scene = make_scene("m", pts, start, vert)
    except SceneError:
        return  # every face degenerate
    assert continued(scene, crease) == joints_by_pairs(scene, crease)


def continued(scene, crease):
    """The faces each face continues, asked of ``outline.continues`` for every other face."""
    n = scene.n_faces
    f, h = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    other = f != h
    f, h = f[other], h[other]
    yes = outline.continues(outline.smooth_joints(scene, crease), f, h)
    return [h[(f == k) & yes].tolist() for k in range(n)]


def test_smooth_joints_of_a_sphere_join_every_face_to_its_neighbours():
    sphere = scene_from(*uv_sphere(8, 12))
    got = continued(sphere, DEFAULT_CREASE_DEGREES)
    assert got == joints_by_pairs(sphere, DEFAULT_CREASE_DEGREES)
    assert min(len(n) for n in got) >= 3


@pytest.mark.parametrize("size, message", [(1e-300, "spans only"), (1e300, "beyond")])
def test_a_scene_too_small_or_too_large_for_areas_is_refused_in_one_line(size, message):
    """Its area unit underflows or overflows: the face checks run before make_scene refuses
    the scene, and must not fail on their own first."""
    from vrender.renderer.errors import SceneError
    from vrender.renderer.model.scene import make_scene

    points = np.array([(0, 0, 0), (0, 0, size), (0, size, 0)], float)
    for faces in ([0, 1, 2], [0]):
        with pytest.raises(SceneError, match=message):
            make_scene("x", points, np.array([0, len(faces)]), np.array(faces))


@pytest.mark.parametrize("material", [-1, 2])
def test_a_face_material_beyond_the_materials_is_refused_in_one_line(material):
    """The base colour kernel reads the material table without bounds checks."""
    from vrender.renderer.errors import SceneError
    from vrender.renderer.model.scene import Material, make_scene

    points = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], float)
    vert = np.array([0, 1, 2, 0, 1, 3])
    with pytest.raises(SceneError, match=f"face 1 .* has material {material}, but there are 2"):
        make_scene("x", points, np.array([0, 3, 6]), vert, np.array([0, material]),
                   (Material(), Material(name="b")))


@SETTINGS
@given(st.integers(1, 12), st.integers(0, 2**32 - 1))
def test_triangles_without_offsets_are_checked_as_with_them(n_tri, seed):
    """make_scene with no offsets (every face a triangle) gives the scene its offsets give,
    degenerate triangles and out-of-range corners included."""
    from vrender.renderer.errors import SceneError
    from vrender.renderer.model.scene import make_scene

    rng = np.random.default_rng(seed)
    pts = rng.integers(-2, 3, (6, 3)).astype(float)  # coarse: repeats and zero areas
    vert = rng.integers(0, 7, 3 * n_tri)              # 6 is one past the last point
    start = np.arange(0, 3 * n_tri + 1, 3)
    lo, hi, _ = g.point_box(pts)
    fast = g.check_faces(pts, start, vert, lo, hi, True)
    general = g.check_faces(pts, start, vert, lo, hi)
    assert fast[:3] == general[:3] and np.array_equal(fast[3], general[3])
    outcomes = []
    for offsets in (None, start):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = make_scene("t", pts, offsets, vert)
            outcomes.append((scene.poly_start.tolist(), scene.poly_vert.tolist()))
        except SceneError as err:
            outcomes.append(str(err))
    assert outcomes[0] == outcomes[1]
