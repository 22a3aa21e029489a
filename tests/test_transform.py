"""World -> clip space (renderer/stages/transform.py, §10.3.2): the view orientation and view
mapping matrices applied to every vertex, with the clipping outcodes of the same pass.

Together with the perspective divide (renderer/stages/project.py) the transform maps the view
volume, a truncated pyramid (perspective) or a parallelepiped (parallel, §10.1.2) between
the front plane n = f and the back plane n = b, onto the NPC cube [-1, 1]^2 x [0, 1]: the
eye goes to the point at infinity of +z, the front plane to z = 1 and the back plane to z = 0
(SPEC §4; clip.py: the far plane is z >= 0, the near plane z <= w).
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vrender.renderer.model.batch import Polys
from vrender.renderer.stages import clip, project, transform
from vrender.renderer.stages.view import STANDARD_VIEWS, clip_from_vrc, vrc_from_world

SETTINGS = settings(max_examples=60, deadline=None)
#: a property run once per standard view
PER_VIEW = settings(max_examples=15, deadline=None)
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


def world_batch(points: np.ndarray) -> Polys:
    """One polygon per three points (the transform reads only the vertices)."""
    n = len(points)
    xyzw = np.ones((n, 4))
    xyzw[:, :3] = points
    k = n - n % 3
    return Polys(xyzw=xyzw, attr=np.zeros((n, 0)), start=np.arange(0, k + 1, 3, dtype=np.int64),
                 vert=np.arange(k, dtype=np.int64), face=np.arange(k // 3, dtype=np.int64),
                 space="world")


def volume_corners(vm, n_near: float, n_far: float) -> np.ndarray:
    """(8, 3) world corners of the view volume between n = n_near and n = n_far, with their
    (8, 3) NPC images as the view volume's definition gives them (§10.1.2): each corner on
    a window corner's projector, which passes through the prp (perspective) or is parallel
    to the DOP (parallel)."""
    umin, vmin, umax, vmax = vm.window
    prp = np.asarray(vm.prp, float)
    dop = vm.dop_vrc()
    world, npc = [], []
    for (i, u), (j, v), (k, n) in itertools.product(enumerate((umin, umax)),
                                                      enumerate((vmin, vmax)),
                                                      enumerate((n_far, n_near))):
        on_plane = np.array([u, v, 0.0])
        if vm.is_perspective:
            # the ray prp + t (corner - prp) reaches depth n at t = 1 - n / prp_n
            p = prp + (1.0 - n / prp[2]) * (on_plane - prp)
        else:
            p = on_plane + dop * (n / dop[2])
        world.append(np.asarray(vm.vrp, float) + p @ vm.uvn())
        npc.append((2 * i - 1, 2 * j - 1, k))
    return np.array(world), np.array(npc, float)


def to_npc(vm, n_near, n_far, points):
    m = clip_from_vrc(vm, n_near, n_far) @ vrc_from_world(vm)
    polys, codes = transform.to_clip(world_batch(points), m, clip.ALL)
    return project.to_npc(polys).xyzw, codes, polys.xyzw


# depths of a front and a back plane: in front of every perspective's eye (prp_n >= 1 in
# the standard views; near stays below it)
depth_pairs = st.tuples(st.floats(-20.0, 0.9), st.floats(0.01, 20.0)).map(
    lambda p: (p[0] + p[1], p[0]))


@pytest.mark.parametrize("name", sorted(STANDARD_VIEWS))
@PER_VIEW
@given(depths=depth_pairs)
def test_the_view_volumes_corners_go_to_the_corners_of_the_npc_cube(name, depths):
    vm = STANDARD_VIEWS[name]
    n_near, n_far = depths
    if vm.is_perspective and n_near >= vm.prp[2] * (1 - 1e-3):
        n_near = vm.prp[2] * (1 - 1e-3)
    world, expected = volume_corners(vm, n_near, n_far)
    npc, codes, _ = to_npc(vm, n_near, n_far, world)
    scale = 1e-9 * max(1.0, np.abs(world).max())
    assert np.allclose(npc[:, :3], expected, atol=max(1e-7, scale))
    # the corners lie on the planes of the volume, not outside any of them
    clipped = clip.PLANES @ np.c_[npc[:, :3], np.ones(8)].T
    assert clipped.min() >= -1e-6


@pytest.mark.parametrize("name", ["onepoint", "twopoints", "threepoints"])
@SETTINGS
@given(depths=depth_pairs, uv=st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
       t=st.floats(0.0, 1.0))
def test_a_point_on_the_front_plane_has_npc_z_one_and_on_the_back_plane_zero(name, depths,
                                                                             uv, t):
    """...and NPC z, the perspective depth, grows towards the eye along a projector."""
    vm = STANDARD_VIEWS[name]
    n_near, n_far = depths
    n_near = min(n_near, vm.prp[2] * (1 - 1e-3))
    prp = np.asarray(vm.prp, float)
    on_plane = np.array([uv[0], uv[1], 0.0])
    # a projector (through the prp and a point of the window) at depths far, t, near
    n_mid = n_far + t * (n_near - n_far)
    ns = np.array([n_far, n_mid, n_near])
    vrc = prp + (1.0 - ns[:, None] / prp[2]) * (on_plane - prp)
    world = np.asarray(vm.vrp, float) + vrc @ vm.uvn()
    npc, _, _ = to_npc(vm, n_near, n_far, world)
    assert npc[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert npc[2, 2] == pytest.approx(1.0, abs=1e-9)
    assert npc[0, 2] - 1e-12 <= npc[1, 2] <= npc[2, 2] + 1e-12
    # one projector, one NPC (x, y): the picture of the point where its projector meets the
    # window, whatever its depth
    assert np.allclose(npc[:, :2], [uv] * 3, atol=1e-9)


@SETTINGS
@given(points=arrays(np.float64, st.tuples(st.integers(1, 30), st.just(3)), elements=finite),
       m=arrays(np.float64, (4, 4), elements=st.floats(-10, 10)),
       mask=st.integers(0, clip.ALL))
def test_every_vertex_is_the_matrix_times_its_point_with_the_outcodes_of_the_mask(points, m,
                                                                                   mask):
    batch = world_batch(points)
    out, codes = transform.to_clip(batch, m, mask)
    assert out.space == "clip"
    h = np.c_[points, np.ones(len(points))] @ m.T
    assert np.allclose(out.xyzw, h, rtol=1e-12, atol=1e-9)
    # bit p: outside plane p (plane . (x, y, z, w) < 0), for the planes of the mask only
    d = out.xyzw @ clip.PLANES.T
    expected = sum(((d[:, p] < 0) & bool(mask & (1 << p))).astype(np.int32) << p
                   for p in range(6))
    assert np.array_equal(codes, expected)
    # the batch's polygons are not touched
    assert out.start is batch.start and out.vert is batch.vert and out.face is batch.face


@pytest.mark.parametrize("name", sorted(STANDARD_VIEWS))
def test_points_inside_the_view_volume_have_no_outcode_and_outside_one_the_planes_they_cross(
        name):
    vm = STANDARD_VIEWS[name]
    n_near, n_far = (0.5, -3.0)
    world, _ = volume_corners(vm, n_near, n_far)
    centre = world.mean(axis=0)
    m = clip_from_vrc(vm, n_near, n_far) @ vrc_from_world(vm)
    # points between the centre and each corner are inside; past the corners, outside the
    # three planes that meet there (left or right, bottom or top, far or near)
    inside = centre + 0.9 * (world - centre)
    outside = centre + 1.1 * (world - centre)
    _, codes_in = transform.to_clip(world_batch(inside), m, clip.ALL)
    _, codes_out = transform.to_clip(world_batch(outside), m, clip.ALL)
    assert np.all(codes_in == 0)
    for (i, j, k), code in zip(itertools.product((0, 1), repeat=3), codes_out):
        expected = ((clip.RIGHT if i else clip.LEFT) | (clip.TOP if j else clip.BOTTOM)
                    | (clip.NEAR if k else clip.FAR))
        assert code == expected, (i, j, k, code)


def test_only_a_world_batch_is_transformed():
    npc = world_batch(np.zeros((3, 3))).replace(space="npc")
    with pytest.raises(AssertionError):
        transform.to_clip(npc, np.eye(4), clip.ALL)
