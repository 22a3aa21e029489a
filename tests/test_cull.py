"""Back-face culling in NPC (§10.3.2): n_z <= 0 after the perspective transformation."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrender.renderer.model import batch
from vrender.renderer.stages import cull, project
from vrender.renderer.stages import clip as clip_mod
from vrender.renderer.stages.view import STANDARD_VIEWS, look_at, resolve

from scenes_for_tests import scene_from, uv_sphere


def npc_batch(scene, vm):
    viewing = resolve(vm, scene.bounds())
    polys = batch.from_scene(scene)
    polys = polys.replace(xyzw=polys.xyzw @ viewing.clip_from_world.T, space="clip")
    polys, _ = clip_mod.clip(polys, clip_mod.NEAR | clip_mod.FAR)
    return project.to_npc(polys)


def world_front_facing(scene, vm):
    """Faces whose external normal points towards the eye, decided in world space."""
    n = scene.unit_normals()
    if vm.is_perspective:
        centroid = np.array([scene.positions[scene.poly_vert[s:e]].mean(axis=0)
                             for s, e in zip(scene.poly_start[:-1], scene.poly_start[1:])])
        towards = vm.cop_world() - centroid
    else:
        towards = np.broadcast_to(-vm.dop_world(), n.shape)
    return np.einsum("ij,ij->i", n, towards) > 0


@pytest.fixture(scope="module")
def sphere():
    v, f = uv_sphere(12, 24, radius=2.0)
    s = scene_from(v, f)
    assert s.closed
    return s


VIEWS = [STANDARD_VIEWS[n] for n in ("isometric", "dimetric", "orthox", "cabinet",
                                      "centralCavalier")] + [
    look_at((6, 2, 3), (0, 0, 0), (0, 0, 1), 50), look_at((0.5, -5, -1), (0, 0, 0.3))]


@pytest.mark.parametrize("vm", VIEWS, ids=lambda vm: vm.name + vm.kind)
def test_culling_in_npc_keeps_exactly_the_faces_turned_to_the_eye(sphere, vm):
    polys = npc_batch(sphere, vm)
    kept, stats = cull.cull(polys, back_faces=True)
    expected = world_front_facing(sphere, vm)
    # faces seen nearly edge-on may go either way by rounding: compare the others
    n = sphere.unit_normals()
    if vm.is_perspective:
        c = np.array([sphere.positions[sphere.poly_vert[s:e]].mean(axis=0)
                      for s, e in zip(sphere.poly_start[:-1], sphere.poly_start[1:])])
        d = vm.cop_world() - c
        cosine = np.einsum("ij,ij->i", n, d) / np.linalg.norm(d, axis=1)
    else:
        cosine = n @ -vm.dop_world()
    clear = np.abs(cosine) > 1e-6
    got = np.zeros(sphere.n_faces, bool)
    got[kept.face] = True
    assert np.array_equal(got[clear], expected[clear])
    assert stats["culled"] == sphere.n_faces - kept.n_faces


def test_a_closed_convex_object_loses_about_half_its_faces(sphere):
    polys = npc_batch(sphere, STANDARD_VIEWS["isometric"])
    kept, _ = cull.cull(polys, back_faces=True)
    assert 0.4 < kept.n_faces / sphere.n_faces < 0.6


def test_without_culling_only_edge_on_polygons_go():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    s = scene_from(v, [(0, 1, 2), (0, 2, 1), (0, 1, 3)])  # up, down, and edge-on from z
    polys = npc_batch(s, STANDARD_VIEWS["orthoz"])
    kept, _ = cull.cull(polys, back_faces=False)
    assert sorted(kept.face.tolist()) == [0, 1]
    kept, _ = cull.cull(polys, back_faces=True)
    assert kept.face.tolist() == [0]


coordinate = st.one_of(st.floats(-1e6, 1e6), st.sampled_from([np.inf, -np.inf, np.nan]))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(coordinate, min_size=9, max_size=9), min_size=1, max_size=20))
def test_triangles_get_the_area_of_the_general_polygon_loop(rows):
    """Triangles take a written-out path, and a batch of triangles only its own pass: they
    give what the loop over any polygon gives for the same triangle with its last vertex
    repeated (a zero term), NaN where a coordinate is not finite, and cull drops and counts
    exactly those."""
    xyz = np.asarray(rows, float).reshape(-1, 3)
    xyzw = np.c_[xyz, np.ones(len(xyz))]
    n = len(rows)
    tris = batch.Polys(xyzw=xyzw, attr=np.zeros((len(xyzw), 0)),
                       start=np.arange(0, 3 * n + 1, 3), vert=np.arange(3 * n),
                       face=np.arange(n), space="npc")
    quad_vert = np.arange(3 * n).reshape(n, 3)[:, [0, 1, 2, 2]].reshape(-1)
    quads = tris.replace(start=np.arange(0, 4 * n + 1, 4), vert=quad_vert)
    a_tri, a_quad = cull.signed_areas(tris), cull.signed_areas(quads)
    assert np.array_equal(a_tri, a_quad, equal_nan=True)
    bad = ~np.isfinite(xyz.reshape(n, 9)).all(axis=1)
    assert np.array_equal(np.isnan(a_tri), bad)  # finite coordinates of 1e6 cannot overflow
    for back in (True, False):
        kept, stats = cull.cull(tris, back_faces=back)
        finite = np.isfinite(a_tri)
        expected = np.flatnonzero(finite & ((a_tri > 0) if back else (a_tri != 0)))
        assert np.array_equal(kept.face, expected)
        assert kept.vert.tolist() == np.arange(3 * n).reshape(n, 3)[expected].reshape(-1).tolist()
        assert kept.start.tolist() == list(range(0, 3 * len(expected) + 1, 3))
        kept_quads, stats_quads = cull.cull(quads, back_faces=back)
        assert np.array_equal(kept_quads.face, kept.face)
        assert stats_quads == stats
        assert stats["not_finite"] == int(np.count_nonzero(~finite))
