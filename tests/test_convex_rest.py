"""A convex polygon minus convex occluders (hsr/convex_rest.py), against shapely: hidden when
nothing is left, the exact convex rest when one piece is, and the separating-axis test that
tells overlapping polygons from touching ones."""
import numba
import numpy as np
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from vrender.renderer.hsr.convex_rest import (HIDDEN, ONE_PIECE, PIECES, convex_apart,
                                              convex_rests)

SETTINGS = settings(max_examples=naive.examples(150), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
EPS = 1e-9
THIN = 1e-9


@numba.njit
def _apart(P, S, i, j, eps):
    return convex_apart(P, S[i], S[i + 1], P, S[j], S[j + 1], eps)


def ccw_hull(points) -> np.ndarray:
    """The convex hull of points, counter-clockwise, without its closing point."""
    hull = shapely.MultiPoint(points).convex_hull
    ring = np.asarray(hull.exterior.coords)[:-1]
    return ring if shapely.LinearRing(ring).is_ccw else ring[::-1]


@st.composite
def convex_polygons(draw, n_min=1, n_max=6, grid=None):
    """A list of convex polygons (hulls of 3 to 6 points in [0, 10]^2, area > 0.01)."""
    coord = (st.integers(0, grid).map(lambda k: 10.0 * k / grid) if grid
             else st.floats(0.0, 10.0, allow_nan=False, allow_subnormal=False))
    out = []
    for _ in range(draw(st.integers(n_min, n_max))):
        pts = draw(arrays(np.float64, (draw(st.integers(3, 6)), 2), elements=coord))
        hull = shapely.MultiPoint(pts).convex_hull
        if hull.geom_type == "Polygon" and hull.area > 0.01:
            out.append(ccw_hull(pts))
    return out


def as_csr(rings):
    P = np.concatenate(rings)
    S = np.cumsum([0] + [len(r) for r in rings]).astype(np.int64)
    return P, S


def rests(subject, occluders):
    P, S = as_csr([subject] + occluders)
    occ = np.arange(1, len(occluders) + 1, dtype=np.int64)
    occ_start = np.zeros(len(occluders) + 2, np.int64)
    occ_start[1:] = len(occluders)
    return convex_rests(P, S, np.zeros(1, np.int64), occ_start, occ, EPS, THIN, 16)


def check_rest_against_shapely(polys):
    """The first polygon minus the others: hidden when shapely leaves (almost) nothing, the
    exact difference when one convex counter-clockwise piece, something when several."""
    if len(polys) < 2:
        return
    subject, occluders = polys[0], polys[1:]
    outcome, pts, start = rests(subject, occluders)
    want = shapely.Polygon(subject).difference(
        shapely.union_all([shapely.Polygon(o) for o in occluders]))
    if outcome[0] == HIDDEN:
        assert want.area < 1e-6
    elif outcome[0] == ONE_PIECE:
        ring = pts[start[0]:start[1]]
        got = shapely.Polygon(ring)
        assert shapely.LinearRing(ring).is_ccw
        assert abs(got.area - got.convex_hull.area) < 1e-9  # convex
        # the same region: inside shapely's difference (grown by 1e-6) with the same area.
        # Not an overlay of the two: GEOS can find nearly identical triangles disjoint, and
        # its difference may carry zero-width spikes
        assert abs(got.area - want.area) < 1e-6 * max(1.0, want.area)
        assert want.buffer(1e-6).covers(got)
    else:
        assert outcome[0] == PIECES
        assert want.area > 0


@SETTINGS
@given(convex_polygons(n_min=2, n_max=7))
def test_the_rest_is_the_shapely_difference_when_hidden_or_one_convex_piece(polys):
    check_rest_against_shapely(polys)


@SETTINGS
@given(convex_polygons(n_min=2, n_max=7, grid=4))
def test_occluders_on_a_coarse_grid_share_edges_and_corners_with_the_subject(polys):
    """Shared edges, shared corners and collinear edges: no sliver survives as a piece."""
    check_rest_against_shapely(polys)


def test_a_polygon_behind_a_larger_one_is_hidden_and_a_corner_cut_leaves_one_piece():
    square = np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float)
    big = np.array([[-1, -1], [5, -1], [5, 5], [-1, 5]], float)
    corner = np.array([[2, 5], [5, 2], [5, 5]], float)  # cuts the corner along x + y = 7
    notch = np.array([[1, 3], [3, 3], [3, 5], [1, 5]], float)  # bites into the top edge
    assert rests(square, [big])[0][0] == HIDDEN
    outcome, pts, start = rests(square, [corner])
    assert outcome[0] == ONE_PIECE
    assert shapely.Polygon(pts[start[0]:start[1]]).area == 15.5
    # a U-shaped rest is not convex: its pieces would have to be joined
    assert rests(square, [notch])[0][0] == PIECES
    assert rests(square, [notch, big])[0][0] == HIDDEN


@SETTINGS
@given(convex_polygons(n_min=2, n_max=2))
def test_separating_axes_agree_with_shapely_on_overlap(polys):
    if len(polys) < 2:
        return
    a, b = (shapely.Polygon(p) for p in polys)
    common = a.intersection(b).area
    if 1e-9 < common or a.distance(b) > 1e-9:
        P, S = as_csr(polys)
        assert _apart(P, S, 0, 1, 0.0) == (common <= 1e-9)


def test_touching_polygons_are_apart_and_nested_ones_are_not():
    # two triangles of a mesh sharing an edge, on large integer coordinates as the
    # visible fragments give them: no rounding may make them overlap
    left = np.array([[115556715, 40021988], [145924703, 45356679], [142119482, 64880933]],
                    float)
    right = np.array([[120193196, 17849134], [145924703, 45356679], [115556715, 40021988]],
                     float)
    inner = np.array([[130000000, 45000000], [135000000, 46000000], [133000000, 50000000]],
                     float)
    P, S = as_csr([left, right, inner])
    assert _apart(P, S, 0, 1, 0.0) and _apart(P, S, 1, 0, 0.0)
    assert not _apart(P, S, 0, 2, 0.0) and not _apart(P, S, 2, 0, 0.0)
    # a common corner only
    P, S = as_csr([np.array([[0, 0], [1, 0], [0, 1]], float),
                   np.array([[1, 0], [2, 0], [2, 1]], float)])
    assert _apart(P, S, 0, 1, 0.0)
