"""BSP tree (§10.3.5, Scripts 10.3.8-10.3.9): one tree, a correct order for every eye."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from vrender.renderer.kernels.geometry import newell_normals
from vrender.renderer.hsr.bsp import BSPTree

SETTINGS = settings(max_examples=naive.examples(20), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

# centres of projection well outside the soup's bounding sphere, and points at infinity
EYES = [np.array(e, float) for e in [
    (6.0, 2.0, 3.0, 1.0), (-2.0, -7.0, 1.5, 1.0), (0.5, 0.5, -6.0, 1.0),
    (0.0, 0.0, 1.0, 0.0), (-1.0, 2.0, -0.5, 0.0), (0.3, -1.0, 0.2, 0.0)]]

coord = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)
snapped = st.integers(-2, 2).map(lambda k: k / 2.0)


@st.composite
def world_soups(draw, elements=coord, max_n=10):
    n = draw(st.integers(1, max_n))
    return naive.triangles(draw(arrays(np.float64, (n, 3, 3), elements=elements)), "world")


def assert_orders_right(world, tree, eye, n=48):
    ordered = tree.order(eye)
    bad = naive.compare(naive.to_npc_like(world, eye), naive.to_npc_like(ordered, eye), n)
    assert not bad.any(), f"{bad.sum()} pixels differ for eye {eye}; stats {tree.stats}"
    return ordered


@SETTINGS
@given(world_soups(), st.integers(0, 2 ** 31))
def test_one_tree_paints_every_view_right(world, seed):
    """Perspective eyes and eyes at infinity, all from the same tree."""
    tree = BSPTree.build(world, seed=seed)
    for eye in EYES:
        assert_orders_right(world, tree, eye)


@SETTINGS
@given(world_soups(elements=snapped, max_n=8))
def test_coplanar_and_edge_sharing_polygons(world):
    tree = BSPTree.build(world)
    for eye in EYES:
        assert_orders_right(world, tree, eye)


@SETTINGS
@given(world_soups(), st.sampled_from(EYES))
def test_front_to_back_is_the_reverse_of_back_to_front(world, eye):
    tree = BSPTree.build(world, seed=3)
    b2f = tree.order(eye)
    f2b = tree.order(eye, front_to_back=True)
    assert np.array_equal(f2b.face, b2f.face[::-1])
    assert np.array_equal(f2b.start, np.concatenate([[0], np.cumsum(np.diff(b2f.start)[::-1])]))


@pytest.mark.parametrize("n, size", [(100, 0.3), (1000, 0.05)])
def test_growth_factor_on_random_soups_is_reported(n, size, record_property):
    world = naive.random_soup(n, size, seed=11, space="world")
    tree = BSPTree.build(world, seed=1)
    s = tree.stats
    record_property("bsp_growth", s["growth"])
    assert s["polygons_in"] == n and s["polygons_out"] == tree.polys.n_faces
    assert s["polygons_out"] == n + s["splits"]
    assert s["growth"] == pytest.approx(s["polygons_out"] / n)
    assert 1.0 <= s["growth"] < 4.0
    assert s["nodes"] <= s["polygons_out"] and s["depth"] <= s["nodes"]
    assert s["build_seconds"] > 0
    for eye in EYES[:2] + EYES[3:5]:
        assert_orders_right(world, tree, eye, 64)
    assert tree.stats["order_seconds"] > 0


def test_a_convex_mesh_is_a_chain_and_builds_without_recursion():
    world = naive.convex_sphere(50, 41)
    assert world.n_faces == 2050
    tree = BSPTree.build(world)
    s = tree.stats
    assert s["splits"] == 0 and s["nodes"] == 2050 and s["depth"] == 2050
    for eye in (EYES[0], EYES[3]):
        assert_orders_right(world, tree, eye, 64)


def test_splits_keep_area_faces_and_attributes():
    world = naive.random_soup(80, 0.4, seed=5, space="world")
    tree = BSPTree.build(world, seed=2)
    assert tree.stats["splits"] > 0
    out = tree.polys
    assert np.isclose(naive.polygon_areas_3d(out).sum(), naive.polygon_areas_3d(world).sum())
    assert sorted(set(out.face.tolist())) == list(range(80))
    # the attributes are the positions: interpolation must put them at the cut vertices
    assert np.allclose(out.attr, out.xyzw[:, :3])


def facing_eye(polys, eye):
    """(F,) signed distance-like value, positive where a polygon faces the eye: its unit
    normal against (eye - point) for a perspective eye, against the direction for w = 0."""
    n = newell_normals(polys.xyzw, polys.start, polys.vert)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = polys.xyzw[polys.vert[polys.start[:-1]], :3]
    return np.einsum("ij,ij->i", n, eye[:3] - eye[3] * p)


@SETTINGS
@given(st.sampled_from(EYES), st.booleans(), st.integers(0, 2 ** 31),
       st.integers(5, 24), st.integers(4, 20))
def test_culling_in_the_traversal_leaves_out_back_faces_only(eye, front_to_back, seed,
                                                            n_lon, n_lat):
    """On a closed convex mesh (and its split pieces) the culled order is the full order
    without the polygons facing away, and keeps every polygon facing the eye."""
    world = naive.convex_sphere(n_lon, n_lat)
    tree = BSPTree.build(world, seed=seed)
    full = tree.order(eye, front_to_back=front_to_back)
    culled = tree.order(eye, front_to_back=front_to_back, cull_back=True)
    d_full = facing_eye(full, eye)
    kept = d_full > -1e-9
    assert np.array_equal(culled.face, full.face[kept])
    assert np.array_equal(np.diff(culled.start), np.diff(full.start)[kept])
    assert np.array_equal(culled.vert, full.vert[np.repeat(kept, np.diff(full.start))])
    assert tree.stats["culled_in_traversal"] == full.n_faces - culled.n_faces > 0


@SETTINGS
@given(world_soups(), st.sampled_from(EYES), st.booleans())
def test_culling_in_the_traversal_drops_only_back_faces_of_any_soup(world, eye,
                                                                    front_to_back):
    """Soups with slivers and coplanar pieces: what the traversal leaves out faces away from
    the eye, and what it keeps comes in the order of the full traversal."""
    tree = BSPTree.build(world, seed=1)
    full = tree.order(eye, front_to_back=front_to_back)
    culled = tree.order(eye, front_to_back=front_to_back, cull_back=True)
    pos = {}
    for i, key in enumerate(zip(full.face.tolist(), np.split(full.vert, full.start[1:-1]))):
        pos.setdefault((key[0], tuple(key[1])), i)
    kept = [pos[(f, tuple(v))] for f, v in zip(culled.face.tolist(),
                                                np.split(culled.vert, culled.start[1:-1]))]
    assert kept == sorted(kept) and len(set(kept)) == len(kept)
    dropped = np.setdiff1d(np.arange(full.n_faces), kept)
    d = facing_eye(full.select(dropped), eye) if len(dropped) else np.zeros(0)
    assert (d < 0).all()


def test_same_seed_same_tree_and_other_seeds_the_same_picture():
    world = naive.random_soup(200, 0.2, seed=9, space="world")
    a, b = BSPTree.build(world, seed=42), BSPTree.build(world, seed=42)
    for name in ("node_plane", "node_child", "node_start"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in ("xyzw", "attr", "start", "vert", "face"):
        assert np.array_equal(getattr(a.polys, name), getattr(b.polys, name)), name
    c = BSPTree.build(world, seed=43)
    assert not np.array_equal(a.node_plane.shape, c.node_plane.shape) or \
        not np.array_equal(a.node_plane, c.node_plane)
    assert_orders_right(world, c, EYES[1], 64)


def test_the_tree_does_not_change_when_traversed():
    world = naive.random_soup(50, 0.3, seed=4, space="world")
    tree = BSPTree.build(world)
    before = [x.copy() for x in (tree.node_plane, tree.node_child, tree.node_start,
                                 tree.polys.xyzw, tree.polys.vert)]
    orders = [tree.order(e).face for e in EYES]
    after = (tree.node_plane, tree.node_child, tree.node_start, tree.polys.xyzw, tree.polys.vert)
    assert all(np.array_equal(x, y) for x, y in zip(before, after))
    assert all(np.array_equal(o, tree.order(e).face) for o, e in zip(orders, EYES))


def test_more_candidates_do_not_make_more_splits_on_average():
    world = naive.random_soup(300, 0.15, seed=8, space="world")
    one = np.mean([BSPTree.build(world, seed=s, candidates=1).stats["splits"] for s in range(3)])
    eight = np.mean([BSPTree.build(world, seed=s, candidates=8).stats["splits"]
                     for s in range(3)])
    assert eight < one


def test_degenerate_polygons_are_left_out_and_empty_batches_work():
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1], [0, 0, 1], [0, 0, 1]]], float)
    tree = BSPTree.build(naive.triangles(tri, "world"))
    assert tree.stats["degenerate"] == 1 and tree.polys.n_faces == 1
    empty = BSPTree.build(naive.triangles(np.zeros((0, 3, 3)), "world"))
    assert empty.order(EYES[0]).n_faces == 0


def test_rejects_npc():
    with pytest.raises(ValueError):
        BSPTree.build(naive.random_soup(3, 0.1, 0))
