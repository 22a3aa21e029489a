"""Shading from the visibility buffer to colours (renderer/shading/shade.py, §10.4, §10.6).

The raster stage leaves per sample the raster triangle seen there (-1 for none) and the
perspective-correct barycentrics in it. Flat shading gives each pixel its face's colour;
Gouraud interpolates its vertices' colours (eqs. 10.13-10.15), the back's where a two-sided
surface shows its back; the picture is the average of its samples rounded to 8 bits, a
scene in linear light sRGB-encoded on the way (IEC 61966-2-1). A face's side is decided by
its plane and the eye; lighting happens in world coordinates, recovered from NPC.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vrender.renderer.model import batch
from vrender.renderer.model.scene import Material, make_scene
from vrender.renderer.shading import shade
from vrender.renderer.stages import clip, project, transform
from vrender.renderer.stages.view import STANDARD_VIEWS, resolve

from scenes_for_tests import box

SETTINGS = settings(max_examples=50, deadline=None)
unit = st.floats(0.0, 1.0, width=32)


@st.composite
def visibility(draw, max_side=12):
    """(ids (H, W) int32 with -1 for the background, tri_face (T,) int64, n_faces)."""
    h, w = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    n_tri, n_faces = draw(st.integers(1, 8)), draw(st.integers(1, 6))
    ids = draw(arrays(np.int32, (h, w), elements=st.integers(-1, n_tri - 1)))
    tri_face = draw(arrays(np.int64, (n_tri,), elements=st.integers(0, n_faces - 1)))
    return ids, tri_face, n_faces


@SETTINGS
@given(visibility())
def test_the_faces_seen_are_those_of_the_triangles_at_some_pixel_in_order(vis):
    ids, tri_face, n_faces = vis
    seen = shade.seen_faces(ids, tri_face, n_faces)
    assert np.array_equal(seen, np.unique(tri_face[ids[ids >= 0]]))


@SETTINGS
@given(visibility(), st.data())
def test_flat_gives_each_pixel_its_faces_colour_and_the_background_elsewhere(vis, data):
    ids, tri_face, n_faces = vis
    rgb = data.draw(arrays(np.float32, (n_faces, 3), elements=unit))
    background = np.array(data.draw(st.tuples(unit, unit, unit, unit)), np.float32)
    pic = shade.resolve_flat(ids, tri_face, rgb, background)
    hit = ids >= 0
    assert np.array_equal(pic[hit, :3], rgb[tri_face[ids[hit]]])
    assert np.all(pic[hit, 3] == 1.0)
    assert np.array_equal(pic[~hit], np.broadcast_to(background, pic[~hit].shape))
    # straight to 8 bits: the same bytes as the float picture rounded
    fast = shade.resolve_flat8(ids, tri_face, rgb, background)
    assert np.array_equal(fast, shade.to_rgba8(pic))


def rounded(x):
    """0..1 to 8 bits, half up, clamped: the rounding of one sample."""
    return np.clip(np.floor(np.asarray(x, np.float64) * 255.0 + 0.5), 0, 255).astype(np.uint8)


@SETTINGS
@given(st.integers(1, 4), st.integers(1, 6), st.integers(1, 6), st.data())
def test_a_pixel_is_the_average_of_its_ssaa_x_ssaa_samples_rounded(ssaa, h, w, data):
    pic = data.draw(arrays(np.float32, (h * ssaa, w * ssaa, 4),
                           elements=st.floats(-0.25, 1.25, width=32)))
    out = shade.to_rgba8(pic, ssaa)
    assert out.shape == (h, w, 4) and out.dtype == np.uint8
    mean = pic.astype(np.float64).reshape(h, ssaa, w, ssaa, 4).mean(axis=(1, 3))
    expected = rounded(mean)
    if ssaa == 1:
        assert np.array_equal(out, expected)
    else:  # the sums' order may move a mean lying on a half level by one
        assert np.abs(out.astype(int) - expected).max() <= 1
        assert np.array_equal(out[(np.abs(mean * 255 - np.floor(mean * 255) - 0.5) > 1e-6)],
                              expected[(np.abs(mean * 255 - np.floor(mean * 255) - 0.5)
                                        > 1e-6)])


def srgb_encode(v):
    """IEC 61966-2-1's encoding of linear light v in 0..1."""
    v = np.clip(np.asarray(v, np.float64), 0.0, 1.0)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)


