"""Property-based fuzzing of the whole pipeline on adversarial scenes and views: a picture or
a one-line refusal, never a numpy warning; the geometry stages give finite NPC; scaling by a
power of two changes no pixel.

The default profile runs a moderate number of examples; ``HYPOTHESIS_PROFILE=long`` (see
conftest.py) runs 50 times as many.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from fuzzing import event, fuzz
from vrender.renderer.errors import RenderError, SceneError
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import SceneWarning, make_scene
from vrender.renderer.stages import clip as clip_mod
from vrender.renderer.stages.view import STANDARD_VIEWS, look_at


# ================================================================== the whole pipeline

SCALES = [1e-140, 1e-9, 1.0, 1e9, 1e140]


@st.composite
def adversarial_scenes(draw):
    """Triangles and quads on a coarse grid (coincident, collinear and coplanar points,
    polygons sharing edges or lying in one plane), at a tiny or huge scale, maybe far from
    the origin; per-vertex colours sometimes."""
    n_faces = draw(st.integers(1, 10))
    grid = st.integers(-2, 2).map(float)
    n_vert = draw(st.integers(3, 12))
    base = np.array([[draw(grid), draw(grid), draw(grid)] for _ in range(n_vert)])
    if draw(st.booleans()):
        base = base + np.array([[draw(st.floats(-0.5, 0.5)) for _ in range(3)]
                                for _ in range(n_vert)])
    scale = draw(st.sampled_from(SCALES))
    offset = draw(st.sampled_from([0.0, 0.0, 10.0, 1e6])) * scale
    positions = base * scale + offset
    faces = [draw(st.lists(st.integers(0, n_vert - 1), min_size=3, max_size=4, unique=True))
             for _ in range(n_faces)]
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])]).astype(np.int64)
    vert = np.array([i for f in faces for i in f], np.int64)
    colours = None
    if draw(st.booleans()):
        colours = np.array([[draw(st.floats(0, 1)) for _ in range(3)] + [1.0]
                            for _ in range(n_vert)], np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        try:
            return make_scene("fuzz", positions, start, vert, vertex_colors=colours)
        except SceneError:
            return None


@st.composite
def adversarial_views(draw, scene):
    """A standard view, or a perspective from a scene vertex (polygons through the eye),
    from the middle of the scene, or from far away."""
    if draw(st.booleans()):
        return STANDARD_VIEWS[draw(st.sampled_from(sorted(STANDARD_VIEWS)))]
    lo, hi = scene.bounds()
    size = float(np.max(hi - lo)) or 1.0
    where = draw(st.sampled_from(["vertex", "centre", "far", "face"]))
    if where == "vertex":
        eye = scene.positions[draw(st.integers(0, scene.n_vertices - 1))]
    elif where == "centre":
        eye = (lo + hi) / 2
    elif where == "face":
        f = draw(st.integers(0, scene.n_faces - 1))
        eye = scene.positions[scene.poly_vert[scene.poly_start[f]:scene.poly_start[f + 1]]
                              ].mean(axis=0)
    else:
        eye = (lo + hi) / 2 + size * np.array([3.0, -2.0, 1.5])
    direction = np.array([draw(st.sampled_from([-1.0, 0.0, 1.0, 0.3])) for _ in range(3)])
    assume(np.any(direction != 0))
    target = eye + direction * size
    up = draw(st.sampled_from([(0, 0, 1), (0, 1, 0), (1, 0, 0)]))
    try:
        return look_at(tuple(eye), tuple(target), up,
                       draw(st.sampled_from([10.0, 60.0, 170.0])))
    except RenderError:  # up along the line of sight: refused, rightly
        assume(False)


def assert_valid_picture(result, scene, size, ssaa):
    W, H = size
    assert result.rgba.shape == (H, W, 4) and result.rgba.dtype == np.uint8
    assert result.tri_id.shape == (H * ssaa, W * ssaa)
    assert result.tri_id.min() >= -1 and result.tri_id.max() < len(result.tri_face)
    fid = result.face_id
    assert fid.min() >= -1 and fid.max() < scene.n_faces
    hit = result.tri_id >= 0
    depth = result.depth[hit].astype(float)
    assert np.isfinite(depth).all()
    if result.depth.dtype == np.float32:
        assert depth.min(initial=0.5) >= -1e-3 and depth.max(initial=0.5) <= 1 + 1e-3


@fuzz(120)
@given(st.data())
def test_the_pipeline_draws_adversarial_scenes_from_adversarial_views(data):
    scene = data.draw(adversarial_scenes())
    assume(scene is not None)
    vm = data.draw(adversarial_views(scene))
    size = (data.draw(st.integers(1, 40)), data.draw(st.integers(1, 30)))
    ssaa = data.draw(st.sampled_from([1, 1, 2]))
    opts = RenderOptions(view=vm, size=size, ssaa=ssaa,
                         hsr=data.draw(st.sampled_from(["zbuffer", "depthsort", "bsp"])),
                         cull=data.draw(st.sampled_from([None, False, True])),
                         clip=data.draw(st.sampled_from(["none", "front", "back", "both"])),
                         frame=data.draw(st.sampled_from(["fit", "window"])),
                         shading=data.draw(st.sampled_from(["auto", "flat", "gouraud"])))
    if opts.backend.value == "zbuffer":  # the depth's precision is the z-buffer's only
        opts = opts.replace(depth_bits=data.draw(st.sampled_from([24, 32])))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # underflow to zero or a subnormal is harmless, and numpy's default is to ignore it
        with np.errstate(over="warn", invalid="warn", divide="warn", under="ignore"):
            try:
                result = render(scene, opts)
            except RenderError as err:
                assert "\n" not in str(err)
                event("refused: " + re.sub(r"[-+\d.e]{2,}", "#", str(err))[:70])
                return
    assert not [str(w.message) for w in caught], "numpy warned on the way"
    assert_valid_picture(result, scene, size, ssaa)
    event("drawn")


@fuzz(150)
@given(st.data())
def test_the_geometry_stages_give_finite_npc_for_views_through_the_polygons(data):
    """World -> clip -> clipped -> NPC for adversarial scenes seen from their own vertices,
    faces and middle: every vertex left is finite, with w > 0, inside the depth range."""
    from vrender.renderer.model import batch
    from vrender.renderer.stages import project, transform
    from vrender.renderer.stages.view import resolve

    scene = data.draw(adversarial_scenes())
    assume(scene is not None)
    vm = data.draw(adversarial_views(scene))
    sides = data.draw(st.booleans())
    try:
        viewing = resolve(vm, scene.bounds())
    except RenderError:
        return
    mask = clip_mod.NEAR | clip_mod.FAR | (clip_mod.SIDES if sides else 0)
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        polys, codes = transform.to_clip(batch.from_scene(scene), viewing.clip_from_world,
                                         mask)
        # cut vertices are on their planes up to rounding of the coordinates they are cut
        # from
        tol = 1e-12 * np.abs(polys.xyzw[polys.vert]).max()
        polys, _ = clip_mod.clip(polys, mask, codes)
        npc = project.to_npc(polys)
    h = polys.xyzw[polys.vert]
    assert np.all(h[:, 3] > 0)
    assert np.all(h[:, 2] >= -tol) and np.all(h[:, 2] <= h[:, 3] + tol)
    if sides:
        assert np.all(np.abs(h[:, :2]) <= h[:, 3:] + tol)
    assert np.isfinite(npc.xyzw[npc.vert]).all()


def two_boxes_and_a_sphere():
    """Two crossing boxes and a sphere above them: (V, 3) vertices and a list of faces."""
    from scenes_for_tests import box, uv_sphere

    verts, faces = [], []
    for (v, f), shift in ((box((0, 0, 0), (2, 1, 1)), (0, 0, 0)),
                          (box((0.5, -1, 0.25), (1, 2, 0.75)), (0, 0, 0)),
                          (uv_sphere(8, 12, 0.6), (1, 0.5, 1.8))):
        faces += [[len(verts) + i for i in face] for face in f]
        verts += list(np.asarray(v, float) + shift)
    return np.array(verts), faces


@pytest.mark.parametrize("hsr", [
    "zbuffer",
    "depthsort",
    "bsp"])
def test_scaling_a_scene_by_a_power_of_two_changes_no_pixel(hsr):
    """A fitted parallel view of a scene scaled by 2^k is the same picture to the bit: every
    operation scales exactly, from 2^-460 (about 1e-138) to 2^460 (about 3e138)."""
    from scenes_for_tests import scene_from

    v, f = two_boxes_and_a_sphere()
    pictures = {}
    for k in (0, -460, -200, -30, 30, 200, 460):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            scene = scene_from(v * 2.0 ** k, f)
            result = render(scene, RenderOptions(view="trimetric", size=(64, 48), hsr=hsr))
        pictures[k] = result.face_id
        assert (result.face_id >= 0).sum() > 500
    for k, picture in pictures.items():
        assert np.array_equal(picture, pictures[0]), f"scale 2^{k}"


# ================================================================== what the fuzzing found

@pytest.mark.parametrize("thickness", [1e-3, 1e-12, 1e-30, 1e-140])
def test_the_perspective_depth_mapping_is_finite_for_a_scene_of_any_thickness(thickness):
    """A scene far thinner than its distance from the eye: 1/d at its near and far sides
    may round to the same number; the depth range is then deepened instead of dividing by
    their difference, zero."""
    from vrender.renderer.stages.view import resolve

    bounds = np.array([[0.0, 0.0, 0.0], [thickness] * 3])
    for view in ("onepoint", "twopoints", "threepoints"):
        viewing = resolve(STANDARD_VIEWS[view], bounds)
        assert np.isfinite(viewing.clip_from_world).all()
        assert viewing.n_near > viewing.n_far


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_a_polygon_cut_into_an_unprojectable_vertex_is_dropped_not_drawn():
    """A triangle from the front plane to 1e140 behind the eye: clipping it at the near plane
    interpolates across 140 orders of magnitude, and rounding can put the cut vertex on the
    eye plane (w = 0), whose NPC coordinates are not finite. Culling drops it, so that no
    later stage (the depth-sort's grid first) meets a NaN."""
    scene = make_scene("far", np.array([[0, 0, 0], [0, 0, 1e140], [1e140, 0, 0]], float),
                       [0, 3], [0, 1, 2])
    from vrender.renderer.stages.view import STANDARD_VIEWS, with_fields

    # onepoint's septuple as the seed gives it, not carried onto this scene's size (SPEC §3)
    seeds = with_fields(STANDARD_VIEWS["onepoint"], name="onepoint as given")
    for hsr in ("zbuffer", "depthsort", "bsp"):
        result = render(scene, RenderOptions(view=seeds, size=(8, 8), hsr=hsr,
                                             clip="front"))
        assert result.stats["cull"]["not_finite"] == 1
        assert (result.tri_id >= 0).sum() == 0
