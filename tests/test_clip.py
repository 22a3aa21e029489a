"""Homogeneous clipping against the view volume (§10.3.2): property tests."""
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from vrender.renderer.stages import clip as clip_mod
from vrender.renderer.model.batch import Polys

coord = st.floats(-3.0, 3.0, allow_nan=False, width=32)


def polys_from(polygons, attr=None):
    """Clip-space batch from a list of (n, 4) arrays."""
    xyzw = np.concatenate(polygons).astype(float)
    sizes = [len(p) for p in polygons]
    start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    if attr is None:
        attr = xyzw.copy()  # carry the position itself: interpolation must reproduce it
    return Polys(xyzw=xyzw, attr=attr, start=start, vert=np.arange(len(xyzw), dtype=np.int64),
                 face=np.arange(len(polygons), dtype=np.int64), space="clip",
                 attr_names=("x", "y", "z", "w"))


def convex_polygon(draw, z=None, w_range=(1.0, 1.0)):
    n = draw(st.integers(3, 7))
    centre = np.array([draw(coord), draw(coord)])
    radius = draw(st.floats(0.05, 2.5))
    angles = np.sort(np.array([draw(st.floats(0, 2 * np.pi)) for _ in range(n)]))
    if np.min(np.diff(np.r_[angles, angles[0] + 2 * np.pi])) < 1e-3:
        angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    xy = centre + radius * np.c_[np.cos(angles), np.sin(angles)]
    zz = np.full(n, draw(st.floats(0.0, 1.0)) if z is None else z)
    return np.c_[xy, zz, np.ones(n)]


@st.composite
def flat_polygons(draw):
    """Convex polygons in planes z = const inside the depth range (parallel projection)."""
    return [convex_polygon(draw) for _ in range(draw(st.integers(1, 6)))]


@st.composite
def homogeneous_triangles(draw):
    """Triangles with arbitrary z and w, some of them reaching behind the eye (w < 0)."""
    tris = []
    for _ in range(draw(st.integers(1, 6))):
        rows = [[draw(coord), draw(coord), draw(st.floats(-2, 2)), draw(st.floats(-1.0, 3.0))]
                for _ in range(3)]
        tris.append(np.array(rows))
    return tris


def inside(xyzw, eps=1e-9):
    d = xyzw @ clip_mod.PLANES.T
    return np.all(d >= -eps * (1 + np.abs(xyzw).max(axis=1, keepdims=True)), axis=1)


@settings(max_examples=200, deadline=None)
@given(homogeneous_triangles())
def test_clipped_polygons_lie_inside_the_view_volume(tris):
    out, _ = clip_mod.clip(polys_from(tris), clip_mod.ALL)
    used = out.vert
    assert np.all(inside(out.xyzw[used]))
    assert np.all(np.diff(out.start) >= 3)


@settings(max_examples=200, deadline=None)
@given(homogeneous_triangles())
def test_attributes_are_interpolated_with_the_position(tris):
    out, _ = clip_mod.clip(polys_from(tris), clip_mod.ALL)
    assert np.allclose(out.attr[out.vert], out.xyzw[out.vert], atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(flat_polygons())
def test_clipping_keeps_exactly_the_area_inside(polygons):
    out, _ = clip_mod.clip(polys_from(polygons), clip_mod.ALL)
    box = shapely.box(-1, -1, 1, 1)
    by_face = {}
    for f in range(out.n_faces):
        by_face[int(out.face[f])] = shapely.Polygon(out.polygon(f)[:, :2]).area
    for i, p in enumerate(polygons):
        expected = shapely.Polygon(p[:, :2]).intersection(box).area
        assert by_face.get(i, 0.0) == pytest.approx(expected, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(homogeneous_triangles())
def test_in_front_of_the_eye_clipping_commutes_with_the_divide(tris):
    """For a triangle with w > 0 the projective image is convex: clipping then dividing
    gives the divided triangle's intersection with the NPC box."""
    tris = [t for t in tris if np.all(t[:, 3] > 0.05)]
    if not tris:
        return
    out, _ = clip_mod.clip(polys_from(tris), clip_mod.SIDES)
    box = shapely.box(-1, -1, 1, 1)
    got = {}
    for f in range(out.n_faces):
        q = out.polygon(f)
        got[int(out.face[f])] = shapely.Polygon(q[:, :2] / q[:, 3:]).area
    for i, t in enumerate(tris):
        expected = shapely.Polygon(t[:, :2] / t[:, 3:]).intersection(box).area
        assert got.get(i, 0.0) == pytest.approx(expected, abs=1e-7, rel=1e-7)


def test_polygons_inside_pass_through_untouched_and_in_order():
    tris = [np.array([[0, 0, 0.5, 1], [0.5, 0, 0.5, 1], [0, 0.5, 0.5, 1]], float) + k * 0.01
            for k in range(5)]
    batch = polys_from(tris)
    out, stats = clip_mod.clip(batch, clip_mod.ALL)
    assert stats["clipped"] == 0 and stats["outside"] == 0
    assert np.array_equal(out.vert, batch.vert)
    assert np.array_equal(out.face, np.arange(5))


def test_order_is_kept_when_some_polygons_are_cut_or_dropped():
    inside_tri = np.array([[0, 0, 0.5, 1], [0.5, 0, 0.5, 1], [0, 0.5, 0.5, 1]], float)
    cut = inside_tri + [0.8, 0, 0, 0]
    gone = inside_tri + [5, 0, 0, 0]
    out, stats = clip_mod.clip(polys_from([cut, inside_tri, gone, cut, inside_tri]),
                               clip_mod.ALL)
    assert out.face.tolist() == [0, 1, 3, 4]
    assert stats == {"polygons_in": 5, "outside": 1, "clipped": 2, "polygons_out": 4}


def test_a_triangle_through_the_eye_is_cut_at_the_near_plane():
    # w changes sign across the triangle: without the near plane it would be projected
    # through the eye and wrap around
    tri = np.array([[0, 0, 0.5, 1.0], [0.3, 0, 2.0, -1.0], [0, 0.3, 2.0, -1.0]], float)
    out, _ = clip_mod.clip(polys_from([tri]), clip_mod.NEAR)
    q = out.polygon(0)
    assert np.all(q[:, 3] > 0)
    assert np.all(q[:, 2] <= q[:, 3] + 1e-12)


def test_a_polygon_exactly_on_a_clip_plane_is_kept_whole():
    sq = np.array([[-1, -0.5, 0.5, 1], [-1, 0.5, 0.5, 1], [-1, 0.5, 0.8, 1],
                   [-1, -0.5, 0.8, 1]], float)
    out, stats = clip_mod.clip(polys_from([sq]), clip_mod.ALL)
    assert stats["outside"] == 0 and out.n_faces == 1