@SETTINGS
@given(arrays(np.float32, (4, 8, 4), elements=st.floats(-0.125, 1.125, width=32)))
def test_linear_light_is_srgb_encoded_then_rounded_and_alpha_only_rounded(pic):
    out = shade.to_rgba8(pic, 1, encode=True)
    level = srgb_encode(pic[..., :3]) * 255.0
    clear = np.abs(level - np.floor(level) - 0.5) > 1e-4  # not on a half level
    expected = rounded(srgb_encode(pic[..., :3]))
    assert np.array_equal(out[..., :3][clear], expected[clear])
    assert np.abs(out[..., :3].astype(int) - expected).max() <= 1
    assert np.array_equal(out[..., 3], rounded(pic[..., 3]))


def test_the_srgb_levels_begin_where_the_encoding_crosses_their_half_steps():
    """Every 8-bit level k > 0 begins at the linear light whose encoding is (k - 0.5) / 255:
    just below it the level is k - 1, at and above it k."""
    k = np.arange(1, 256)
    target = (k - 0.5) / 255.0
    start = np.where(target <= 0.04045, target / 12.92, ((target + 0.055) / 1.055) ** 2.4)
    # the float32 samples just below and at or just above each start
    f = start.astype(np.float32)
    below = np.where(f < start, f, np.nextafter(f, np.float32(-np.inf)))
    above = np.where(f >= start, f, np.nextafter(f, np.float32(np.inf)))
    assert np.all(below < start) and np.all(above >= start)
    pic = np.zeros((2, len(k), 4), np.float32)
    pic[0, :, 0] = below
    pic[1, :, 0] = above
    out = shade.to_rgba8(pic, 1, encode=True)
    assert np.array_equal(out[0, :, 0], k - 1)
    assert np.array_equal(out[1, :, 0], k)


@SETTINGS
@given(st.integers(1, 6), st.integers(1, 6), st.booleans(), st.data())
def test_gouraud_interpolates_the_vertex_colours_and_shows_the_back_where_seen(h, w, two,
                                                                             data):
    n_tri = data.draw(st.integers(1, 4))
    tri = np.arange(3 * n_tri, dtype=np.int64).reshape(n_tri, 3)
    ids = data.draw(arrays(np.int32, (h, w), elements=st.integers(-1, n_tri - 1)))
    b = data.draw(arrays(np.float32, (h, w, 3), elements=st.floats(0.0, 1.0, width=32)))
    b = b / np.maximum(b.sum(axis=2, keepdims=True), 1e-3)
    bary = np.ascontiguousarray(b[..., 1:], np.float32)
    lit = data.draw(arrays(np.float32, (3 * n_tri, 3), elements=st.floats(-0.5, 1.5,
                                                                          width=32)))
    back = (data.draw(arrays(np.float32, (3 * n_tri, 3), elements=unit)) if two
            else np.zeros((0, 3), np.float32))
    front = np.array(data.draw(st.lists(st.booleans(), min_size=n_tri, max_size=n_tri)))
    vlight = shade.VertexLight(lit, back, np.zeros((0, 6)), np.zeros((0, 6)))
    background = np.array([0.1, 0.2, 0.3, 0.0], np.float32)
    pic = shade.resolve_gouraud(ids, bary, tri, vlight, front, background)
    for y in range(h):
        for x in range(w):
            t = ids[y, x]
            if t < 0:
                assert np.array_equal(pic[y, x], background)
                continue
            b1, b2 = float(bary[y, x, 0]), float(bary[y, x, 1])
            weights = np.array([1.0 - b1 - b2, b1, b2])
            colours = back if two and not front[t] else lit
            expected = np.clip(weights @ colours[tri[t]].astype(np.float64), 0.0, 1.0)
            assert pic[y, x, :3] == pytest.approx(expected, abs=1e-6)
            assert pic[y, x, 3] == 1.0
    fast = shade.resolve_gouraud8(ids, bary, tri, vlight, front, background)
    assert np.array_equal(fast, shade.to_rgba8(pic))


