"""Depth-sort (§10.3.3, Scripts 10.3.2-10.3.6): painting its order is the visible surface."""
import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from vrender.renderer.model.batch import Polys
from vrender.renderer.hsr.depthsort import depth_sort
from vrender.renderer.kernels.geometry import fan_triangles
from vrender.renderer.stages import project, raster

SETTINGS = settings(max_examples=naive.examples(20), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

free_xy = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)
free_z = st.floats(0.0, 1.0, allow_nan=False, allow_subnormal=False)
# coordinates on a coarse lattice: shared vertices, shared edges, coplanar and touching faces
snapped = st.integers(-4, 4).map(lambda k: k / 4.0)
snapped_z = st.integers(0, 4).map(lambda k: k / 4.0)


@st.composite
def soups(draw, xy=free_xy, z=free_z, max_n=10):
    n = draw(st.integers(1, max_n))
    pts = draw(arrays(np.float64, (n, 3, 2), elements=xy))
    depth = draw(arrays(np.float64, (n, 3, 1), elements=z))
    return naive.triangles(np.concatenate([pts, depth], axis=2))


def assert_paints_visible_surface(polys, n=48):
    out, stats = depth_sort(polys)
    bad = naive.compare(polys, out, n)
    assert not bad.any(), f"{bad.sum()} pixels differ; stats {stats}"
    return out, stats


@SETTINGS
@given(soups())
def test_painting_the_order_gives_the_nearest_surface_on_random_soups(polys):
    """Soups include intersecting triangles and cyclic overlaps; edges' pixels are left out."""
    assert_paints_visible_surface(polys)


@SETTINGS
@given(soups(xy=snapped, z=snapped_z, max_n=8))
def test_shared_vertices_edges_and_coplanar_faces_need_no_explosion(polys):
    assert_paints_visible_surface(polys)


@pytest.mark.parametrize("seed", range(4))
def test_dense_interpenetrating_soup(seed):
    polys = naive.random_soup(60, 0.35, seed)
    out, stats = assert_paints_visible_surface(polys, 64)
    assert stats["splits"] > 0 and stats["unresolved"] == 0


def test_three_sticks_are_cyclic_and_come_out_right_after_a_split():
    sticks = naive.three_sticks()
    for perm in itertools.permutations(range(3)):
        assert naive.compare(sticks, sticks.select(np.array(perm)), 64).any(), \
            "the scene must have no valid order without splitting"
    out, stats = assert_paints_visible_surface(sticks, 64)
    assert stats["splits"] >= 1 and stats["unresolved"] == 0
    assert sorted(set(out.face.tolist())) == [0, 1, 2]


def test_two_piercing_triangles_are_split_along_their_intersection():
    tri = np.array([[[-0.8, -0.5, 0.2], [0.8, -0.5, 0.2], [0.0, 0.8, 0.8]],
                    [[-0.8, 0.5, 0.2], [0.8, 0.5, 0.2], [0.0, -0.8, 0.8]]])
    polys = naive.triangles(tri)
    out, stats = assert_paints_visible_surface(polys, 64)
    assert stats["splits"] >= 1


def test_stacked_squares_come_farthest_first():
    sq = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    zs = [0.8, 0.2, 0.5]
    pts = np.concatenate([np.column_stack([sq + 0.1 * k, np.full(4, z)])
                          for k, z in enumerate(zs)])
    xyzw = np.ones((12, 4))
    xyzw[:, :3] = pts
    polys = Polys(xyzw, pts.copy(), np.arange(0, 13, 4), np.arange(12), np.arange(3), "npc")
    out, stats = depth_sort(polys)
    assert out.face.tolist() == [1, 2, 0]
    assert stats["splits"] == 0 and stats["n_out"] == 3


def test_a_closed_convex_mesh_seen_from_outside_needs_no_split():
    world = naive.convex_sphere(24, 16)
    polys = naive.to_npc_like(world, np.array([0.3, -0.4, 1.0, 0.0]))
    out, stats = assert_paints_visible_surface(polys, 64)
    assert stats["splits"] == 0 and stats["unresolved"] == 0


