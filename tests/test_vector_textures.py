"""Textures in vector drawings (``--vector-textures``), checked against the texture itself:
each image placed on a drawing shows, at every point of its face, the texel the face's
texture coordinates give there."""
import warnings

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from scenes_for_tests import box, scene_from
from vrender.renderer import pipeline
from vrender.renderer.export import textures
from vrender.renderer.export.vector import ApproximationWarning
from vrender.renderer.model.scene import Material, Texture
from vrender.renderer.options import render_options

SIZE = (320, 240)
RNG = np.random.default_rng(7)
#: an 8 x 8 texture of distinct opaque colours, read texel by texel (nearest)
CHECKER = np.concatenate([RNG.integers(0, 256, (8, 8, 3)), np.full((8, 8, 1), 255)],
                         axis=2).astype(np.uint8)


def _unlit(texture) -> Material:
    """A material whose colour is its texture's (glTF's unlit base colour), so that an image
    holds the texels themselves."""
    return Material(diffuse=(1.0, 1.0, 1.0), texture=texture, modulate=True, unlit=True,
                    alpha_mode="OPAQUE")


def _quad(uv) -> object:
    """A unit square in the plane z = 0 with texture coordinates ``uv`` at its corners."""
    v = np.array([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)], float)
    tex = Texture(image=CHECKER, mag_filter="nearest", min_filter="nearest", repeat_s=True,
                  repeat_t=True)
    return scene_from(v, [(0, 1, 2, 3)], uv=np.asarray(uv, float)).replace(
        materials=(_unlit(tex),))


def _picture(scene, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ApproximationWarning)
        return pipeline.vector_picture(scene, render_options(format="svg", size=SIZE,
                                                             **options))


@settings(max_examples=25, deadline=None)
@given(angle=st.floats(0, 2 * np.pi), scale=st.floats(0.3, 2.5),
       shift=st.tuples(st.floats(-3, 3), st.floats(-3, 3)))
# a face whose texture's "mean" (one texel: nearest filters) has a channel at 0: the light
# is not the lit mean over the mean
@example(angle=1.0, scale=2.25, shift=(0.5, 0.0))
def test_in_a_parallel_view_each_image_shows_the_pictures_texel_under_every_point(angle,
                                                                                  scale,
                                                                                  shift):
    """Under each pixel centre of the face, the placed image's pixel is the texel the
    picture (the rasteriser, nearest texels, no lines) shows there."""
    c, s = np.cos(angle) * scale, np.sin(angle) * scale
    corners = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float)
    scene = _quad(corners @ np.array([[c, s], [-s, c]]) + shift)
    options = dict(view="orthoz", cull=False, edges=False)
    pic = _picture(scene, **options)
    layer = pic.textures
    assert layer is not None and len(layer) == 1
    shown = pipeline.render(scene, render_options(size=SIZE, **options)).rgba
    inverse = np.linalg.inv(np.vstack([layer.matrix[0], [0, 0, 1]]))
    image = layer.image(0)
    ring = pic.rings(0)[0]
    lo, hi = ring.min(axis=0), ring.max(axis=0)
    checked = 0
    for x, y in RNG.integers(lo + 2, hi - 2, (300, 2)):
        # the pixel centre, in the image, away from its pixels' boundaries (where the
        # picture's and the image's rounding may pick neighbours)
        i, j, _ = inverse @ [x + 0.5, y + 0.5, 1.0]
        if min(i % 1, 1 - i % 1, j % 1, 1 - j % 1) < 0.05:
            continue
        assert (image[int(j), int(i), :3] == shown[y, x, :3]).all(), (x, y)
        checked += 1
    assert checked > 150


def test_a_perspective_face_is_cut_into_triangles_each_within_a_third_of_a_pixel():
    uv = [(0, 0), (3, 0), (3, 3), (0, 3)]
    scene = _quad(uv)
    pic = _picture(scene, view="onepoint", cull=False)
    layer = pic.textures
    own = np.isfinite(layer.triangle[:, 0, 0])
    assert own.all() and len(layer) >= 2
    assert layer.worst <= 1 / 3