@SETTINGS
@given(st.sampled_from(sorted(STANDARD_VIEWS)), st.data())
def test_a_face_is_front_facing_when_its_normal_turns_to_the_eye(name, data):
    """Decided from the face's plane and the eye (the COP, or the point at infinity against
    the DOP), for the triangle as the pipeline carries it in NPC."""
    vm = STANDARD_VIEWS[name]
    corners = np.array(data.draw(st.lists(st.tuples(*[st.floats(-2, 2)] * 3), min_size=3,
                                          max_size=3)))
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    assume(np.linalg.norm(normal) > 1e-2)
    normal /= np.linalg.norm(normal)
    eye = vm.eye_world()
    toward = eye[:3] - eye[3] * corners  # from each corner towards the eye
    dots = toward @ normal
    # clear of edge-on: all three corners agree, and by a margin
    assume(np.all(np.abs(dots) > 1e-3 * np.linalg.norm(toward, axis=1)))
    scene = make_scene("t", np.vstack([corners, corners[::-1]]), [0, 3, 6],
                       [0, 1, 2, 3, 4, 5], closed=False)
    viewing = resolve(vm, scene.bounds())
    m = viewing.clip_from_world
    faces = batch.FaceTable(scene.unit_normals(), np.zeros(2, np.int32))
    polys, codes = transform.to_clip(batch.from_scene(scene, faces=faces), m, 0)
    npc = project.to_npc(polys)
    tri = np.array([[0, 1, 2], [3, 4, 5]], np.int64)
    got = shade.front_facing(npc, tri, np.array([0, 1], np.int64), m, eye)
    assert got.tolist() == [dots[0] > 0, dots[0] < 0]


@SETTINGS
@given(st.sampled_from(sorted(STANDARD_VIEWS)),
       arrays(np.float64, (12, 3), elements=st.floats(-3, 3)))
def test_world_positions_are_recovered_from_npc(name, points):
    vm = STANDARD_VIEWS[name]
    viewing = resolve(vm, np.array([points.min(axis=0), points.max(axis=0)]))
    m = viewing.clip_from_world
    world = batch.Polys(xyzw=np.c_[points, np.ones(12)], attr=np.zeros((12, 0)),
                        start=np.arange(0, 13, 3, dtype=np.int64),
                        vert=np.arange(12, dtype=np.int64), face=np.arange(4, dtype=np.int64),
                        space="world")
    polys, _ = transform.to_clip(world, m, clip.ALL)
    w = polys.xyzw[:, 3]
    assume(np.all(w > 1e-6))  # in front of the eye, as clipping leaves every vertex
    npc = project.to_npc(polys)
    back = shade.world_positions(npc, m)
    assert np.allclose(back, points, atol=1e-7 * max(1.0, np.abs(points).max()))


@SETTINGS
@given(arrays(np.float64, (3, 3), elements=st.floats(-2, 2)),
       arrays(np.float64, (3,), elements=st.floats(0.05, 20.0)),
       st.floats(0, 1), st.floats(0, 1))
