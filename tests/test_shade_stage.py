"""The shade stage (renderer/shading/stage.py): from the visibility buffer to the RGBA8 picture.

The opaque surfaces are shaded; the transparent ones, left out of the visibility buffer, are
peeled one layer at a time from the front and composited over them (front to back:
C += (1 - A) a c, A += (1 - A) a), in the backend's painting order for depth-sort and BSP and
by depth at each pixel for the z-buffer (exact for interpenetrating surfaces too), with an
error past MAX_LAYERS; outlines are laid on top; the supersamples are averaged.

The scenes here are lit by nothing (no light, no headlight): §10.7.3, "without any light
specification, the color of faces is exactly the one specified", so that every expected
colour is arithmetic on the colours given.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrender.renderer.errors import RenderError
from vrender.renderer.load import load_scene
from vrender.renderer.model.scene import Material, make_scene
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.shading import stage
from vrender.renderer.stages.view import ViewModel

N = 64  # pixel (row j, column i) sees world (-1 + (i + .5) / 32, 1 - (j + .5) / 32)
TOP = ViewModel(name="top", vrp=(0, 0, 0), vpn=(0, 0, 1), vuv=(0, 1, 0), prp=(0, 0, 1),
                window=(-1, -1, 1, 1), projection="parallel")
BACKENDS = ("zbuffer", "depthsort", "bsp")


def pixel(x, y):
    """(row, column) of the pixel whose centre sees world (x, y) from the top."""
    return int(round((1 - y) * N / 2 - 0.5)), int(round((x + 1) * N / 2 - 0.5))


def unlit(scene, **options):
    options.setdefault("size", (N, N))
    return render(scene, RenderOptions(view=TOP, frame="window", headlight=False,
                                       edges=False, **options))


def squares(layers, name="layers"):
    """Horizontal squares, one per (half side, height, rgb, opacity), each its own material,
    in the order given (the order the scene lists its faces)."""
    pts, mats = [], []
    for k, (half, z, rgb, alpha) in enumerate(layers):
        pts += [(-half, -half, z), (half, -half, z), (half, half, z), (-half, half, z)]
        mats.append(Material(name=f"m{k}", diffuse=rgb, transparency=1.0 - alpha))
    n = len(layers)
    return make_scene(name, np.array(pts, float), np.arange(0, 4 * n + 1, 4), np.arange(4 * n),
                      np.arange(n), tuple(mats), closed=False)


def over(layers_front_to_back, below):
    """Front-to-back compositing of (rgb, alpha) layers over an opaque colour."""
    colour, acc = np.zeros(3), 0.0
    for rgb, alpha in layers_front_to_back:
        k = (1.0 - acc) * alpha
        colour += k * np.asarray(rgb, float)
        acc += k
    return colour + (1.0 - acc) * np.asarray(below, float)


# ---- opaque ---------------------------------------------------------------------------------

@pytest.mark.parametrize("hsr", BACKENDS)
def test_an_opaque_picture_shows_the_colour_of_the_face_seen_at_each_pixel(hsr):
    """Unlit and flat: each pixel the colour of the face the visibility buffer holds, the
    background where none."""
    rng = np.random.default_rng(7)
    layers = [(0.9, 0.0, tuple(rng.uniform(0, 1, 3)), 1.0),
              (0.5, 0.3, tuple(rng.uniform(0, 1, 3)), 1.0),
              (0.2, 0.6, tuple(rng.uniform(0, 1, 3)), 1.0)]
    r = unlit(squares(layers), hsr=hsr, background=(0.25, 0.5, 0.75, 1.0))
    colours = np.array([rgb for _, _, rgb, _ in layers])
    expected = np.where(r.face_id[..., None] >= 0, colours[np.maximum(r.face_id, 0)],
                        (0.25, 0.5, 0.75))
    assert np.abs(r.rgba[..., :3].astype(int) - np.round(expected * 255)).max() <= 1
    # the topmost square is seen at the centre, the largest at the rim, nothing at a corner
    assert r.face_id[pixel(0, 0)] == 2 and r.face_id[pixel(0.8, 0.8)] == 0
    assert r.face_id[0, 0] == -1


# ---- transparency ---------------------------------------------------------------------------

LAYERS = [((0.0, 0.0, 1.0), 1.0, 0.0),   # opaque blue below
          ((1.0, 0.0, 0.0), 0.5, 0.4),   # half-transparent red
          ((0.0, 1.0, 0.0), 0.25, 0.8)]  # a quarter-opaque green on top


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([1.0, 0.999, 0.5, 0.0]),
                          st.sampled_from(["BLEND", "OPAQUE", "MASK"])), min_size=1, max_size=4),
       st.lists(st.integers(0, 3), min_size=1, max_size=8), st.booleans())
def test_a_face_may_be_seen_through_when_its_material_blends_and_is_not_opaque(
        materials, face_material, coloured):
    """transparent_faces: the faces of a BLEND material whose opacity (its own, or its
    colour's alpha) is below one 8-bit level; None when there are none, also when such a
    material is there but no face has it."""
    from vrender.renderer.shading import shade

    mats = tuple(Material(name=f"m{k}", diffuse=(0.5, 0.5, 0.5), transparency=1.0 - a,
                          alpha_mode=mode) for k, (a, mode) in enumerate(materials))
    fm = np.array([m % len(mats) for m in face_material])
    n = len(fm)
    pts = np.array([(x, 0.0, 0.0) for x in range(n + 2)] + [(0.0, 1.0, 0.0)], float)
    colours = None
    if coloured:
        colours = np.full((n, 4), 0.25, np.float32)
        colours[::2, 3] = 1.0
    scene = make_scene("faces", pts, np.arange(0, 3 * n + 1, 3),
                       np.array([(k, k + 1, n + 2) for k in range(n)]).ravel(), fm, mats,
                       face_colors=colours, closed=False)
    lighting = shade.Lighting.of(scene, np.zeros((0, 19)), np.array([0.0, 0.0, 1.0, 0.0]),
                                 two_sided=True)
    alpha = (colours[:, 3] if coloured
             else np.array([1.0 - m.transparency for m in mats])[fm])
    blend = np.array([m.alpha_mode == "BLEND" for m in mats])[fm]
    expected = (alpha < shade.OPAQUE_ALPHA) & blend
    got = stage._transparent_faces(scene, False, lighting=lighting)
    if expected.any():
        assert got is not None and np.array_equal(got, expected)
    else:
        assert got is None


@pytest.mark.parametrize("hsr", BACKENDS)
@pytest.mark.parametrize("order", [(0, 1, 2), (2, 1, 0), (1, 2, 0)])
def test_transparent_layers_composite_front_to_back_whatever_order_the_scene_lists(hsr,
                                                                                    order):
    layers = [(0.75 - 0.2 * i, LAYERS[i][2], LAYERS[i][0], LAYERS[i][1]) for i in order]
    rgba = unlit(squares(layers), hsr=hsr).rgba
    blue, red, green = (np.array(c) for c, _, _ in LAYERS)
    # the half sides are 0.75, 0.55, 0.35 in listing order: find each layer's own
    side = {i: 0.75 - 0.2 * k for k, i in enumerate(order)}
    inner = min(side.values()) - 0.05
    # at the centre all three layers are seen: green over red over blue
    at_centre = over([(green, 0.25), (red, 0.5)], blue)
    assert np.abs(rgba[pixel(inner, inner)][:3] - at_centre * 255).max() <= 1.5
    # where only the opaque blue is (outside both transparent squares), blue as it is
    only_blue = (side[0] + max(side[1], side[2])) / 2
    if side[0] > max(side[1], side[2]):
        assert tuple(rgba[pixel(only_blue, only_blue)][:3]) == (0, 0, 255)


@pytest.mark.parametrize("hsr", BACKENDS)
def test_interpenetrating_transparent_squares_are_blended_in_their_order_at_each_pixel(hsr):
    """Two transparent squares crossing along x = 0 over an opaque white floor: red is in
    front where x < 0, green where x > 0; each side blends its own order."""
    pts = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0),            # the floor
           (-0.8, -0.8, 0.7), (0.8, -0.8, 0.3), (0.8, 0.8, 0.3), (-0.8, 0.8, 0.7),   # red
           (-0.8, -0.8, 0.3), (0.8, -0.8, 0.7), (0.8, 0.8, 0.7), (-0.8, 0.8, 0.3)]   # green
    mats = (Material(name="floor", diffuse=(1, 1, 1)),
            Material(name="red", diffuse=(1, 0, 0), transparency=0.4),
            Material(name="green", diffuse=(0, 1, 0), transparency=0.7))
    scene = make_scene("cross", np.array(pts, float), [0, 4, 8, 12], np.arange(12),
                       [0, 1, 2], mats, closed=False)
    rgba = unlit(scene, hsr=hsr).rgba
    red, green, white = np.eye(3)[0], np.eye(3)[1], np.ones(3)
    left = over([(red, 0.6), (green, 0.3)], white)
    right = over([(green, 0.3), (red, 0.6)], white)
    assert np.abs(rgba[pixel(-0.5, 0.2)][:3] - left * 255).max() <= 1.5
    assert np.abs(rgba[pixel(0.5, 0.2)][:3] - right * 255).max() <= 1.5
    assert not np.allclose(left, right, atol=0.05)  # the two orders differ visibly


@pytest.mark.parametrize("hsr", ["zbuffer", "bsp"])
def test_more_transparent_layers_at_a_pixel_than_the_limit_stop_with_a_reason(hsr):
    n = stage.MAX_LAYERS + 1
    layers = [(0.5, 0.01 * k, (1.0, 0.0, 0.0), 0.1) for k in range(n)]
    with pytest.raises(RenderError, match=f"more than {stage.MAX_LAYERS} transparent"):
        unlit(squares(layers), hsr=hsr, size=(8, 8))
    # one fewer is drawn
    rgba = unlit(squares(layers[:-1]), hsr=hsr, size=(8, 8)).rgba
    expected = over([((1.0, 0.0, 0.0), 0.1)] * stage.MAX_LAYERS, (1.0, 1.0, 1.0))
    assert np.abs(rgba[4, 4, :3] - expected * 255).max() <= 1.5


# ---- outlines -------------------------------------------------------------------------------

def test_outlines_are_laid_on_top_along_the_edges_and_only_with_edges():
    house = load_scene("house")
    magenta = (1.0, 0.0, 1.0, 1.0)
    opts = dict(view="isometric", size=(160, 120), shading="flat")
    plain = render(house, RenderOptions(edges=False, **opts))
    lined = render(house, RenderOptions(edges=True, line_color=magenta, **opts))
    assert np.array_equal(plain.face_id, lined.face_id)  # the same surfaces below
    is_line = np.all(lined.rgba[..., :3] == (255, 0, 255), axis=2)
    changed = np.any(lined.rgba != plain.rgba, axis=2)
    assert is_line.sum() > 100 and not np.all(plain.rgba[..., :3] == (255, 0, 255),
                                              axis=2).any()
    # every changed pixel is next to a boundary between faces (or the background)
    fid = lined.face_id
    boundary = np.zeros(fid.shape, bool)
    boundary[1:] |= fid[1:] != fid[:-1]
    boundary[:-1] |= fid[:-1] != fid[1:]
    boundary[:, 1:] |= fid[:, 1:] != fid[:, :-1]
    boundary[:, :-1] |= fid[:, :-1] != fid[:, 1:]
    near = boundary.copy()
    for _ in range(2):  # a line a pixel wide, anti-aliased: two pixels from the boundary
        grown = near.copy()
        for axis in (0, 1):
            for step in (1, -1):
                grown |= np.roll(near, step, axis=axis)
        near = grown
    assert np.all(near[changed])


# ---- supersampling --------------------------------------------------------------------------

@settings(max_examples=6, deadline=None)
@given(st.sampled_from(["flat", "gouraud", "phong"]),
       st.sampled_from(["isometric", "twopoints", "cabinet"]), st.sampled_from([2, 3]))
def test_a_supersampled_pixel_is_the_mean_of_the_samples_a_larger_picture_has(shading, view,
                                                                              ssaa):
    """ssaa x ssaa samples per pixel are the pixels of the picture ssaa times as large (the
    framing scales with the size), averaged: within the rounding of the larger picture."""
    house = load_scene("house")
    w, h = 48, 36
    opts = dict(view=view, shading=shading, edges=False)
    small = render(house, RenderOptions(size=(w, h), ssaa=ssaa, **opts)).rgba
    large = render(house, RenderOptions(size=(w * ssaa, h * ssaa), **opts)).rgba
    mean = large.astype(float).reshape(h, ssaa, w, ssaa, 4).mean(axis=(1, 3))
    assert np.abs(small - mean).max() <= 1.0
    # and the average is not the picture of one sample per pixel
    one = render(house, RenderOptions(size=(w, h), **opts)).rgba
    assert np.any(one != small)