def test_a_face_whose_texture_coordinates_meet_in_a_line_shows_the_texture_along_it():
    """Two corners share their texture coordinates: the face shows the texels along the
    line to the third, as the picture does, not one mean colour."""
    v = np.array([(0, 0, 0), (1, 0, 0), (0, 1, 0)], float)
    uv = np.array([(0.1, 0.05), (0.1, 0.05), (0.1, 0.95)])
    tex = Texture(image=CHECKER, mag_filter="nearest", min_filter="nearest")
    scene = scene_from(v, [(0, 1, 2)], uv=uv).replace(materials=(_unlit(tex),))
    pic = _picture(scene, view="orthoz", cull=False)
    layer = pic.textures
    assert len(layer) == 1
    w, h = layer.size[0]
    assert w == 3 and h >= 8
    column = layer.image(0)[:, 1, :3]
    # down the strip, the texels of column 0 of the texture, from row 7 (t = 0.05) up
    seen = [tuple(c) for k, c in enumerate(column.tolist())
            if k == 0 or c != column[k - 1].tolist()]
    expected = [tuple(CHECKER[r, 0, :3].tolist()) for r in range(8)]
    assert set(expected) <= set(seen)


def test_mean_draws_no_image_and_says_so():
    v, f = box()
    tex = Texture(image=CHECKER)
    scene = scene_from(v, f).replace(materials=(Material(diffuse=(1, 1, 1), texture=tex),))
    with pytest.warns(ApproximationWarning, match="textures as their mean colour"):
        pic = pipeline.vector_picture(scene, render_options(format="svg", size=SIZE,
                                                            vector_textures="mean"))
    assert pic.textures is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pic = pipeline.vector_picture(scene, render_options(format="svg", size=SIZE))
    assert pic.textures is not None and len(np.unique(pic.textures.path)) == 3


def test_a_see_through_texture_keeps_its_mean_colour_and_says_so():
    v, f = box()
    clear = CHECKER.copy()
    clear[..., 3] = 128
    scene = scene_from(v, f).replace(materials=(Material(texture=Texture(image=clear)),))
    with pytest.warns(ApproximationWarning, match="textures as their mean colour"):
        pic = pipeline.vector_picture(scene, render_options(format="svg", size=SIZE))
    assert pic.textures is None


def test_smooth_shading_says_the_images_light_was_flattened():
    v, f = box()
    scene = scene_from(v, f).replace(materials=(Material(texture=Texture(image=CHECKER)),))
    with pytest.warns(ApproximationWarning, match="image is multiplied by its face's mean"):
        pipeline.vector_picture(scene, render_options(format="pdf", size=SIZE,
                                                      shading="gouraud"))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=3, max_size=3),
       st.floats(0.1, 2.0))
def test_a_grown_triangles_sides_move_out_by_d_but_at_a_sharp_corner(points, d):
    """Each corner moves along its bisector until both its sides are d further out; at a
    corner sharper than the miter limit it moves ``MITER_LIMIT`` d, and its sides move
    out by that times the sine of half its angle."""
    tri = np.asarray(points, float)
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    area = e1[0] * e2[1] - e1[1] * e2[0]
    if abs(area) < 1.0 or min(np.hypot(*(tri - np.roll(tri, 1, axis=0)).T)) < 1.0:
        return
    if area < 0:
        tri = tri[::-1]
    grown = textures.dilated(tri, np.array([0, 3]), d)
    for a in range(3):
        prev, here, nxt = tri[a - 1], tri[a], tri[(a + 1) % 3]
        u, w = prev - here, nxt - here
        half = np.arccos(np.clip(u @ w / np.hypot(*u) / np.hypot(*w), -1, 1)) / 2
        moved = min(d, textures.MITER_LIMIT * d * np.sin(half))
        for p, q in ((here, nxt), (prev, here)):
            normal = np.array([q[1] - p[1], -(q[0] - p[0])]) / np.hypot(*(q - p))
            assert (grown[a] - p) @ normal == pytest.approx(moved, abs=1e-9)


@pytest.mark.parametrize("level", [1, 2, 3, 5, 16])
def test_a_triangle_cut_into_level_squared_triangles_covers_it_once(level):
    bary = textures._subdivision(level)
    assert len(bary) == level * level
    assert np.allclose(bary.sum(axis=2), 1.0)
    corners = np.array([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)])
    pts = bary @ corners
    e1, e2 = pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0]
    areas = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2
    assert np.allclose(areas, 0.5 / level ** 2)
    assert np.isclose(areas.sum(), 0.5)


@pytest.mark.parametrize("fmt", ["svg", "pdf", "swf"])
def test_the_same_textured_drawing_is_the_same_bytes(fmt):
    from pathlib import Path

    from vrender.renderer.load import load_scene

    duck = Path(__file__).resolve().parents[2] / "shared" / "models" / "khronos-duck"
    options = render_options(format=fmt, size=SIZE, view="twopoints")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ApproximationWarning)
        first, _ = pipeline.export(load_scene(str(duck / "Duck.glb")), options)
        again, _ = pipeline.export(load_scene(str(duck / "Duck.glb")), options)
    assert first == again and len(first) > 10_000