def test_npc_depth_is_the_depth_of_the_clip_space_point_of_the_barycentrics(xyz, w, s, t):
    """The barycentrics are perspective-correct: affine in clip space, so the sample's depth
    is z / w of the blend of the clip-space corners (NPC z is not affine in them)."""
    b1, b2 = s * (1 - t), t
    b = np.array([1 - b1 - b2, b1, b2])
    clip_pts = np.c_[xyz * w[:, None], w]  # corners in clip space
    npc = np.c_[xyz, w]
    ids = np.zeros((1, 1), np.int32)
    bary = np.array([[[b1, b2]]], np.float32)
    got = shade.npc_depth(ids, bary, np.array([[0, 1, 2]]), npc)[0, 0]
    b = np.array([1 - float(bary[0, 0, 0]) - float(bary[0, 0, 1]), float(bary[0, 0, 0]),
                  float(bary[0, 0, 1])])
    point = b @ clip_pts
    assert got == pytest.approx(point[2] / point[3], rel=1e-5, abs=1e-6)
    assert shade.npc_depth(np.full((1, 1), -1, np.int32), bary, np.array([[0, 1, 2]]),
                           npc)[0, 0] == -np.inf


# ---- base colours of the scene's faces -------------------------------------------------------

def cube(**extra):
    v, f = box()
    return make_scene("cube", v, np.arange(0, 25, 4), f.ravel(), **extra)


def test_a_faces_base_colour_is_its_materials_diffuse_colour_and_opacity():
    mats = (Material(name="a", diffuse=(0.2, 0.4, 0.6), transparency=0.25),
            Material(name="b", diffuse=(1.0, 0.5, 0.0)))
    scene = cube(face_material=np.array([0, 1, 0, 1, 0, 1]), materials=mats)
    base = shade.face_base_colours(scene)
    assert np.allclose(base[0::2], [0.2, 0.4, 0.6, 0.75])
    assert np.allclose(base[1::2], [1.0, 0.5, 0.0, 1.0])


def test_a_face_coloured_per_face_takes_its_own_colour():
    colours = np.random.default_rng(3).uniform(0, 1, (6, 4)).astype(np.float32)
    base = shade.face_base_colours(cube(face_colors=colours))
    assert np.allclose(base, colours, atol=1e-7)


def test_a_lit_face_without_colours_of_its_own_needs_no_base_colour_table(monkeypatch):
    """Lit flat faces without colours of their own take their colour and opacity from the
    material table: the (F, 4) base colours are not computed for them (a pass and 32 bytes
    per face of a first frame), opaque or transparent; they are for faces coloured per face."""
    from vrender.renderer.pipeline import RenderOptions, render

    asked = []
    computed = shade.face_base_colours
    monkeypatch.setattr(shade, "face_base_colours",
                        lambda scene: asked.append(scene) or computed(scene))
    colours = np.full((6, 4), 0.5, np.float32)
    colours[:, 3] = 1.0
    for transparency, face_colors, needed in ((0.0, None, False), (0.5, None, False),
                                              (0.0, colours, True)):
        asked.clear()
        scene = cube(materials=(Material(name="m", diffuse=(0.5, 0.5, 0.5),
                                         transparency=transparency),),
                     face_colors=face_colors)
        render(scene, RenderOptions(size=(32, 32)))
        assert bool(asked) is needed


@pytest.mark.parametrize("modulate", [False, True])
def test_a_face_coloured_per_vertex_takes_the_mean_of_its_vertices_colours(modulate):
    """VRML: the vertex colours replace the diffuse colour; glTF: they multiply it."""
    colours = np.random.default_rng(4).uniform(0, 1, (8, 4)).astype(np.float32)
    mat = Material(name="m", diffuse=(0.5, 1.0, 0.25), transparency=0.5, modulate=modulate)
    scene = cube(materials=(mat,), vertex_colors=colours)
    base = shade.face_base_colours(scene)
    v, f = box()
    mean = colours[f].astype(np.float64).mean(axis=1)
    rgb = mean[:, :3] * (0.5, 1.0, 0.25) if modulate else mean[:, :3]
    assert np.allclose(base[:, :3], rgb, atol=1e-6)
    assert np.allclose(base[:, 3], mean[:, 3] * 0.5, atol=1e-6)


