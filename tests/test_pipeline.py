"""The viewing pipeline end to end, through ``render`` (SPEC §3-4, §7)."""
import math

import numpy as np
import pytest

from vrender.renderer.errors import RenderError
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.stages.view import STANDARD_VIEWS, ViewModel, look_at

from scenes_for_tests import box, cube_scene, scene_from, uv_sphere

RED, GREEN, BLUE = (1, 0, 0), (0, 1, 0), (0, 0, 1)


def mask_of(result):
    return result.tri_id >= 0


def support(mask, angles):
    ys, xs = np.nonzero(mask)
    xs = xs - xs.mean()
    ys = ys - ys.mean()
    return np.array([(xs * math.cos(a) - ys * math.sin(a)).max() for a in angles])


def test_the_isometric_unit_cube_is_a_regular_hexagon():
    r = render(cube_scene(), RenderOptions(view="isometric", size=(400, 400)))
    mask = mask_of(r)
    a = np.radians(np.arange(0, 360, 2))
    h = support(mask, a)
    assert np.abs(h - support(mask, a + math.radians(60))).max() / h.mean() < 0.01
    assert np.abs(h - support(mask, a + math.radians(30))).max() / h.mean() > 0.05


def test_fit_framing_fills_the_image_with_the_margin_and_keeps_the_aspect():
    # a 2 x 1 slab seen from above: 2:1 picture in a 400 x 400 image
    v, f = box((0, 0, 0), (2, 1, 0.1))
    r = render(scene_from(v, f), RenderOptions(view="orthoz", size=(400, 400), margin=0.1))
    ys, xs = np.nonzero(mask_of(r))
    assert xs.max() - xs.min() + 1 == pytest.approx(320, abs=1)
    assert ys.max() - ys.min() + 1 == pytest.approx(160, abs=1)
    assert (xs.max() + xs.min()) / 2 == pytest.approx(199.5, abs=1)


def test_window_framing_maps_the_window_literally():
    # the window (-1, -1, 1, 1) on a 300 x 200 image: a centred 200 x 200 square
    v, f = box((-0.5, -0.5, -0.1), (0.5, 0.5, 0.1))
    r = render(scene_from(v, f), RenderOptions(view="orthoz", size=(300, 200), frame="window"))
    ys, xs = np.nonzero(mask_of(r))
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (100, 199, 50, 149)


def test_window_framing_clips_at_the_side_planes():
    v, f = box((-3, -3, -0.1), (3, 3, 0.1))
    r = render(scene_from(v, f), RenderOptions(view="orthoz", size=(300, 200), frame="window"))
    ys, xs = np.nonzero(mask_of(r))
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (50, 249, 0, 199)
    assert r.stats["clip"]["clipped"] > 0


def coloured_boxes(*specs):
    verts, faces, colours = [], [], []
    for lo, hi, colour in specs:
        v, f = box(lo, hi)
        faces += [tuple(len(verts) + i for i in q) for q in f]
        verts += list(v)
        colours += [colour] * len(f)
    return scene_from(np.array(verts), faces, colours)


def test_nothing_behind_the_eye_is_projected():
    # eye at the origin looking along +x: a blue box ahead, a red one behind the viewer
    scene = coloured_boxes(((4, -1, -1), (5, 1, 1), BLUE), ((-5, -1, -1), (-4, 1, 1), RED))
    vm = look_at((0, 0, 0), (1, 0, 0), (0, 0, 1), 60)
    r = render(scene, RenderOptions(view=vm, size=(200, 200), frame="window"))
    rgb = r.rgba[..., :3].astype(int)
    assert ((rgb[..., 2] > 100) & (rgb[..., 0] < 50)).mean() > 0.05
    assert not ((rgb[..., 0] > 100) & (rgb[..., 2] < 50)).any()


def test_interior_perspective_is_clipped_at_the_near_plane():
    # inside a closed room, the walls all around the eye: drawn without wrapping
    v, f = box((-5, -5, -5), (5, 5, 5))
    room = scene_from(v, [q[::-1] for q in f])  # inward-facing walls
    vm = look_at((0, 0, 0), (1, 0.2, 0.1), (0, 0, 1), 90)
    r = render(room, RenderOptions(view=vm, size=(160, 160), frame="window"))
    assert mask_of(r).all()
    assert r.stats["clip"]["clipped"] > 0


