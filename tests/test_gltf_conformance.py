"""The Khronos glTF test models ("boards", tests/models/khronos-*-test): each rendered from
its front and checked, pixel by pixel, the way the board asks a viewer to be checked.

Every board is seen in its own coordinates, whatever the up-axis turn for +y-up files is:
``up_axis="+z"`` takes the file's coordinates as they are, and a parallel view down -z
(``vpn`` +z, ``vuv`` +y) looks at the asset's front (+z, glTF 2.0) with its +y up, fitted to
the picture. Regions are found by what the render says is seen at each pixel (its scene
face, hence its part or material), not by pixel positions, so the checks do not depend on
the framing.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
from vrender.renderer.pipeline import render
from vrender.renderer.kernels.srgb import encode

FRONT = dict(up_axis="+z", vpn=(0.0, 0.0, 1.0), vuv=(0.0, 1.0, 0.0), projection="parallel")

BOARDS = {
    "TextureCoordinateTest": "khronos-texture-coordinate-test/TextureCoordinateTest.glb",
    "TextureTransformTest": "khronos-texture-transform-test/TextureTransformTest.gltf",
    "VertexColorTest": "khronos-vertex-color-test/VertexColorTest.glb",
    "TextureSettingsTest": "khronos-texture-settings-test/TextureSettingsTest.glb",
    "AlphaBlendModeTest": "khronos-alpha-blend-mode-test/AlphaBlendModeTest.glb",
    "UnlitTest": "khronos-unlit-test/UnlitTest.glb",
    "MultiUVTest": "khronos-multi-uv-test/MultiUVTest.glb",
    "TextureTransformMultiTest":
        "khronos-texture-transform-multi-test/TextureTransformMultiTest.glb",
}

_scenes: dict = {}


def board(own_models, name):
    if name not in _scenes:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the boards' left-out normal maps and the like
            _scenes[name] = load_scene(str(own_models / BOARDS[name]))
    return _scenes[name]


def front(own_models, name, size=(640, 480), **options):
    """(scene, Result) of a board seen from its front."""
    scene = board(own_models, name)
    return scene, render(scene, RenderOptions(size=size, **{**FRONT, **options}))


def where(scene, result, parts=(), materials=()) -> np.ndarray:
    """(H, W) bool: the pixels that show a face of these parts or materials."""
    face = result.face_id
    seen = face >= 0
    f = np.maximum(face, 0)
    keep = np.zeros(scene.n_faces, bool)
    for p in parts:
        k = scene.part_names.index(p)
        keep[scene.part_start[k]:scene.part_start[k + 1]] = True
    names = [m.name for m in scene.materials]
    for m in materials:
        keep |= scene.face_material == names.index(m)
    return seen & keep[f]


def rgb(result) -> np.ndarray:
    return result.rgba[..., :3].astype(int)


def reds(result) -> np.ndarray:
    """The red of the boards' failure marks: saturated, bright red."""
    c = rgb(result)
    return (c[..., 0] > 150) & (c[..., 1] < 90) & (c[..., 2] < 90)


def greens(result) -> np.ndarray:
    c = rgb(result)
    return (c[..., 1] > 120) & (c[..., 1] > c[..., 0] + 50) & (c[..., 1] > c[..., 2] + 50)


