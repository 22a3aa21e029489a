"""Visible fragments (§10.3.4, Script 10.3.7): disjoint, covering the picture, each the face
the eye sees there."""
import numpy as np
import pyclipper
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from vrender.renderer.model.batch import Polys
from vrender.renderer.hsr.bsp import BSPTree
from vrender.renderer.hsr.depthsort import depth_sort
from vrender.renderer.hsr.fragments import visible_fragments

SETTINGS = settings(max_examples=naive.examples(15), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
SCALE = 2.0 ** 28  # Clipper's integers for the checks below

free_xy = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)
free_z = st.floats(0.0, 1.0, allow_nan=False, allow_subnormal=False)
snapped = st.integers(-4, 4).map(lambda k: k / 4.0)


@st.composite
def soups(draw, xy=free_xy, z=free_z, max_n=8):
    n = draw(st.integers(1, max_n))
    pts = draw(arrays(np.float64, (n, 3, 2), elements=xy))
    depth = draw(arrays(np.float64, (n, 3, 1), elements=z))
    return naive.triangles(np.concatenate([pts, depth], axis=2))


def _int(ring):
    return np.rint(np.asarray(ring) * SCALE).astype(np.int64).tolist()


def _area(paths):
    return sum(pyclipper.Area(p) for p in paths) / SCALE ** 2


def union_area(polys: Polys) -> float:
    paths = [_int(polys.polygon(f)[:, :2]) for f in range(polys.n_faces)]
    paths = [p if pyclipper.Orientation(p) else p[::-1] for p in paths
             if abs(pyclipper.Area(p)) > 0]
    if not paths:
        return 0.0
    pc = pyclipper.Pyclipper()
    try:
        pc.AddPaths(paths, pyclipper.PT_SUBJECT, True)
    except pyclipper.ClipperException:  # only slivers thinner than the integers
        return 0.0
    return _area(pc.Execute(pyclipper.CT_UNION, pyclipper.PFT_NONZERO, pyclipper.PFT_NONZERO))


def intersection_area(frag, i, j) -> float:
    pc = pyclipper.Pyclipper()
    try:
        pc.AddPaths([_int(r) for r in frag.rings(i)], pyclipper.PT_SUBJECT, True)
        pc.AddPaths([_int(r) for r in frag.rings(j)], pyclipper.PT_CLIP, True)
    except pyclipper.ClipperException:  # a ring thinner than the test's integers
        return 0.0
    return _area(pc.Execute(pyclipper.CT_INTERSECTION, pyclipper.PFT_EVENODD,
                            pyclipper.PFT_EVENODD))


