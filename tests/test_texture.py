"""Texture mapping (§10.7.4, §10.7.6): coordinates, TextureTransform, wrap modes, filtering,
perspective correctness, and the textured models."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vrender.renderer.load import load_scene
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import Light, Material, Texture, TextureTransform, make_scene
from vrender.renderer.shading.texture import Atlas, default_mapping, sample_points, transform_matrix
from vrender.renderer.stages.view import look_at

from test_illumination import TOP, pixel, top

RED, GREEN, BLUE, WHITE = (255, 0, 0, 255), (0, 255, 0, 255), (0, 0, 255, 255), (255,) * 4


def quadrants(size=64):
    """Red lower left, green lower right, blue upper left, white upper right (in s, t)."""
    h = size // 2
    img = np.zeros((size, size, 4), np.uint8)
    img[h:, :h], img[h:, h:], img[:h, :h], img[:h, h:] = RED, GREEN, BLUE, WHITE
    return img


def textured_square(texture, uv=None, size=1.0):
    pts = np.array([(-size, -size, 0), (size, -size, 0), (size, size, 0), (-size, size, 0)])
    mat = Material(diffuse=(1, 1, 1), ambient_intensity=0.0, texture=texture)
    return make_scene("square", pts, [0, 4], [0, 1, 2, 3], None, (mat,),
                      uv=uv if uv is not None else default_mapping(pts), closed=False)


def unlit_top(scene, **kw):
    return top(scene, headlight=False, edges=False, **kw)


def test_texture_coordinates_start_at_the_lower_left_of_the_image():
    rgba = unlit_top(textured_square(Texture(image=quadrants())))
    assert tuple(rgba[pixel(-0.5, -0.5)]) == RED
    assert tuple(rgba[pixel(0.5, -0.5)]) == GREEN
    assert tuple(rgba[pixel(-0.5, 0.5)]) == BLUE
    assert tuple(rgba[pixel(0.5, 0.5)]) == WHITE


def test_texture_is_modulated_by_lighting():
    light = Light(kind="directional", direction=(0, 0, -1), intensity=0.5)
    scene = textured_square(Texture(image=quadrants())).replace(lights=(light,))
    rgba = top(scene, edges=False)
    assert tuple(rgba[pixel(0.5, -0.5)][:3]) == (0, 128, 0)


def test_texture_transform_stores_the_inverse_map():
    """§10.7.6: scale 2 2 in the node shrinks the picture to half (and repeats it):
    the node's fields map texture coordinates, the picture moves the other way."""
    tex = Texture(image=quadrants(), transform=TextureTransform(scale=(2.0, 2.0)))
    rgba = unlit_top(textured_square(tex))
    # the lower-left quarter of the square now holds the whole picture
    assert tuple(rgba[pixel(-0.75, -0.75)]) == RED
    assert tuple(rgba[pixel(-0.25, -0.25)]) == WHITE
    assert tuple(rgba[pixel(0.25, 0.25)]) == RED  # repeated


def test_texture_transform_follows_vrml_equation():
    """Tc' = -C x S x R x C x T x Tc: translate, move by the centre, rotate, scale, move
    back."""
    t = TextureTransform(center=(0.25, -0.5), rotation=0.3, scale=(2.0, 0.5),
                         translation=(0.1, 0.2))
    m = transform_matrix(t)
    tc = np.array([0.4, 0.7])
    c, s = math.cos(0.3), math.sin(0.3)
    p = tc + (0.1, 0.2) + (0.25, -0.5)
    p = np.array([c * p[0] - s * p[1], s * p[0] + c * p[1]]) * (2.0, 0.5) - (0.25, -0.5)
    assert np.allclose(m[:, :2] @ tc + m[:, 2], p)


def test_plasm_rotation_about_the_centre_turns_the_picture_clockwise():
    """Script 10.7.9's out1: the picture rotated by -pi/4 about (0.5, 0.5): the node has
    center (-0.5, -0.5) and rotation pi/4; the picture's centre stays put and it turns
    clockwise: its lower right (green) corner comes to the bottom of the square, its lower
    left (red) one to the left."""
    from vrender.scenes.textured import full_texture

    tex = full_texture(quadrants(), False, False, (0.5, 0.5), -math.pi / 4, (1, 1))
    assert tex.transform.center == (-0.5, -0.5) and tex.transform.rotation == math.pi / 4
    rgba = unlit_top(textured_square(tex))
    assert tuple(rgba[pixel(0.0, -0.6)]) == GREEN
    assert tuple(rgba[pixel(-0.6, 0.0)]) == RED
    assert tuple(rgba[pixel(0.0, 0.6)]) == BLUE
    assert tuple(rgba[pixel(0.6, 0.0)]) == WHITE


