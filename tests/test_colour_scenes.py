"""The built-in scenes of chapter 10's colour, shading, light and texture sections."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.stages.view import STANDARD_VIEWS
from vrender.scenes import build

NEW = ("rgbcube", "cmycube", "hsvprism", "spheres", "torus", "lights", "lights-directional",
       "lights-spot", "spots", "textured", "texturedhouse")


@pytest.mark.parametrize("name", NEW)
def test_every_new_scene_builds_and_renders(name):
    scene = build(name)
    r = render(scene, RenderOptions(size=(80, 60)))
    assert (r.face_id >= 0).mean() > 0.05


def test_rgb_and_cmy_cubes_are_complementary():
    """Eq. 10.12: the CMY cube's colour at each position is 1 - the RGB cube's."""
    rgb, cmy = build("rgbcube"), build("cmycube")
    assert np.array_equal(rgb.positions, cmy.positions)
    assert np.allclose(cmy.vertex_colors[:, :3], 1 - rgb.vertex_colors[:, :3])
    assert np.allclose(rgb.vertex_colors[:, :3], rgb.positions)


def test_rgb_cube_corner_colours_show_unlit():
    """Seen unlit, the cube's corners carry the colours of their coordinates; the corner
    nearest an isometric viewer is white."""
    r = render(build("rgbcube"), RenderOptions(size=(201, 201), headlight=False))
    covered = np.argwhere(r.face_id >= 0)
    centre = covered.mean(axis=0).round().astype(int)
    assert (r.rgba[centre[0], centre[1], :3] > 245).all()


def test_hsv_prism_hues_around_the_hexagon():
    s = build("hsvprism")
    hues = s.vertex_colors[2:, :3]
    import colorsys
    for k, c in enumerate(hues):
        assert colorsys.rgb_to_hsv(*c)[0] == pytest.approx(k / 6)
        assert math.atan2(s.positions[2 + k, 1], s.positions[2 + k, 0]) % (2 * math.pi) \
            == pytest.approx(k * math.pi / 3)


def test_spheres_and_tori_are_faceted_on_one_side_and_smooth_on_the_other():
    for name in ("spheres", "torus"):
        s = build(name)
        r = render(s, RenderOptions(size=(300, 200), view="isometric"))
        faceted = r.face_id < s.part_start[1]
        seen = r.face_id >= 0
        for part, inside in (("faceted", faceted & seen), ("smooth", ~faceted & seen)):
            ids = r.face_id[inside]
            big = np.bincount(ids).argmax()
            colours = len(np.unique(r.rgba[r.face_id == big][:, 0]))
            if part == "faceted":
                assert colours <= 2, name
            else:
                assert colours > 3, name


def test_spots_light_red_green_and_blue_pools():
    """Script 10.7.3: below each spot its colour dominates (no headlight when a scene has
    lights)."""
    from test_illumination import TOP
    from vrender.renderer.stages.view import ViewModel

    s = build("spots")
    view = ViewModel(name="top", vrp=(15, 15, 0), vpn=(0, 0, 1), vuv=(0, 1, 0),
                     prp=(0, 0, 1), window=(-15, -15, 15, 15))
    rgba = render(s, RenderOptions(view=view, frame="window", size=(300, 300))).rgba

    def at(x, y):
        return rgba[int(150 - (y - 15) * 10), int(150 + (x - 15) * 10), :3]

    assert np.argmax(at(10, 15)) == 0 and np.argmax(at(20, 10)) == 1
    assert np.argmax(at(20, 20)) == 2


def test_lights_scene_light_kinds():
    kinds = {n: build(n).lights[0].kind for n in ("lights", "lights-directional",
                                                   "lights-spot")}
    assert kinds == {"lights": "point", "lights-directional": "directional",
                     "lights-spot": "spot"}
    light = build("lights").lights[0]
    assert light.color == (1.0, 0.0, 1.0) and light.ambient_intensity == 0.4


def edge_pixels(face_id, width=1):
    change = np.zeros(face_id.shape, bool)
    change[:, :-1] |= face_id[:, :-1] != face_id[:, 1:]
    change[:, 1:] |= face_id[:, :-1] != face_id[:, 1:]
    change[:-1] |= face_id[:-1] != face_id[1:]
    change[1:] |= face_id[:-1] != face_id[1:]
    out = change.copy()
    for _ in range(width):
        grown = out.copy()
        grown[1:] |= out[:-1]; grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]; grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


@pytest.mark.parametrize("view", list(STANDARD_VIEWS))
def test_textured_house_equals_house_but_on_edges(view):
    """Script 10.8.3: the ground as one square under the tile repeated 7 x 5 gives the
    house's checkerboard: the same picture but on the pixels next to an edge (within two
    pixels of a change of visible face of the house: the texture's filter footprint there
    covers texels of both squares)."""
    opts = RenderOptions(view=view, size=(320, 240))
    plain = render(build("house"), opts)
    tex = render(build("texturedhouse"), opts)
    delta = np.abs(plain.rgba.astype(int) - tex.rgba.astype(int)).max(axis=2)
    away = ~edge_pixels(plain.face_id, 2)
    assert away.mean() > 0.5
    assert (delta[away] <= 2).all(), (view, int(delta[away].max()), int((delta[away] > 2).sum()))