def test_front_and_back_clipping_use_the_view_models_planes():
    # along the z axis, boxes at heights 0.5 (inside n in [-1, 1]) and 3 (outside)
    scene = coloured_boxes(((0, 0, 0.4), (1, 1, 0.6), BLUE), ((2, 0, 2.9), (3, 1, 3.1), RED))
    vm = STANDARD_VIEWS["orthoz"]
    both = render(scene, RenderOptions(view=vm, size=(100, 100), clip="both"))
    none = render(scene, RenderOptions(view=vm, size=(100, 100), clip="none"))
    faces_both = set(np.unique(both.face_id)) - {-1}
    faces_none = set(np.unique(none.face_id)) - {-1}
    assert faces_both and all(f < 6 for f in faces_both)
    assert any(f >= 6 for f in faces_none)


@pytest.mark.parametrize("view", list(STANDARD_VIEWS))
def test_float_and_24_bit_depth_agree(view):
    v, f = uv_sphere(10, 20)
    scene = scene_from(v, f)
    a = render(scene, RenderOptions(view=view, size=(120, 90), cull=False))
    b = render(scene, RenderOptions(view=view, size=(120, 90), cull=False, depth_bits=24))
    assert (a.face_id != b.face_id).mean() < 0.002


def test_back_faces_hidden_by_the_z_buffer_equal_culled_ones():
    v, f = uv_sphere(16, 32)
    scene = scene_from(v, f)
    culled = render(scene, RenderOptions(view="trimetric", size=(200, 150)))
    zbuffer = render(scene, RenderOptions(view="trimetric", size=(200, 150), cull=False))
    assert culled.stats["cull"]["culled"] > 0
    assert (culled.face_id != zbuffer.face_id).mean() < 0.002


def test_same_options_give_the_same_picture():
    v, f = uv_sphere(16, 32)
    scene = scene_from(v, f)
    opts = RenderOptions(view="threepoints", size=(160, 120))
    assert np.array_equal(render(scene, opts).rgba, render(scene, opts).rgba)


def test_supersampling_averages_the_samples():
    r1 = render(cube_scene(), RenderOptions(view="isometric", size=(64, 64)))
    r4 = render(cube_scene(), RenderOptions(view="isometric", size=(64, 64), ssaa=4))
    assert r4.rgba.shape == r1.rgba.shape
    # edges get intermediate values, interiors stay the same
    assert len(np.unique(r4.rgba[..., 0])) > len(np.unique(r1.rgba[..., 0]))
    assert (np.abs(r4.rgba.astype(int) - r1.rgba).max(axis=2) == 0).mean() > 0.8


def test_transparent_background_has_zero_alpha():
    r = render(cube_scene(), RenderOptions(size=(64, 64), background=(1, 1, 1, 0)))
    assert r.rgba[0, 0, 3] == 0 and r.rgba[32, 32, 3] == 255


def test_headlight_shading_is_ambient_plus_lambert():
    # a unit square facing the orthoz viewer, lit by the headlight from 20 degrees above and
    # 15 to the left of the line of sight: I = Kd * (0.2 + 0.8 cos 20 cos 15)
    from vrender.renderer.shading.light import (HEADLIGHT_AZIMUTH, HEADLIGHT_ELEVATION,
                                        HEADLIGHT_INTENSITY)

    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    scene = scene_from(v, [(0, 1, 2, 3)], [(0.5, 0.25, 0.125)])
    r = render(scene, RenderOptions(view="orthoz", size=(20, 20)))
    lam = 0.2 + HEADLIGHT_INTENSITY * math.cos(HEADLIGHT_ELEVATION) * math.cos(HEADLIGHT_AZIMUTH)
    assert r.rgba[10, 10, :3].tolist() == [int(255 * k * lam + 0.5) for k in (0.5, 0.25, 0.125)]


def test_open_surfaces_are_lit_on_both_sides():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    up = render(scene_from(v, [(0, 1, 2, 3)]), RenderOptions(view="orthoz", size=(20, 20)))
    down = render(scene_from(v, [(3, 2, 1, 0)]), RenderOptions(view="orthoz", size=(20, 20)))
    assert np.array_equal(up.rgba, down.rgba)


def test_stats_count_the_stages():
    v, f = uv_sphere(8, 16)
    r = render(scene_from(v, f), RenderOptions(size=(50, 50)))
    s = r.stats
    assert s["triangles_in"] == 8 * 16 * 2 - 2 * 16
    assert 0 < s["triangles_raster"] < s["triangles_in"]
    assert set(s["seconds"]) >= {"view", "clip", "cull", "raster", "shade"}


def test_absurd_sizes_are_refused_before_allocating():
    with pytest.raises(RenderError, match="would need about .* of frame buffers"):
        render(cube_scene(), RenderOptions(size=(200000, 200000)))