def box(mask: np.ndarray) -> tuple:
    """(row0, row1, col0, col1) of the mask's pixels, inclusive."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return rows[0], rows[-1], cols[0], cols[-1]


# ---- the boards ---------------------------------------------------------------------------

def test_texture_coordinate_test_puts_each_corner_of_the_image_in_its_corner(own_models):
    """Each coloured square shows its factor's hue, and the checkered corner of the image
    (texture coordinates near (0, 0) at the image's top left) in the board's corner of that
    square: the dark texels' centre lies towards that corner."""
    scene, res = front(own_models, "TextureCoordinateTest", edges=False)
    c = rgb(res)
    expect = {"TopLeftObj": ((-1, -1), "yellow"), "TopRightObj": ((-1, 1), "red"),
              "BottomLeftObj": ((1, -1), "blue"), "BottomRightObj": ((1, 1), "green")}
    for part, ((down, right), hue) in expect.items():
        mask = where(scene, res, parts=[part])
        assert mask.sum() > 2000, part
        r0, r1, c0, c1 = box(mask)
        dark = mask & (c.sum(axis=2) < 150)
        light = mask & ~dark
        assert dark.sum() > 50, part
        rows, cols = np.nonzero(dark)
        centre_r, centre_c = (r0 + r1) / 2, (c0 + c1) / 2
        assert np.sign(rows.mean() - centre_r) == down, part
        assert np.sign(cols.mean() - centre_c) == right, part
        mean = c[light].mean(axis=0)
        channel = {"yellow": (mean[0] > 150 and mean[1] > 150 and mean[2] < 80),
                   "red": (mean[0] > 150 and mean[1] < 120 and mean[2] < 60),
                   "blue": (mean[2] > 150 and mean[0] < 60),
                   "green": (mean[1] > 150 and mean[0] < 60 and mean[2] < 60)}[hue]
        assert channel, (part, mean)


def test_texture_transform_test_offsets_rotation_and_scale(own_models):
    """The offset tiles show their own colours (yellow means the offset was not applied);
    the arrow of each of the rotation, scale and combined tiles points at its green marker,
    not at the yellow (transform not applied) or red (applied the wrong way) one."""
    scene, res = front(own_models, "TextureTransformTest", size=(900, 600), edges=False)
    c = rgb(res)
    for part in ("Offset U", "Offset V", "Offset UV"):
        mask = where(scene, res, parts=[part])
        yellow = mask & (c[..., 0] > 180) & (c[..., 1] > 180) & (c[..., 2] < 100)
        assert mask.sum() > 1000 and yellow.sum() < 0.01 * mask.sum(), part
    for tile in ("Rotation", "Scale", "All"):
        region = where(scene, res, parts=[tile])
        arrow = region & (c.sum(axis=2) < 120)
        assert arrow.sum() > 100, tile
        tip = arrow_tip(arrow)
        size = box(region)[1] - box(region)[0]

        def distance(marker):
            m = where(scene, res, parts=[f"{tile} - {marker}"])
            assert m.any(), (tile, marker)
            return float(np.hypot(*(np.argwhere(m).mean(axis=0) - tip)))

        assert distance("Correct") < 0.2 * size, tile
        for other in ("Not Supported", "Error"):
            if f"{tile} - {other}" in scene.part_names:
                assert distance(other) > 2 * distance("Correct"), (tile, other)


def arrow_tip(arrow: np.ndarray) -> np.ndarray:
    """(row, col) of an arrow's tip: the far end, along its axis, of its heavier (head)
    end."""
    p = np.argwhere(arrow).astype(float)
    centre = p.mean(axis=0)
    axis = np.linalg.svd(p - centre, full_matrices=False)[2][0]
    t = (p - centre) @ axis
    lo, hi = np.quantile(t, [0.2, 0.8])
    # the head is the wider end: more pixels in its fifth of the length
    if (t <= t.min() + (t.max() - t.min()) / 5).sum() > (t >= t.max() - (t.max() - t.min()) / 5).sum():
        axis, t = -axis, -t
    return centre + axis * t.max()


def test_vertex_color_test_shows_no_x_marks(own_models):
    """COLOR_0 multiplies the texture: the test row's checks are pure red, green and blue,
    with none of the cyan, magenta and yellow X marks that show when it does not."""
    scene, res = front(own_models, "VertexColorTest")
    c = rgb(res)
    mask = where(scene, res, parts=["VertexColorTest"])
    hi, lo = 150, 100
    cyan = (c[..., 0] < lo) & (c[..., 1] > hi) & (c[..., 2] > hi)
    magenta = (c[..., 0] > hi) & (c[..., 1] < lo) & (c[..., 2] > hi)
    yellow = (c[..., 0] > hi) & (c[..., 1] > hi) & (c[..., 2] < lo)
    for name, marks in (("cyan", cyan), ("magenta", magenta), ("yellow", yellow)):
        assert (marks & mask).sum() == 0, name
    for channel in range(3):
        pure = mask & (c[..., channel] > hi) & (np.delete(c, channel, axis=2) < lo).all(axis=2)
        assert pure.sum() > 200, channel  # each check, in both rows


def test_texture_settings_test_shows_no_red_crosses(own_models):
    """doubleSided false culls the back of the single-sided plane; MIRRORED_REPEAT mirrors;
    REPEAT repeats and CLAMP_TO_EDGE clamps: no red X anywhere, a green check or box in
    every test."""
    scene, res = front(own_models, "TextureSettingsTest", size=(640, 640))
    red = reds(res)
    assert red.sum() == 0, int(red.sum())
    green = greens(res)
    for mat in ("TextureMirrorMaterialT", "TextureMirrorMaterialS", "TextureRepeatMaterialT",
                "TextureRepeatMaterialS", "TextureClampMaterialT", "TextureClampMaterialS",
                "DoubleSidedMaterial", "SingleSidedMaterial"):
        mask = where(scene, res, materials=[mat])
        assert (mask & green).sum() > 20, mat


def test_alpha_blend_mode_test_has_no_red_cross(own_models):
    """OPAQUE ignores the texture's alpha (its zero-alpha check stays), BLEND blends (its
    zero-alpha red X vanishes): no red X beside either label, a green check beside each."""
    scene, res = front(own_models, "AlphaBlendModeTest", size=(1600, 500))
    assert reds(res).sum() == 0, int(reds(res).sum())
    # the label strip: two green checks in it, one beside each label
    r0, r1, _, _ = box(where(scene, res, parts=["DecalOpaque"]))
    green = greens(res)[r0:r1 + 1]
    columns = np.flatnonzero(green.sum(axis=0) > 0)
    blobs = 1 + int((np.diff(columns) > 3).sum()) if len(columns) else 0
    assert blobs == 2 and green.sum() > 60, (blobs, int(green.sum()))


@pytest.mark.parametrize("part, cutoff", [("TestCutoff25", 0.25), ("TestCutoffDefault", 0.5),
                                          ("TestCutoff75", 0.75)])
def test_alpha_blend_mode_test_cuts_the_mask_bars_at_their_cutoffs(own_models, part, cutoff):
    """MASK keeps a sample where alpha >= alphaCutoff (0.5 when not given) and drops the
    rest: down the middle of each bar, the board (behind) shows from the bar's top border
    to the cut line, and the bar from there down; the cut line is where the board's green
    arrow beside the bar points (its tip, the middle of the triangle)."""
    scene, res = front(own_models, "AlphaBlendModeTest", size=(1600, 500))
    bar = where(scene, res, parts=[part])
    r0, r1, c0, c1 = box(bar)
    middle = bar[:, (c0 + c1) // 2]
    rows = np.flatnonzero(middle)
    gaps = np.flatnonzero(np.diff(rows) > 1)
    assert len(gaps) == 1, "the bar is not cut once down its middle"
    cut = rows[gaps[0] + 1]
    arrow = where(scene, res, parts=["GreenArrows"])
    arrow[:, :c1] = False
    arrow[:, c1 + 40:] = False
    assert arrow.sum() > 30
    ay, _ = np.nonzero(arrow)
    tip = (ay.min() + ay.max()) / 2
    assert abs(cut - tip) <= 2.0, (cut, tip)
    # and the cut is where the ramp is at the cutoff: a quarter of the bar per 0.25
    assert 0.2 < (cut - r0) / (r1 - r0) < 0.95


def test_unlit_test_shows_its_factors_within_a_level(own_models):
    """KHR_materials_unlit: every pixel of each object is its base colour factor (linear),
    sRGB-encoded: #FF7F00 and #007FFF within a level, whatever light there is."""
    scene, res = front(own_models, "UnlitTest", edges=False)
    c = rgb(res)
    for part, factor in (("Orange Object", (1.0, 0.217637640824031, 0.0)),
                         ("Blue Object", (0.0, 0.217637640824031, 1.0))):
        mask = where(scene, res, parts=[part])
        assert mask.sum() > 5000
        expected = np.round(encode(factor) * 255).astype(int)
        assert np.abs(c[mask] - expected).max() <= 1, (part, expected,
                                                       np.unique(c[mask], axis=0)[:5])


def test_multi_uv_test_cube_shows_its_emissive_texture(own_models):
    """emissive = emissiveFactor x emissiveTexture read on TEXCOORD_1: the cube's face
    shows the emissive texture's green glTF logo (which that set maps every face to), not
    its "Multiple UVs not supported" text (where TEXCOORD_0 would take it), and not a
    blank white (the emissive factor without its texture)."""
    scene, res = front(own_models, "MultiUVTest", edges=False)
    c = rgb(res)
    cube = where(scene, res, parts=["Cube"])
    assert cube.sum() > 20000
    base = np.median(c[cube], axis=0)
    # the base colour texture's colour shows around the logo, neither white nor black
    assert 60 < base.max() and base.min() < 230, base
    # the logo: the base colour plus the logo's green (140, 198, 63 in the texture)
    logo = cube & (c[..., 1] > base[1] + 40) & (c[..., 1] > c[..., 2] + 80)
    assert logo.sum() > 0.03 * cube.sum(), logo.sum()
    white = cube & (c.min(axis=2) > 245)
    assert white.sum() < 0.01 * cube.sum(), white.sum()


@pytest.mark.parametrize("row", ["BaseColor", "Emission", "Unlit"])
def test_texture_transform_multi_test_uv1_looks_like_uv0_and_the_sample(own_models, row):
    """TEXCOORD_1 and KHR_texture_transform on each texture: the row's "UV 0", "UV 1" and
    "Sample" tiles look alike (the sample needs no transform); a tile whose set was not
    used is blank, one whose transform was not applied shows a crossed-out circle."""
    scene, res = front(own_models, "TextureTransformMultiTest", size=(800, 1000),
                       edges=False)
    c = rgb(res).astype(float)
    boxes = [box(where(scene, res, parts=[f"{row}{col}"])) for col in ("UV0", "UV1", "Sample")]

    def inner(b, dy=0, dx=0):
        r0, r1, c0, c1 = b
        m = (r1 - r0) // 6
        return c[r0 + m + dy:r1 - m + dy, c0 + m + dx:c0 + (r1 - r0) - m + dx]

    sample = inner(boxes[2])
    contrast = sample.max(axis=(0, 1)) - sample.min(axis=(0, 1))
    assert contrast.max() > 100, "the sample tile shows no check mark"
    for k, col in ((0, "UV0"), (1, "UV1")):
        # the tiles' own placement on the board may differ by a pixel or two
        diff = min(np.abs(inner(boxes[k], dy, dx) - sample).mean()
                   for dy in range(-3, 4) for dx in range(-3, 4))
        assert diff < 12, (row, col, diff)