def inside_even_odd(rings, pts):
    """(M,) bool: points inside a set of rings by the even-odd rule."""
    odd = np.zeros(len(pts), bool)
    for ring in rings:
        a, b = ring, np.roll(ring, -1, axis=0)
        for (x0, y0), (x1, y1) in zip(a, b):
            crosses = (y0 > pts[:, 1]) != (y1 > pts[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                x_at = x0 + (pts[:, 1] - y0) * (x1 - x0) / (y1 - y0)
            odd ^= crosses & (pts[:, 0] < x_at)
    return odd


def front_to_back(polys):
    out, _ = depth_sort(polys)
    return out.select(np.arange(out.n_faces)[::-1])


def check_fragments(polys, frag, samples=24, seed=0):
    """The three properties of Script 10.3.7's output."""
    points = [np.vstack(frag.rings(i)) for i in range(frag.n_fragments)]
    boxes = [np.concatenate([p.min(axis=0), p.max(axis=0)]) for p in points]
    # disjoint
    for i in range(frag.n_fragments):
        for j in range(i):
            bi, bj = boxes[i], boxes[j]
            if bi[0] < bj[2] and bj[0] < bi[2] and bi[1] < bj[3] and bj[1] < bi[3]:
                # re-rounding shared boundaries to the test's integers leaves ~1e-9 slivers
                assert abs(intersection_area(frag, i, j)) < 1e-7, (i, j)
    # covering exactly the union of the projections
    assert np.isclose(frag.areas().sum(), union_area(polys), rtol=1e-7, atol=1e-9)
    assert np.all(frag.areas() > 0)
    # each fragment is the face the eye sees inside it
    rng = np.random.default_rng(seed)
    checked = 0
    for i in range(frag.n_fragments):
        lo, hi = boxes[i][:2], boxes[i][2:]
        pts = rng.uniform(lo, hi, (samples, 2))
        pts = pts[inside_even_odd(frag.rings(i), pts)]
        if len(pts) == 0:
            continue
        want, tied = naive.visible(polys, pts)
        clear = ~tied & ~naive.near_edges(polys, pts, 1e-6)
        assert np.all(want[clear] == frag.face[i]), i
        checked += int(clear.sum())
    return checked


@SETTINGS
@given(soups())
def test_fragments_of_random_soups_are_disjoint_cover_the_union_and_are_visible(polys):
    ordered = front_to_back(polys)
    frag = visible_fragments(ordered)
    check_fragments(polys, frag)


@SETTINGS
@given(soups(xy=snapped, max_n=6))
def test_shared_edges_and_touching_polygons_leave_no_slivers(polys):
    ordered = front_to_back(polys)
    frag = visible_fragments(ordered)
    check_fragments(polys, frag)


def test_a_dense_soup_and_the_three_sticks():
    for polys in (naive.random_soup(60, 0.3, 2), naive.three_sticks()):
        frag = visible_fragments(front_to_back(polys))
        assert check_fragments(polys, frag) > 0
        assert frag.stats["fragments"] == frag.n_fragments


def test_a_square_in_front_of_a_larger_one_leaves_a_hole():
    small = np.array([[-0.2, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]])
    pts = np.vstack([np.column_stack([small, np.full(4, 0.9)]),
                     np.column_stack([small * 4, np.full(4, 0.1)])])
    xyzw = np.ones((8, 4))
    xyzw[:, :3] = pts
    polys = Polys(xyzw, pts.copy(), np.array([0, 4, 8]), np.arange(8), np.array([7, 3]), "npc")
    frag = visible_fragments(polys)
    assert frag.face.tolist() == [7, 3] and frag.source.tolist() == [0, 1]
    assert len(frag.rings(1)) == 2  # an outer ring and a hole
    assert np.allclose(frag.areas(), [0.16, 2.56 - 0.16])
    # outer rings counter-clockwise, holes clockwise
    ring_areas = [0.5 * np.sum(r[:, 0] * np.roll(r[:, 1], -1) - np.roll(r[:, 0], -1) * r[:, 1])
                  for r in frag.rings(1)]
    assert sorted(np.sign(ring_areas)) == [-1, 1]


def test_ring_vertices_carry_depth_and_perspective_correct_attributes():
    tri = np.array([[[-0.6, -0.6, 0.9], [0.6, -0.6, 0.5], [0.0, 0.6, 0.7]],
                    [[-0.9, -0.2, 0.1], [0.9, -0.2, 0.2], [0.9, 0.2, 0.3]]])
    polys = naive.triangles(tri)
    w = np.array([1.0, 2.0, 3.0, 1.0, 1.5, 2.5])
    polys.xyzw[:, 3] = w
    attr = np.column_stack([np.arange(6.0), np.ones(6)])
    polys = polys.replace(attr=attr)
    frag = visible_fragments(polys)
    for k in range(len(frag.xy)):
        f = frag.source[np.searchsorted(frag.frag_start, np.searchsorted(
            frag.ring_start, k, side="right") - 1, side="right") - 1]
        p = polys.polygon(f)
        # barycentric coordinates in the image, then weighted by 1/w
        m = np.array([[p[0, 0], p[1, 0], p[2, 0]], [p[0, 1], p[1, 1], p[2, 1]], [1, 1, 1]])
        b = np.linalg.solve(m, [frag.xy[k, 0], frag.xy[k, 1], 1.0])
        assert np.isclose(frag.z[k], b @ p[:, 2], atol=1e-7)
        q = b / w[3 * f:3 * f + 3]
        q /= q.sum()
        assert np.allclose(frag.attr[k], q @ attr[3 * f:3 * f + 3], atol=1e-6)


def test_bsp_front_to_back_gives_the_same_fragments_area():
    world = naive.random_soup(40, 0.3, 6, space="world")
    eye = np.array([5.0, -3.0, 4.0, 1.0])
    tree = BSPTree.build(world, seed=1)
    ordered = naive.to_npc_like(tree.order(eye, front_to_back=True), eye)
    reference = naive.to_npc_like(world, eye)
    frag = visible_fragments(ordered)
    assert check_fragments(reference, frag) > 0


def test_empty_and_degenerate_input():
    frag = visible_fragments(naive.triangles(np.zeros((0, 3, 3))))
    assert frag.n_fragments == 0 and frag.xy.shape == (0, 2)
    flat = naive.triangles(np.array([[[0, 0, 0.5], [1, 1, 0.5], [2, 2, 0.5]]], float))
    assert visible_fragments(flat).n_fragments == 0


def test_deterministic():
    ordered = front_to_back(naive.random_soup(200, 0.1, 1))
    a, b = visible_fragments(ordered), visible_fragments(ordered)
    for name in ("xy", "z", "attr", "ring_start", "frag_start", "face", "source"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_rejects_world_space():
    with pytest.raises(ValueError):
        visible_fragments(naive.random_soup(3, 0.1, 0, space="world"))
