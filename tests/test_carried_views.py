"""The standard views frame any scene as they frame the house (SPEC §3): the perspective ones
are carried by the similarity that maps the house's bounding sphere onto the scene's, and
the house keeps the seed's pictures exactly."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vrender
from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
from vrender.renderer.pipeline import render
from vrender.renderer.stages.view import (HOUSE_BOX, STANDARD_VIEWS, bounding_sphere, carried,
                                   resolve)

HOUSE = load_scene("house")
PERSPECTIVES = [n for n, vm in STANDARD_VIEWS.items() if vm.is_perspective]
SCALE, SHIFT = 25.0, np.array([1000.0, -500.0, 300.0])


def test_the_standard_views_are_the_houses():
    np.testing.assert_array_equal(HOUSE.bounds(), HOUSE_BOX)
    assert sorted(PERSPECTIVES) == ["onepoint", "threepoints", "twopoints"]


@pytest.mark.parametrize("name", sorted(STANDARD_VIEWS))
def test_the_house_maps_onto_itself_and_keeps_the_seeds_model(name):
    vm = STANDARD_VIEWS[name]
    assert carried(vm, HOUSE.bounds()) is vm


def test_a_carried_view_is_the_similarity_of_the_houses():
    """vrp' = s (vrp - c0) + c, the directions kept, the VRC lengths times s."""
    vm = STANDARD_VIEWS["twopoints"]
    box = np.array(HOUSE_BOX) * SCALE + SHIFT
    moved = carried(vm, box)
    c0, r0 = bounding_sphere(HOUSE_BOX)
    c, r = bounding_sphere(box)
    assert r / r0 == pytest.approx(SCALE)
    np.testing.assert_allclose(moved.vrp, SCALE * (np.array(vm.vrp) - c0) + c)
    np.testing.assert_allclose(moved.vrp, SCALE * np.array(vm.vrp) + SHIFT)
    assert (moved.vpn, moved.vuv, moved.name, moved.kind) == (vm.vpn, vm.vuv, vm.name, vm.kind)
    np.testing.assert_allclose(moved.prp, SCALE * np.array(vm.prp))
    np.testing.assert_allclose(moved.window, SCALE * np.array(vm.window))
    assert (moved.front, moved.back) == pytest.approx((SCALE * vm.front, SCALE * vm.back))
    # carried once: the carried model is no standard model any more
    assert carried(moved, np.array(HOUSE_BOX)) is moved


def test_parallel_views_septuples_and_cameras_are_not_carried():
    box = np.array(HOUSE_BOX) * 3 + 7
    for name, vm in STANDARD_VIEWS.items():
        if not vm.is_perspective:
            assert carried(vm, box) is vm
    custom = RenderOptions(view="onepoint", prp="0,0,50").view_model
    assert carried(custom, box) is custom
    camera = RenderOptions(eye="30,20,10").view_model
    assert carried(camera, box) is camera


@settings(max_examples=60)
@given(name=st.sampled_from(PERSPECTIVES), scale=st.floats(1e-3, 1e3),
       shift=st.tuples(*[st.floats(-1e4, 1e4)] * 3),
       points=st.lists(st.tuples(*[st.floats(0, 1)] * 3), min_size=1, max_size=8))
def test_a_carried_view_sees_the_similar_scene_exactly_as_the_house(name, scale, shift,
                                                                    points):
    """Every point of the house's box and its image under p -> s p + t land on the same NPC
    point: the pictures are the same whatever the scene's size and place."""
    vm = STANDARD_VIEWS[name]
    lo, hi = np.array(HOUSE_BOX)
    p = lo + np.array(points) * (hi - lo)
    shift = np.array(shift)
    box = np.array([lo, hi]) * scale + shift
    here = resolve(vm, np.array([lo, hi]))
    there = resolve(carried(vm, box), box)
    a = np.c_[p, np.ones(len(p))] @ here.clip_from_world.T
    b = np.c_[p * scale + shift, np.ones(len(p))] @ there.clip_from_world.T
    np.testing.assert_allclose(b[:, :3] / b[:, 3:], a[:, :3] / a[:, 3:], atol=1e-7)


def _silhouette(scene, view):
    return render(scene, RenderOptions(view=view, size=(160, 120))).tri_id >= 0


@pytest.mark.parametrize("view", sorted(STANDARD_VIEWS))
def test_every_view_of_the_house_scaled_and_moved_has_the_houses_silhouette(view):
    """The house x25 moved by (1000, -500, 300): the same picture in all fifteen views (the
    perspectives put the eye at n = 35 from a fixed vrp before, which this scene is behind:
    'the whole scene is behind the eye')."""
    big = HOUSE.replace(positions=HOUSE.positions * SCALE + SHIFT)
    a, b = _silhouette(HOUSE, view), _silhouette(big, view)
    iou = (a & b).sum() / (a | b).sum()
    assert iou >= 0.98, f"{view}: IoU {iou:.4f}"


@pytest.mark.parametrize("view", PERSPECTIVES)
def test_a_model_far_larger_than_the_house_is_seen_from_outside(view, own_models):
    """The Fox, 150 units long: from n = 35 it was an orange wedge seen from inside."""
    scene = vrender.load(own_models / "khronos-fox/Fox.glb")
    result = vrender.render(scene, view=view, size="160x120")
    drawn = np.any(result[..., :3] != 255, axis=2)
    rows, cols = np.nonzero(drawn)
    # the whole fox, fitted with the margin: drawn in the middle, nowhere near the border
    assert 0.05 < drawn.mean() < 0.5
    assert rows.min() > 1 and cols.min() > 1 and rows.max() < 118 and cols.max() < 158