def test_without_any_light_the_faces_show_their_colours_as_given():
    """§10.7.3: without any light specification the colour of faces is the one specified."""
    colours = np.random.default_rng(5).uniform(0, 1, (6, 4)).astype(np.float32)
    scene = cube(face_colors=colours)
    lighting = shade.Lighting.of(scene, np.zeros((0, 19)), np.array([0, 0, 1.0, 0]), False)
    assert lighting.unlit and lighting.coloured
    faces = batch.FaceTable(scene.unit_normals(), scene.face_material.astype(np.int32))
    lit = shade.light_faces(faces, lighting)
    assert lit.dtype == np.float32 and np.allclose(lit, colours[:, :3], atol=1e-7)
    only = np.array([4, 1], np.int64)
    assert np.array_equal(shade.light_faces(faces, lighting, only=only), lit[only])


@given(rows=st.integers(0, 40), width=st.integers(3, 12), data=st.data())
@settings(max_examples=60, deadline=None)
def test_a_block_of_a_tables_columns_is_read_in_the_table_itself(rows, width, data):
    """``batch.table_and_column`` gives the table and the first column of a block of its
    columns, without a copy; any other layout comes back as a contiguous copy at 0."""
    table = np.arange(rows * width, dtype=np.float64).reshape(rows, width)
    k = data.draw(st.integers(1, width))
    first = data.draw(st.integers(0, width - k))
    block = table[:, first:first + k]
    got, col = batch.table_and_column(block)
    assert np.array_equal(got[:, col:col + k], block)
    assert got.flags.c_contiguous and got.dtype == np.float64
    assert not got.flags.writeable
    if not block.flags.c_contiguous:  # a view of the table's rows, not a copy
        assert np.shares_memory(got, table) and col == first and got.shape == table.shape
    picked = table[::2, first:first + k]  # other rows: not a block of the table's rows
    got, col = batch.table_and_column(picked)
    assert np.array_equal(got[:, col:col + k], picked) and got.flags.c_contiguous


@given(seed=st.integers(0, 2 ** 32 - 1), first=st.integers(0, 5))
@settings(max_examples=30, deadline=None)
def test_lighting_columns_of_a_batch_table_equals_lighting_their_copy(seed, first):
    """Normals and colours handed as columns of a wider table light the points to the
    same bits as the same numbers handed contiguous."""
    from vrender.renderer.shading.illumination import light_points

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 300))
    table = rng.normal(size=(n, first + 8))
    normals, base = table[:, first:first + 3], np.abs(table[:, first + 3:first + 6])
    material = rng.integers(0, 2, n).astype(np.int32)
    from vrender.renderer.shading.illumination import MATERIAL_COLUMNS
    from vrender.renderer.shading.light import COLUMNS

    mats = np.zeros((2, len(MATERIAL_COLUMNS)))
    for name, value in (("dr", 0.8), ("dg", 0.6), ("db", 0.4), ("ka", 0.2), ("sr", 0.5),
                        ("sg", 0.5), ("sb", 0.5)):
        mats[:, MATERIAL_COLUMNS.index(name)] = value
    mats[:, MATERIAL_COLUMNS.index("exponent")] = rng.uniform(-1, 40, 2)
    lights = np.zeros((1, len(COLUMNS)))
    for c in ("r", "g", "b", "ar", "ag", "ab"):
        lights[0, COLUMNS.index(c)] = 1.0
    lights[0, COLUMNS.index("dx"):COLUMNS.index("dz") + 1] = rng.normal(size=3)
    eye = np.array([0.0, 0.0, 1.0, 0.0])
    kw = dict(side=1, spec_mode=0, want_factors=True, clamp32=True)
    a = light_points(normals, np.zeros((0, 3)), base, material, mats, lights, eye, **kw)
    b = light_points(normals.copy(), np.zeros((0, 3)), base.copy(), material, mats, lights,
                     eye, **kw)
    for x, y in zip(a, b):
        assert x.tobytes() == y.tobytes()