def test_splits_keep_area_faces_and_interpolate_attributes_perspective_correctly():
    # vertices at different clip w: along a cut edge, attributes are affine in clip space,
    # so a cut at image parameter t takes them at s = t w_a / ((1 - t) w_b + t w_a)
    tri = np.array([[[-0.8, -0.5, 0.2], [0.8, -0.5, 0.2], [0.0, 0.8, 0.8]],
                    [[-0.8, 0.5, 0.2], [0.8, 0.5, 0.2], [0.0, -0.8, 0.8]]])
    polys = naive.triangles(tri)
    w = np.array([1.0, 2.0, 4.0, 1.5, 3.0, 0.5])
    polys.xyzw[:, 3] = w
    attr = np.column_stack([np.ones(6), np.arange(6.0)])
    polys = polys.replace(attr=attr)
    out, stats = depth_sort(polys)
    assert stats["splits"] >= 1
    assert np.isclose(naive.polygon_areas_xy(out).sum(), naive.polygon_areas_xy(polys).sum())
    assert sorted(set(out.face.tolist())) == [0, 1]
    new = np.arange(polys.n_vertices, out.n_vertices)
    assert len(new) > 0
    for v in new:
        # the cut vertex lies on an edge of the triangle its pieces come from
        found = False
        owner = np.repeat(np.arange(out.n_faces), np.diff(out.start))[np.argmax(out.vert == v)]
        for f in [out.face[owner]]:
            for i in range(3):
                a, b = 3 * f + i, 3 * f + (i + 1) % 3
                pa, pb = polys.xyzw[a, :3], polys.xyzw[b, :3]
                t = np.dot(out.xyzw[v, :3] - pa, pb - pa) / np.dot(pb - pa, pb - pa)
                if 0 < t < 1 and np.allclose(pa + t * (pb - pa), out.xyzw[v, :3],
                                                rtol=0, atol=1e-12):
                    s = t * w[a] / ((1 - t) * w[b] + t * w[a])
                    assert np.allclose(out.attr[v], (1 - s) * attr[a] + s * attr[b])
                    assert np.isclose(1 / out.xyzw[v, 3], (1 - t) / w[a] + t / w[b])
                    found = True
        assert found


def test_degenerate_polygons_go_first_and_cover_nothing():
    tri = np.array([[[-0.5, -0.5, 0.5], [0.5, -0.5, 0.5], [0.0, 0.5, 0.5]],
                    [[0.0, 0.0, 0.9], [0.0, 0.0, 0.9], [0.0, 0.0, 0.9]]])
    out, stats = depth_sort(naive.triangles(tri))
    assert stats["degenerate"] == 1 and out.face.tolist() == [1, 0]


