"""Closing T-junctions: a vertex a split left inside a neighbour's edge joins that edge."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import naive
import ties
from vrender.renderer.hsr.bsp import BSPTree
from vrender.renderer.hsr.seams import close_t_junctions
from vrender.renderer.load import load_scene
from vrender.renderer.pipeline import RenderOptions


def two_squares():
    """Squares A (x in [0, 1]) and B (x in [1, 2]) sharing the edge x = 1, and A's split
    vertex M = (1, 0.5) appended as row 6; one attribute column, x + 10 y."""
    X = np.array([[0, 0, 0, 1], [1, 0, 0, 1], [1, 1, 0, 1], [0, 1, 0, 1],
                  [2, 0, 0, 1], [2, 1, 0, 1], [1, 0.5, 0, 1]], float)
    A = (X[:, 0] + 10 * X[:, 1])[:, None].copy()
    A[6] = 99.0  # the split polygon's own value at M, which B must not take
    S = np.array([0, 4, 8])
    PV = np.array([0, 1, 2, 3, 1, 4, 5, 2])
    return X, A, S, PV


def test_a_split_vertex_on_a_neighbours_edge_is_inserted_into_it():
    X, A, S, PV = two_squares()
    X2, A2, S2, PV2, n = close_t_junctions(X, A, S, PV, 6, 1e-9)
    assert n == 2  # into B's edge (1, 1) -> (1, 0), and into A's edge (1, 0) -> (1, 1)
    a, b = PV2[S2[0]:S2[1]], PV2[S2[1]:S2[2]]
    assert list(b[:4]) == [1, 4, 5, 2] and len(b) == 5
    assert np.array_equal(X2[b[4], :3], X[6, :3])   # the same position, bit for bit
    assert A2[b[4], 0] == 1 + 10 * 0.5              # B's own attribute along its edge
    assert list(a[:2]) == [0, 1] and np.array_equal(X2[a[2], :3], X[6, :3])


def test_a_vertex_off_the_edge_or_at_its_end_is_left_alone():
    X, A, S, PV = two_squares()
    X[6, 0] = 1.0 + 1e-6
    assert close_t_junctions(X, A, S, PV, 6, 1e-9)[4] == 0
    X[6] = X[2]
    assert close_t_junctions(X, A, S, PV, 6, 1e-9)[4] == 0


def open_edge_points(polys, first_new, eps):
    """(vertex, polygon) pairs where a vertex from row first_new on lies strictly inside an
    edge of a polygon (brute force)."""
    X = polys.xyzw[:, :3]
    new = X[first_new:]
    found = []
    for f in range(polys.n_faces):
        v = polys.vert[polys.start[f]:polys.start[f + 1]]
        for a, b in zip(v, np.roll(v, -1)):
            e = X[b] - X[a]
            L = np.linalg.norm(e)
            t = (new - X[a]) @ e / L ** 2
            off = np.linalg.norm(new - X[a] - t[:, None] * e, axis=1)
            hit = (t * L > eps) & ((1 - t) * L > eps) & (off <= eps)
            found += [(first_new + i, f) for i in np.flatnonzero(hit)]
    return found


@settings(max_examples=naive.examples(20), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(2, 24), seed=st.integers(0, 2 ** 20))
def test_no_bsp_piece_keeps_a_cut_vertex_inside_an_edge(n, seed):
    """A soup's tree: every cut vertex on an edge of a stored polygon is one of its
    vertices, and each polygon covers the same area as before the seams were closed."""
    soup = naive.random_soup(n, 0.6, seed, space="world")
    tree = BSPTree.build(soup)
    # far inside the builder's on-plane distance (1e-9 of the soup's diagonal, about 3)
    assert open_edge_points(tree.polys, soup.n_vertices, 2e-10) == []
    assert np.isclose(naive.polygon_areas_3d(tree.polys).sum(),
                      naive.polygon_areas_3d(soup).sum(), rtol=1e-9)


def test_the_teapot_seen_from_6_5_8_has_no_crack_in_its_bsp_picture(models):
    """The split pieces' seams left pixels showing a farther face (issue: 7 pixels, one by
    140 of 255); what differs from the z-buffer now are ties on the silhouette."""
    scene = load_scene(str(models / "utah-teapot" / "teapot.obj"))
    o = RenderOptions(size=(800, 600), hsr="bsp", eye=(6, 5, 8), up=(0, 1, 0), up_axis="+z")
    found = ties.differences(scene, o)
    assert found["wrong"] == 0 and found["pixels"] <= 12, found