def test_custom_parallel_view_model():
    vm = ViewModel(name="front", vrp=(0, 0, 0), vpn=(0, -1, 0), vuv=(0, 0, 1), prp=(0, 0, 5))
    r = render(cube_scene(), RenderOptions(view=vm, size=(100, 100)))
    ys, xs = np.nonzero(mask_of(r))
    assert xs.max() - xs.min() == pytest.approx(ys.max() - ys.min(), abs=1)


def test_parts_wholly_outside_the_window_are_culled_before_clipping():
    scene = coloured_boxes(((-0.5, -0.5, -0.1), (0.5, 0.5, 0.1), BLUE),
                           ((5, 5, -0.1), (6, 6, 0.1), RED))
    parts = scene.replace(part_start=np.array([0, 6, 12]), part_names=("in", "out"))
    r = render(parts, RenderOptions(view="orthoz", size=(100, 100), frame="window"))
    assert r.stats["parts_culled"] == 1
    assert r.stats["clip"]["polygons_in"] == 6
    fitted = render(parts, RenderOptions(view="orthoz", size=(100, 100)))
    assert fitted.stats["parts_culled"] == 0


@pytest.mark.parametrize("vpn", [(1, -1, 0.3), (-1, 2, -0.5), (-1, -1, -1)])
def test_the_depth_range_holds_the_whole_scene_from_any_direction(vpn):
    v, f = uv_sphere(8, 16)
    scene = scene_from(v + [3, -2, 1], f)
    for projection, prp in (("parallel", (0, 0, 1)), ("perspective", (0, 0, 30))):
        vm = ViewModel(name="any", vrp=(0, 0, 0), vpn=vpn, vuv=(0, 0, 1), prp=prp,
                       projection=projection)
        r = render(scene, RenderOptions(view=vm, size=(64, 64), cull=False))
        assert r.stats["clip"]["outside"] == 0 and r.stats["clip"]["clipped"] == 0


def test_frames_reuse_the_memory_of_the_frame_before():
    """A warm frame maps no fresh pages: the buffers the last frame freed are kept (glibc's
    thresholds, ``memory.reuse_freed_buffers``), whatever sizes the stages allocate."""
    import resource

    from vrender.renderer.runtime import memory

    assert memory.reuse_freed_buffers()  # this machine runs glibc
    v, f = uv_sphere(200, 400)  # 160k triangles: blocks of a few MiB each stage
    scene = scene_from(v, f)
    for shading in ("flat", "gouraud"):
        opts = RenderOptions(view=STANDARD_VIEWS["isometric"], size=(1280, 720),
                             shading=shading, edges=False)
        render(scene, opts)
        render(scene, opts)
        faults = []
        for _ in range(3):
            before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            render(scene, opts)
            faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
        # a 1280x720 frame's buffers are some 2,000 pages: none of them is mapped afresh
        assert min(faults) < 200, (shading, faults)


def test_what_a_scene_computes_once_is_made_without_huge_pages_and_frames_with_them(
        monkeypatch):
    """The faces' normals and planes, the closed test and the coincident vertices are
    computed with numpy's huge-page advice off (``memory.small_pages``); the frame's own
    stages with it as it was; blocks on two threads nest, and the advice comes back."""
    import threading

    from numpy._core.multiarray import _set_madvise_hugepage

    from vrender.renderer.kernels import geometry
    from vrender.renderer.runtime import memory

    def advice():
        held = _set_madvise_hugepage(True)
        _set_madvise_hugepage(held)
        return held

    assert memory.SCENE_ON_SMALL_PAGES  # conftest tunes the process
    seen = {}
    for name in ("face_normals_and_planes", "edges_paired", "coincident_ids", "point_box"):
        def spy(*a, _name=name, _f=getattr(geometry, name), **k):
            seen.setdefault(_name, set()).add(advice())
            return _f(*a, **k)
        monkeypatch.setattr(geometry, name, spy)
    start = advice()
    v, f = uv_sphere(8, 16)
    render(scene_from(v, f), RenderOptions(size=(64, 48)))
    assert seen["face_normals_and_planes"] == {False}
    assert seen["edges_paired"] == {False} and seen["coincident_ids"] == {False}
    assert seen["point_box"] == {start}  # the scene's box, outside those blocks
    assert advice() == start

    inside, go = threading.Event(), threading.Event()

    def other():
        with memory.small_pages():
            inside.set()
            go.wait(10)

    thread = threading.Thread(target=other)
    with memory.small_pages():
        thread.start()
        inside.wait(10)
    assert advice() is False  # the other thread's block still holds it off
    go.set()
    thread.join()
    assert advice() == start