def test_repeat_wraps_and_clamp_holds_the_edge_texels():
    uv = np.array([(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)])
    wrap = unlit_top(textured_square(Texture(image=quadrants()), uv=uv))
    clamp = unlit_top(textured_square(Texture(image=quadrants(), repeat_s=False), uv=uv))
    assert tuple(wrap[pixel(0.25, -0.5)]) == RED     # s = 1.25 wraps to 0.25
    assert tuple(clamp[pixel(0.25, -0.5)]) == GREEN  # s = 1.25 holds the right edge


def test_default_mapping_keeps_the_picture_proportions_script_10_7_6():
    """CUBOID <4,3>: s along x from 0 to 1, t along y from 0 to 3/4 (the top quarter of
    the picture is not used); CUBOID <3,4>: s runs along y."""
    wide = default_mapping(np.array([(0, 0, 0), (4, 0, 0), (4, 3, 0), (0, 3, 0)], float))
    assert np.allclose(wide, [(0, 0), (1, 0), (1, 0.75), (0, 0.75)])
    tall = default_mapping(np.array([(0, 0, 0), (3, 0, 0), (3, 4, 0), (0, 4, 0)], float))
    assert np.allclose(tall, [(0, 0), (0, 0.75), (1, 0.75), (1, 0)])


def test_repetition_script_10_7_10():
    """repeatedTexture:<1/3,1/2>: 3 x 2 copies of the picture on the unit square."""
    from vrender.scenes.textured import full_texture

    tex = full_texture(quadrants(), True, True, (0, 0), 0.0, (1 / 3, 1 / 2))
    rgba = unlit_top(textured_square(tex))
    # the lower-left copy spans x in [-1, -1/3], y in [-1, 0]: red in its lower left
    for k in range(3):
        x0 = -1 + 2 * k / 3
        assert tuple(rgba[pixel(x0 + 0.1, -0.8)]) == RED
        assert tuple(rgba[pixel(x0 + 0.1, 0.2)]) == RED
        assert tuple(rgba[pixel(x0 + 0.55, 0.8)]) == WHITE


def test_bilinear_filtering_between_texels():
    img = np.zeros((1, 2, 4), np.uint8)
    img[0, 0], img[0, 1] = (0, 0, 0, 255), (200, 200, 200, 255)
    atlas = Atlas([Texture(image=img, repeat_s=False, repeat_t=False)])
    # texel centres at s = 0.25 and 0.75: halfway between is the mean
    assert np.allclose(sample_points(atlas, 0, [(0.5, 0.5)])[0, :3], 100 / 255)
    assert np.allclose(sample_points(atlas, 0, [(0.25, 0.5)])[0, :3], 0.0)


