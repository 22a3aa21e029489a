"""Scan conversion: literal grids, the fill rule, depth tests (§10.3.6)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrender.renderer.kernels.geometry import convex_hull_2d
from vrender.renderer.stages.raster import rasterize


def verts(points, z=0.5, w=1.0):
    p = np.asarray(points, float)
    out = np.empty((len(p), 4))
    out[:, :2] = p[:, :2]
    out[:, 2] = p[:, 2] if p.shape[1] > 2 else z
    out[:, 3] = w
    return out


def coverage(xyzw, tris, width, height):
    """How many triangles cover each pixel centre, each rasterised on its own."""
    count = np.zeros((height, width), int)
    for t in tris:
        frame = rasterize(xyzw, np.array([t]), width, height, depth_test=False)
        count += frame.tri_id >= 0
    return count


def test_a_triangle_covers_the_pixel_centres_inside_it():
    xyzw = verts([(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)])
    frame = rasterize(xyzw, np.array([[0, 1, 2]]), 5, 5)
    # centres (i + 1/2, j + 1/2) with x + y < 5; those on the hypotenuse (x + y == 5) go to
    # one side only, by the tie-break on the edge's normal
    expected = np.array([[1, 1, 1, 1, 1],
                         [1, 1, 1, 1, 0],
                         [1, 1, 1, 0, 0],
                         [1, 1, 0, 0, 0],
                         [1, 0, 0, 0, 0]])
    got = (frame.tri_id >= 0).astype(int)
    inner = np.array([[1, 1, 1, 1, 0],
                      [1, 1, 1, 0, 0],
                      [1, 1, 0, 0, 0],
                      [1, 0, 0, 0, 0],
                      [0, 0, 0, 0, 0]])
    assert np.all(got >= inner) and np.all(got <= expected)


def test_winding_on_screen_does_not_matter():
    xyzw = verts([(0.2, 0.3), (6.7, 1.1), (2.5, 5.9)])
    a = rasterize(xyzw, np.array([[0, 1, 2]]), 8, 8).tri_id
    b = rasterize(xyzw, np.array([[0, 2, 1]]), 8, 8).tri_id
    assert np.array_equal(a >= 0, b >= 0) and (a >= 0).sum() > 10


def test_two_triangles_of_a_square_cover_every_pixel_exactly_once():
    xyzw = verts([(0, 0), (8, 0), (8, 8), (0, 8)])
    count = coverage(xyzw, [(0, 1, 2), (0, 2, 3)], 8, 8)
    assert np.all(count == 1)


@st.composite
def fans(draw):
    """A convex polygon fanned from an interior point, vertices on a 1/256 px grid or not."""
    n = draw(st.integers(3, 12))
    cx, cy = draw(st.floats(4, 12)), draw(st.floats(4, 12))
    r = draw(st.floats(1.0, 6.0))
    phase = draw(st.floats(0, 6.3))
    ring = [(cx + r * np.cos(phase + 2 * np.pi * k / n), cy + r * np.sin(phase + 2 * np.pi * k / n))
            for k in range(n)]
    rounded = draw(st.booleans())
    if rounded:
        # vertices on half pixels: edges through pixel centres; keep the rounded ring convex
        pts = np.unique(np.round(np.array(ring) * 2) / 2, axis=0)
        ring = [tuple(p) for p in pts[convex_hull_2d(pts)]]
        n = len(ring)
        if n < 3:
            ring = [(cx - r, cy - r), (cx + r, cy - r), (cx, cy + r)]
            n = 3
    centre = (cx + draw(st.floats(-0.3, 0.3)), cy + draw(st.floats(-0.3, 0.3)))
    if rounded:
        centre = tuple(np.mean(ring, axis=0))  # rounding may have moved the rim inwards
    pts = [centre] + ring
    tris = [(0, 1 + k, 1 + (k + 1) % n) for k in range(n)]
    return verts(pts), tris


@settings(max_examples=150, deadline=None)
@given(fans())
def test_shared_edges_and_vertices_are_drawn_exactly_once(fan):
    xyzw, tris = fan
    count = coverage(xyzw, tris, 16, 16)
    assert count.max() <= 1
    # and there is no crack: the union equals the polygon drawn as one fan from a rim vertex
    rim = [(1, 2 + k, 3 + k) for k in range(len(tris) - 2)]
    assert np.array_equal(count, coverage(xyzw, rim, 16, 16))


def test_nearer_surface_wins_whatever_the_order():
    near = verts([(0, 0, 0.8), (8, 0, 0.8), (0, 8, 0.8)])
    far = verts([(0, 0, 0.2), (8, 0, 0.2), (0, 8, 0.2)])
    xyzw = np.vstack([near, far])
    for order in ([[0, 1, 2], [3, 4, 5]], [[3, 4, 5], [0, 1, 2]]):
        tris = np.array(order)
        frame = rasterize(xyzw, tris, 8, 8)
        seen = frame.tri_id[frame.tri_id >= 0]
        near_index = 0 if order[0] == [0, 1, 2] else 1
        assert np.all(seen == near_index)


@pytest.mark.parametrize("bits", [24, 32])
def test_depth_is_interpolated_along_spans(bits):
    # z = x / 16 over a large triangle: eq. (10.4) with dz/dx = 1/16 per pixel
    xyzw = verts([(0, 0, 0), (16, 0, 1), (0, 16, 0)])
    frame = rasterize(xyzw, np.array([[0, 1, 2]]), 16, 16, depth_bits=bits)
    ys, xs = np.nonzero(frame.tri_id >= 0)
    depth = frame.depth[ys, xs].astype(float)
    if bits == 24:
        depth = depth / (2 ** 24 - 1)
    assert depth == pytest.approx((xs + 0.5) / 16, abs=2e-6)


def test_intersecting_triangles_are_resolved_per_pixel():
    # two triangles crossing at x = 4: left of it A is nearer, right of it B (the pixel
    # centres of row 0 up to x = 6.5 are inside both)
    a = verts([(0, 0, 1.0), (8, 0, 0.0), (0, 8, 1.0)])
    b = verts([(0, 0, 0.0), (8, 0, 1.0), (0, 8, 0.0)])
    xyzw = np.vstack([a, b])
    frame = rasterize(xyzw, np.array([[0, 1, 2], [3, 4, 5]]), 8, 8)
    assert np.all(frame.tri_id[0, :4] == 0) and np.all(frame.tri_id[0, 4:7] == 1)


def test_pixels_are_written_only_inside_the_viewport():
    xyzw = verts([(-50.0, -40.0), (70.0, 3.0), (5.0, 90.0)])
    frame = rasterize(xyzw, np.array([[0, 1, 2]]), 10, 7)
    assert frame.tri_id.shape == (7, 10)
    assert np.all(frame.tri_id == 0)


def test_perspective_correct_barycentrics():
    # a quad edge-on in depth: w grows across it, so the screen midpoint is not the middle
    xyzw = np.array([[0, 0, 0.5, 1.0], [16, 0, 0.5, 3.0], [0, 16, 0.5, 1.0]])
    frame = rasterize(xyzw, np.array([[0, 1, 2]]), 16, 16, want_bary=True)
    b1 = frame.bary[0, 7, 0]  # pixel centre x = 7.5, y = 0.5
    l1 = 7.5 / 16  # screen-space weight of vertex 1 (y is tiny)
    l2 = 0.5 / 16
    l0 = 1 - l1 - l2
    want = (l1 / 3.0) / (l0 / 1.0 + l1 / 3.0 + l2 / 1.0)
    assert b1 == pytest.approx(want, rel=1e-5)


def test_results_do_not_depend_on_the_number_of_threads():
    rng = np.random.default_rng(4)
    xyzw = np.c_[rng.uniform(0, 64, (300, 2)), rng.uniform(0, 1, 300), np.ones(300)]
    tris = rng.integers(0, 300, (100, 3))
    one = rasterize(xyzw, tris, 64, 64, threads=1)
    many = rasterize(xyzw, tris, 64, 64, threads=3)
    assert np.array_equal(one.tri_id, many.tri_id)
    assert np.array_equal(one.depth, many.depth)