def test_same_input_gives_identical_arrays():
    polys = naive.random_soup(300, 0.15, 7)
    a, sa = depth_sort(polys)
    b, sb = depth_sort(polys)
    for name in ("xyzw", "attr", "start", "vert", "face"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert {k: v for k, v in sa.items() if k != "seconds"} == \
        {k: v for k, v in sb.items() if k != "seconds"}


def test_pair_tests_grow_like_the_scene_not_its_square():
    """A soup of small triangles of bounded depth complexity: few pair tests per polygon."""
    small = naive.random_soup(4000, 0.01, 3)
    out, stats = depth_sort(small)
    assert stats["pair_tests"] < 10 * small.n_faces
    assert stats["n_in"] == 4000 and stats["n_out"] == out.n_faces


def test_rejects_world_space():
    with pytest.raises(ValueError):
        depth_sort(naive.random_soup(3, 0.1, 0, space="world"))



@pytest.mark.parametrize("seed", range(3))
def test_painter_raster_of_the_order_matches_the_zbuffer(seed):
    """The pipeline's rasteriser: painting the order without a depth test gives the
    z-buffer's picture, but for pixels on edges."""
    n = 64
    polys = naive.random_soup(40, 0.3, seed)
    ws = project.window_workstation(n, n, 1.0)

    def faces_seen(batch, depth_test):
        tri, poly = fan_triangles(batch.start, batch.vert)
        frame = raster.rasterize(batch.xyzw, tri, n, n, depth_test=depth_test, workstation=ws)
        ids = frame.tri_id
        return np.where(ids >= 0, batch.face[poly[np.maximum(ids, 0)]], -1)

    out, _ = depth_sort(polys)
    zbuffer = faces_seen(polys, True)
    painted = faces_seen(out, False)
    col, row = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    pts = np.column_stack([(col.ravel() - ws.offset_x) / ws.scale_x,
                           (ws.offset_y - row.ravel()) / ws.scale_y])
    _, tied = naive.visible(polys, pts, tie=1e-5)  # float32 depths in the z-buffer
    skip = (tied | naive.near_edges(polys, pts, 2.0 / n)).reshape(n, n)
    assert np.array_equal(zbuffer[~skip], painted[~skip])


# ---- which pairs are split: only those that cross where their projections overlap --------

def overlap_corners(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k, 2) corners of the common part of two convex xy polygons (m, 2): the corners of
    each inside the other and the crossings of their edges (found independently of the
    kernel's clipping)."""
    def inside(points, poly):
        edge = np.roll(poly, -1, axis=0) - poly
        turn = np.sign(np.sum(poly[:, 0] * np.roll(poly, -1, axis=0)[:, 1]
                              - np.roll(poly, -1, axis=0)[:, 0] * poly[:, 1]))
        rel = points[:, None, :] - poly[None, :, :]
        cross = edge[None, :, 0] * rel[:, :, 1] - edge[None, :, 1] * rel[:, :, 0]
        return np.all(turn * cross >= -1e-12, axis=1)

    found = [a[inside(a, b)], b[inside(b, a)]]
    for p0, p1 in zip(a, np.roll(a, -1, axis=0)):
        for q0, q1 in zip(b, np.roll(b, -1, axis=0)):
            d = np.array([[p1[0] - p0[0], q0[0] - q1[0]], [p1[1] - p0[1], q0[1] - q1[1]]])
            if abs(np.linalg.det(d)) < 1e-15:
                continue
            s, t = np.linalg.solve(d, q0 - p0)
            if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
                found.append((p0 + s * (p1 - p0))[None])
    return np.concatenate(found)


def plane(tri: np.ndarray) -> np.ndarray:
    """Unit plane (a, b, c, d) of a triangle (3, 3), turned to c >= 0 (the eye's side)."""
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    n = n / np.linalg.norm(n) * (1.0 if n[2] >= 0 else -1.0)
    return np.append(n, -n @ tri.mean(axis=0))


def hull_area(points: np.ndarray) -> float:
    """Area of the convex hull of (k, 2) points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, points)))
    if len(pts) < 3:
        return 0.0

    def half(seq):
        chain = []
        for pt in seq:
            while len(chain) >= 2 and (
                    (chain[-1][0] - chain[-2][0]) * (pt[1] - chain[-2][1])
                    - (chain[-1][1] - chain[-2][1]) * (pt[0] - chain[-2][0])) <= 0:
                chain.pop()
            chain.append(pt)
        return chain[:-1]

    ring = np.array(half(pts) + half(pts[::-1]))
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def depth_gap(p: np.ndarray, q: np.ndarray):
    """(least, greatest) signed distance to q's plane of p's points over the common part of
    their projections, and that part's area (None when they do not overlap): the distance
    is affine there, so taken at its corners."""
    corners = overlap_corners(p[:, :2], q[:, :2])
    if len(corners) == 0:
        return None
    a, b, c, d = plane(p)
    z = -(a * corners[:, 0] + b * corners[:, 1] + d) / c
    gap = np.column_stack([corners, z]) @ plane(q)[:3] + plane(q)[3]
    return gap.min(), gap.max(), hull_area(corners)


#: a gap this far from the on-plane tolerance is decided the same way by any rounding
MARGIN = 1e-6

#: pairs of triangles of some size, neither seen nearly edge-on
steep_free_pairs = arrays(np.float64, (2, 3, 3), elements=st.floats(
    -1.0, 1.0, allow_nan=False, allow_subnormal=False)).filter(
    lambda t: all(np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0])) > 1e-3
                  and abs(plane(tri)[2]) > 0.05 for tri in t))


@SETTINGS
@given(steep_free_pairs)
def test_the_overlap_sides_are_the_signs_of_the_depth_gap_at_its_corners(tris):
    from vrender.renderer.hsr.depthsort import sides_over_overlap

    xyzw = np.ones((6, 4))
    xyzw[:, :3] = tris.reshape(6, 3)
    front, behind = sides_over_overlap(xyzw, np.array([0, 3, 6]), np.arange(6), 0, 1,
                                       plane(tris[1]), 1e-9, np.empty((12, 3)),
                                       np.empty((12, 3)))
    gap = depth_gap(tris[0], tris[1])
    if gap is None:
        assert not front and not behind
        return
    least, greatest, area = gap
    if greatest < -MARGIN:
        assert not front
    if least > MARGIN:
        assert not behind
    # a common part of no area (projections that touch) may come out empty
    if area > MARGIN:
        assert front == (greatest > MARGIN) or abs(greatest) <= MARGIN
        assert behind == (least < -MARGIN) or abs(least) <= MARGIN


@SETTINGS
@given(steep_free_pairs)
def test_two_triangles_are_split_only_when_they_cross_where_they_overlap(tris):
    """Each may straddle the other's plane (Script 10.3.2's tests fail both ways) without
    crossing it over their common projection: then one is painted first, uncut."""
    gap = depth_gap(tris[0], tris[1])
    out, stats = assert_paints_visible_surface(naive.triangles(tris), 64)
    if gap is None or gap[0] > MARGIN or gap[1] < -MARGIN:
        assert stats["splits"] == 0
    elif gap[0] < -MARGIN and gap[1] > MARGIN and gap[2] > MARGIN:
        # projections that only touch do not conflict, whatever their depths
        assert stats["splits"] >= 1