def checker(n=8, size=256):
    k = size // n
    y, x = np.mgrid[0:size, 0:size]
    on = ((x // k) + (y // k)) % 2 == 0
    img = np.where(on[..., None], 255, 0).astype(np.uint8)
    return np.concatenate([np.repeat(img, 3, axis=2), np.full((size, size, 1), 255,
                                                              np.uint8)], axis=2)


def test_minified_checkerboard_turns_grey_instead_of_aliasing():
    """Mipmaps: a 64 x 64 checkerboard squeezed into 10 x 10 pixels averages to grey."""
    scene = textured_square(Texture(image=checker(64, 256)))
    rgba = render(scene, RenderOptions(view=TOP, frame="window", size=(10, 10),
                                       headlight=False, edges=False)).rgba
    assert np.abs(rgba[..., 0].astype(int) - 128).max() <= 3


def test_a_checkerboard_in_perspective_keeps_its_lines_straight():
    """Perspective-correct texture coordinates: the edge s = 1/2 of a checkerboard on a
    square of two triangles, seen in perspective, is a straight line in the picture (an
    affine interpolation would bend it at the diagonal)."""
    scene = textured_square(Texture(image=checker(2, 256)))
    view = look_at((0.3, -2.5, 1.2), (0, 0, 0), (0, 0, 1), 50)
    rgba = render(scene, RenderOptions(view=view, frame="window", size=(300, 300),
                                       headlight=False, edges=False)).rgba
    grey = rgba[..., 0].astype(float)
    rows, cols = [], []
    for r in range(300):
        line = grey[r]
        inside = np.flatnonzero(line < 250)
        if len(inside) < 40:
            continue
        lo, hi = inside[0] + 5, inside[-1] - 5
        seg = line[lo:hi]
        flips = np.flatnonzero(np.diff((seg > 127).astype(int)) != 0)
        if len(flips) == 1:
            k = flips[0]
            a, b = seg[k], seg[k + 1]
            rows.append(r)
            cols.append(lo + k + (a - 127.5) / (a - b))
    rows, cols = np.array(rows), np.array(cols)
    assert len(rows) > 60
    fit = np.polyfit(rows, cols, 1)
    assert np.abs(np.polyval(fit, rows) - cols).max() < 0.6


@pytest.mark.parametrize("model", [
    "khronos-box-textured/BoxTextured.glb", "khronos-duck/Duck.glb",
    "khronos-suzanne/Suzanne.gltf", "khronos-negative-scale-test/NegativeScaleTest.glb",
    "assimp-spider/spider.obj", "tests:khronos-cesium-milk-truck/CesiumMilkTruck.glb",
    "tests:khronos-fox/Fox.glb"])
def test_textured_models_show_their_textures(models, own_models, model):
    """Each pixel's colour follows the texel under it: the picture has the texture's
    variety, which the untextured render of the same geometry lacks. Seen from the front of
    a +y-up model (glTF's +z, turned to -y: the standard views look from +y, at its back).
    The milk truck and the fox are kept in tests/models ("tests:")."""
    import warnings

    path = own_models / model[6:] if model.startswith("tests:") else models / model
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene(str(path))
    assert any(m.texture is not None for m in scene.materials)
    opts = dict(vpn=(1, -2, 1), size=(160, 120), headlight=False, edges=False)
    textured = render(scene, RenderOptions(**opts)).rgba
    plain = scene.replace(materials=tuple(
        Material(name=m.name, diffuse=m.diffuse) for m in scene.materials))
    untextured = render(plain, RenderOptions(**opts)).rgba
    covered = textured[..., 3] > 0
    distinct = len(np.unique(textured[covered][:, :3], axis=0))
    assert distinct > 4 * len(np.unique(untextured[covered][:, :3], axis=0))


def test_spot_takes_its_texture_given_through_the_api(models):
    """An OBJ with texture coordinates and no .mtl (spot): its picture given as a
    Texture shows on it."""
    from PIL import Image

    scene = load_scene(str(models / "spot" / "spot_quadrangulated.obj"))
    img = np.asarray(Image.open(models / "spot" / "spot_texture.png").convert("RGBA"))
    scene = scene.replace(materials=(Material(texture=Texture(image=img)),))
    rgba = render(scene, RenderOptions(view="trimetric", size=(160, 120), headlight=False,
                                       edges=False)).rgba
    assert len(np.unique(rgba[rgba[..., 3] > 0][:, :3], axis=0)) > 200


def test_gltf_sampler_and_texture_transform():
    """CLAMP_TO_EDGE -> clamp; KHR_texture_transform's offset, rotation and scale in glTF's
    v-down coordinates, applied to ours (v up)."""
    from vrender.renderer.load.gltf_material import texture_transform, wrap_modes

    info = {"wrap": (33071, 10497), "transform": {"offset": [0.25, 0.5], "rotation": 0.4,
                                                  "scale": [2.0, 2.0]}}
    assert wrap_modes(info, "x") == (False, True)
    m = transform_matrix(texture_transform(info))
    uv = np.array([0.3, 0.8])                       # ours: v up
    g = np.array([uv[0], 1 - uv[1]])                # glTF's: v down
    c, s = math.cos(0.4), math.sin(0.4)
    g2 = np.array([[c, s], [-s, c]]) @ (g * 2.0) + (0.25, 0.5)
    assert np.allclose(m[:, :2] @ uv + m[:, 2], [g2[0], 1 - g2[1]])
    skew = {"wrap": (10497, 10497), "transform": {"rotation": 0.4, "scale": [2.0, 0.5]}}
    t = texture_transform(skew)
    assert t.matrix is not None
    g = np.array([uv[0], 1 - uv[1]])
    g2 = np.array([[c, s], [-s, c]]) @ (g * (2.0, 0.5))
    m = transform_matrix(t)
    assert np.allclose(m[:, :2] @ uv + m[:, 2], [g2[0], 1 - g2[1]])
