"""glTF 2.0 as its specification says: the accessor reader, primitive modes, required
extensions, and the material rules (base colour = factor x texture x COLOR_0, texture
coordinate sets, samplers, doubleSided, alpha modes, emissive, unlit, linear light), through
the picture and the other outputs. Small files made here (``gltf_files``), and Khronos
sample files of tests/models where a real file shows it."""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import vrender
from gltf_files import Gltf
from vrender.cli.main import main
from vrender.renderer.errors import RenderWarning, SceneError
from vrender.renderer.kernels import geometry
from vrender.renderer.load import gltf, load_scene
from vrender.renderer.load.gltf_accessors import AccessorError, Accessors, normalised
from vrender.renderer.options import RenderOptions
from vrender.renderer.pipeline import render
from vrender.renderer.model.scene import SceneWarning, Texture
from vrender.renderer.kernels.srgb import decode, encode
from vrender.renderer.shading.texture import Atlas, sample_points

#: the asset's front (+z) in its own coordinates, +y up, fitted
FRONT = dict(up_axis="+z", vpn=(0.0, 0.0, 1.0), vuv=(0.0, 1.0, 0.0), projection="parallel",
             edges=False, size=(64, 64))


def run(capfdbinary, *args):
    """The render command's exit status, standard output and standard error."""
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out.decode(errors="replace"), err.decode(errors="replace")


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SceneWarning)
        return load_scene(str(path))


def picture(path, **options) -> np.ndarray:
    return render(load(path), RenderOptions(**{**FRONT, **options})).rgba


def seen(path, **options) -> np.ndarray:
    """(n, 3) int the colours of the pixels that show a face."""
    res = render(load(path), RenderOptions(**{**FRONT, **options}))
    return res.rgba[res.face_id >= 0][:, :3].astype(int)


def centre(rgba) -> np.ndarray:
    h, w = rgba.shape[:2]
    return rgba[h // 2, w // 2, :3].astype(int)


def level(linear) -> np.ndarray:
    """8-bit sRGB levels of linear light."""
    return np.round(encode(linear) * 255).astype(int)


def unlit(**pbr) -> dict:
    return {"extensions": {"KHR_materials_unlit": {}}, "pbrMetallicRoughness": pbr}


def texel_image(rgba, size=4) -> np.ndarray:
    return np.tile(np.asarray(rgba, np.uint8), (size, size, 1))


# ---- the accessor reader --------------------------------------------------------------------

def reader(g: Gltf) -> Accessors:
    return Accessors(g.doc, [bytes(g.data)])


@pytest.mark.parametrize("dtype, values, expected", [
    ("uint8", [0, 128, 255], [0.0, 128 / 255, 1.0]),
    ("int8", [-128, -127, 0, 127], [-1.0, -1.0, 0.0, 1.0]),
    ("uint16", [0, 32768, 65535], [0.0, 32768 / 65535, 1.0]),
    ("int16", [-32768, -32767, 16384, 32767], [-1.0, -1.0, 16384 / 32767, 1.0]),
])
def test_normalised_integer_accessors_are_read_as_the_specification_converts(
        dtype, values, expected):
    g = Gltf()
    i = g.accessor(np.array(values, dtype), normalized=True)
    np.testing.assert_allclose(reader(g).floats(i)[:, 0], expected, rtol=1e-6)
    np.testing.assert_allclose(normalised(np.array(values, dtype)), expected, rtol=1e-6)


def test_integer_accessors_that_are_not_normalised_are_their_numbers():
    """KHR_mesh_quantization: 16-bit positions are numbers, undone by the node's scale."""
    g = Gltf()
    i = g.accessor(np.array([[1, -2, 300]], np.int16))
    np.testing.assert_array_equal(reader(g).floats(i), [[1.0, -2.0, 300.0]])


def test_interleaved_attributes_are_read_with_their_byte_stride():
    g = Gltf()
    pos = np.arange(12, dtype=np.float32).reshape(4, 3)
    nrm = -np.arange(12, dtype=np.float32).reshape(4, 3)
    view = g.view(np.hstack([pos, nrm]).tobytes(), stride=24)
    a = g.accessor(None, view=view, count=4, kind="VEC3", ctype=5126)
    b = g.accessor(None, view=view, byte_offset=12, count=4, kind="VEC3", ctype=5126)
    r = reader(g)
    np.testing.assert_array_equal(r.floats(a), pos)
    np.testing.assert_array_equal(r.floats(b), nrm)


def test_sparse_accessors_substitute_their_values_on_the_base_or_on_zeros():
    g = Gltf()
    base = np.arange(10, dtype=np.float32).reshape(5, 2)
    sparse = g.sparse(np.array([1, 4], np.uint16), np.array([[9, 9], [7, 7]], np.float32))
    on_base = g.accessor(base, sparse=sparse)
    on_zeros = g.accessor(None, count=5, kind="VEC2", ctype=5126,
                          sparse=g.sparse(np.array([2], np.uint8),
                                          np.array([[3, 4]], np.float32)))
    r = reader(g)
    expect = base.copy()
    expect[[1, 4]] = [[9, 9], [7, 7]]
    np.testing.assert_array_equal(r.floats(on_base), expect)
    zeros = np.zeros((5, 2))
    zeros[2] = [3, 4]
    np.testing.assert_array_equal(r.floats(on_zeros), zeros)


def test_mat2_of_bytes_skips_the_padding_of_each_column():
    g = Gltf()
    # two MAT2 of unsigned bytes: each column of 2 bytes padded to 4
    raw = bytes([1, 2, 0, 0, 3, 4, 0, 0, 5, 6, 0, 0, 7, 8, 0, 0])
    i = g.accessor(None, view=g.view(raw), count=2, kind="MAT2", ctype=5121)
    np.testing.assert_array_equal(reader(g).read(i), [[1, 2, 3, 4], [5, 6, 7, 8]])


@pytest.mark.parametrize("edit, message", [
    (lambda a, g: a.update(count=99), "needs"),
    (lambda a, g: a.update(byteOffset=40), "needs"),
    (lambda a, g: a.update(componentType=5124), "componentType"),
    (lambda a, g: a.update(bufferView=7), "buffer view 7"),
    (lambda a, g: a.update(sparse=g.sparse(np.array([9], np.uint8),
                                           np.array([[0, 0, 0]], np.float32))), "sparse index"),
])
def test_an_accessor_the_data_cannot_hold_is_refused_naming_it(edit, message):
    g = Gltf()
    i = g.accessor(np.zeros((4, 3), np.float32))
    edit(g.doc["accessors"][i], g)
    with pytest.raises(AccessorError, match=message):
        reader(g).floats(i)


def test_the_quantised_duck_renders_as_the_duck(models, own_models):
    """KHR_mesh_quantization (required by the file): 16-bit positions and texture
    coordinates, 8-bit normals, undone by the node's scale and the texture's transform."""
    quantised = load(own_models / "khronos-duck-quantized" / "Duck.gltf")
    duck = load(models / "khronos-duck" / "Duck.glb")
    assert quantised.n_faces == duck.n_faces
    np.testing.assert_allclose(quantised.bounds(), duck.bounds(), atol=1e-3)
    opts = RenderOptions(size=(160, 120), view="trimetric")
    a = render(quantised, opts).rgba.astype(int)
    b = render(duck, opts).rgba.astype(int)
    assert (np.abs(a - b).max(axis=2) > 8).mean() < 0.01


# ---- primitives and extensions -----------------------------------------------------------

def test_strips_and_fans_are_triangulated_facing_as_their_first_triangle(tmp_path):
    g = Gltf()
    strip = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [2, 0, 0], [2, 1, 0]],
                     np.float32)
    fan = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [-1, 1, 0]], np.float32) \
        + (5, 0, 0)
    p_strip = {"attributes": {"POSITION": g.accessor(strip)}, "mode": 5,
               # a restart: the vertex 3 repeated joins two strips by degenerate triangles
               "indices": g.accessor(np.array([1, 0, 3, 2, 2, 2, 3, 4, 5], np.uint8))}
    p_fan = {"attributes": {"POSITION": g.accessor(fan.astype(np.float32))}, "mode": 6}
    g.node(mesh=g.mesh(p_strip, p_fan))
    g.gltf(tmp_path / "modes.gltf")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the restart's triangles are not "degenerate faces"
        s = load_scene(str(tmp_path / "modes.gltf"))
    tri = s.poly_vert.reshape(-1, 3)
    p = s.positions[tri]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    # the strip's 7 triangles less its 3 repeating a vertex, and the fan's 3
    assert len(tri) == 4 + 3
    # every triangle turns the way its primitive's first one does
    assert (np.sign(n[:, 2]) == np.sign(n[0, 2])).all() and np.all(np.abs(n[:, 2]) > 0)


@pytest.mark.parametrize("mode, name", [(0, "POINTS"), (1, "LINES"), (3, "LINE_STRIP")])
def test_points_and_lines_are_refused_in_one_line(tmp_path, mode, name):
    g = Gltf()
    prim = g.quad()
    prim["mode"] = mode
    g.node(mesh=g.mesh(prim))
    g.gltf(tmp_path / "lines.gltf")
    with pytest.raises(SceneError, match=rf"made of {name} \(mode {mode}\).*not drawn"):
        load_scene(str(tmp_path / "lines.gltf"))


@pytest.mark.parametrize("extension", ["KHR_draco_mesh_compression", "EXT_meshopt_compression",
                                       "KHR_texture_basisu", "KHR_something_new"])
def test_a_required_extension_not_implemented_is_refused_naming_it(tmp_path, capfdbinary,
                                                                   extension):
    g = Gltf()
    g.node(mesh=g.mesh(g.quad()))
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = [extension]
    g.glb(tmp_path / "needs.glb")
    code, _, err = run(capfdbinary, tmp_path / "needs.glb", "-o", tmp_path / "x.png")
    assert code == 1 and err.count("\n") == 1 and extension in err, err
    assert not (tmp_path / "x.png").exists()


def test_supported_required_extensions_load(tmp_path):
    g = Gltf()
    g.node(mesh=g.mesh(g.quad(material=g.material(**unlit()))))
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = [
        "KHR_materials_unlit", "KHR_texture_transform", "KHR_mesh_quantization"]
    g.glb(tmp_path / "ok.glb")
    assert load(tmp_path / "ok.glb").materials[0].unlit


def test_morph_targets_are_drawn_at_their_default_weights(tmp_path):
    g = Gltf()
    prim = g.quad()
    prim["targets"] = [{"POSITION": g.accessor(np.array([[0, 0, 0], [0, 0, 0], [1, 1, 0],
                                                         [0, 0, 0]], np.float32))}]
    g.doc["meshes"].append({"primitives": [prim], "weights": [0.5]})
    g.node(mesh=0)
    g.gltf(tmp_path / "morph.gltf")
    np.testing.assert_allclose(load(tmp_path / "morph.gltf").bounds()[1], [1.5, 1.5, 0])


# ---- the scene's arrays, measured as they are written ---------------------------------------

def every_placement(path) -> None:
    """A file of the ways a primitive is placed: moved, mirrored, flattened, placed twice,
    with and without normals, as a strip and a fan, with 8-, 16- and 32-bit indices,
    degenerate triangles, zero and minus zero at the box's lowest z, and a mesh large enough
    to be placed by every thread, its points across several of the box's chunks."""
    g = Gltf()

    def grid(n, dtype):
        xs, ys = np.meshgrid(np.linspace(-1, 1, n), np.linspace(0, 2, n))
        p = np.stack([xs.ravel(), ys.ravel(), np.zeros(n * n)], 1).astype(np.float32)
        p[::3, 2] = -0.0
        q = np.arange(n * n).reshape(n, n)
        a, b, c, d = q[:-1, :-1].ravel(), q[:-1, 1:].ravel(), q[1:, 1:].ravel(), \
            q[1:, :-1].ravel()
        tri = np.stack([a, b, c, a, c, d], 1)
        tri[::50, 1] = tri[::50, 0]  # a corner repeated: degenerate
        return p, tri.astype(dtype).ravel()

    prims = []
    for k, (n, dtype) in enumerate([(9, np.uint8), (40, np.uint16), (260, np.uint32)]):
        p, index = grid(n, dtype)
        attrs = {"POSITION": g.accessor(p)}
        if k != 1:
            attrs["NORMAL"] = g.accessor(np.tile(np.float32([[0, 0, 1]]), (len(p), 1)))
        prims.append({"attributes": attrs, "indices": g.accessor(index),
                      "material": g.material(name=f"m{k}")})
    p, _ = grid(4, np.uint16)
    strip = g.accessor(np.array([0, 1, 4, 5, 8, 9, 9, 10, 13, 14], np.uint16))
    fan = g.accessor(np.array([5, 6, 10, 9, 8], np.uint16))
    position = g.accessor(p)
    small, large = g.mesh(*prims[:2]), g.mesh(prims[2])
    ribbons = g.mesh({"attributes": {"POSITION": position}, "indices": strip, "mode": 5},
                     {"attributes": {"POSITION": position}, "indices": fan, "mode": 6})
    g.node(mesh=large, scale=[-1, 1, 1], name="mirrored")
    g.node(mesh=small, translation=[3, 0, 0], name="small")
    g.node(mesh=ribbons, rotation=[0, 0, 0.7071068, 0.7071068])
    g.node(mesh=large, matrix=[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1], name="flat")
    # last, unmoved: the box's last chunk holds both zeros, and keeps the first it met
    g.node(mesh=small, name="small")
    g.glb(path)


def test_what_the_reader_measures_as_it_writes_is_what_make_scene_measures(tmp_path, models,
                                                                           monkeypatch):
    """The box, the corners' range, the degenerate faces and the materials the reader hands
    make_scene (``Measured``) are the numbers of make_scene's own passes over the arrays, to
    the bit (a bound of zero keeps its sign), and make the same scene."""
    every_placement(tmp_path / "placements.glb")
    make_scene = gltf.make_scene
    measured_scenes = []

    def measuring(name, positions, poly_start, poly_vert, face_material, materials, *,
                  measured, **extra):
        lo, hi, first_bad = geometry.point_box(positions)
        assert [a.tobytes() for a in measured.point_box[:2]] == [lo.tobytes(), hi.tobytes()]
        assert measured.point_box[2] == first_bad
        low, high, smallest, bad = geometry.check_faces(positions, poly_start, poly_vert, lo,
                                                        hi)
        assert measured.faces[:3] == (low, high, smallest)
        assert np.array_equal(measured.faces[3], bad)
        assert measured.materials == (face_material.min(), face_material.max())
        scene = make_scene(name, positions, poly_start, poly_vert, face_material, materials,
                           measured=measured, **extra)
        again = make_scene(name, positions, poly_start, poly_vert, face_material, materials,
                           **extra)
        for key in ("positions", "poly_start", "poly_vert", "face_material", "part_start",
                    "vertex_normals"):
            assert np.array_equal(getattr(scene, key), getattr(again, key)), key
        measured_scenes.append((name, lo, bad.sum()))
        return scene

    monkeypatch.setattr(gltf, "make_scene", measuring)
    for path in (tmp_path / "placements.glb",
                 models / "khronos-negative-scale-test" / "NegativeScaleTest.glb",
                 models / "khronos-metal-rough-spheres-no-textures"
                 / "MetalRoughSpheresNoTextures.glb"):
        load(path)
    (_, lo, dropped), *_ = measured_scenes
    assert len(measured_scenes) == 3 and lo[2] == 0.0 and dropped > 0


# ---- base colour, sets, samplers ---------------------------------------------------------

def test_base_colour_is_factor_times_texture_times_color_0(tmp_path):
    """In linear light: the texture decoded from sRGB, COLOR_0 (here normalised 16-bit RGBA)
    and the factor multiplied, the product encoded for the picture."""
    g = Gltf()
    texel = (188, 255, 128, 255)  # sRGB
    tex = g.texture(g.image(texel_image(texel)))
    colour = np.tile(np.array([[65535, 32768, 65535, 65535]], np.uint16), (4, 1))
    mat = g.material(**unlit(baseColorFactor=[0.5, 1.0, 0.8, 1.0],
                             baseColorTexture={"index": tex}))
    g.node(mesh=g.mesh(g.quad(material=mat, COLOR_0=g.accessor(colour, normalized=True))))
    g.glb(tmp_path / "base.glb")
    expected = level(np.array([0.5, 1.0, 0.8]) * decode(np.array(texel[:3]) / 255)
                     * [1.0, 32768 / 65535, 1.0])
    for shading in ("flat", "gouraud", "phong"):
        got = centre(picture(tmp_path / "base.glb", shading=shading))
        assert np.abs(got - expected).max() <= 1, (shading, got, expected)


def test_color_0_as_float_rgb_multiplies_an_untextured_factor(tmp_path):
    g = Gltf()
    colour = np.tile(np.array([[0.25, 1.0, 0.5]], np.float32), (4, 1))
    mat = g.material(**unlit(baseColorFactor=[1.0, 0.5, 1.0, 1.0]))
    g.node(mesh=g.mesh(g.quad(material=mat, uv=False, COLOR_0=g.accessor(colour))))
    g.gltf(tmp_path / "vc.gltf")
    s = load(tmp_path / "vc.gltf")
    np.testing.assert_allclose(s.vertex_colors[0], [0.25, 1.0, 0.5, 1.0])
    for shading in ("flat", "gouraud", "phong"):
        got = centre(picture(tmp_path / "vc.gltf", shading=shading))
        assert np.abs(got - level([0.25, 0.5, 0.5])).max() <= 1, shading


def two_colour_texture() -> np.ndarray:
    """Left half red, right half blue (a texture's s from 0 to 1, left to right)."""
    img = np.zeros((8, 8, 4), np.uint8)
    img[..., 3] = 255
    img[:, :4, 0] = 255
    img[:, 4:, 2] = 255
    return img


@pytest.mark.parametrize("how", ["texCoord", "KHR_texture_transform"])
def test_a_texture_reads_the_coordinate_set_it_names(tmp_path, how):
    """TEXCOORD_0 puts the quad on the texture's red half, TEXCOORD_1 on its blue half; the
    texture names set 1 by its texCoord, or set 0 overridden by KHR_texture_transform's."""
    g = Gltf()
    tex = g.texture(g.image(two_colour_texture()))
    ref = {"index": tex, "texCoord": 1} if how == "texCoord" else \
        {"index": tex, "texCoord": 0, "extensions": {"KHR_texture_transform": {"texCoord": 1}}}
    mat = g.material(**unlit(baseColorTexture=ref))
    uv1 = np.array([[0.8, 1], [0.9, 1], [0.9, 0], [0.8, 0]], np.float32)
    prim = g.quad(material=mat, TEXCOORD_1=g.accessor(uv1))  # set 0: the whole image
    g.node(mesh=g.mesh(prim))
    g.gltf(tmp_path / "sets.gltf")
    s = load(tmp_path / "sets.gltf")
    assert s.uv.shape == (s.n_vertices, 4) and s.materials[0].texture.uv_set == 1
    c = seen(tmp_path / "sets.gltf", size=(32, 32))
    assert len(c) > 500 and (c[:, 2] > 200).mean() > 0.9 and (c[:, 0] > 200).mean() < 0.05


def test_mirrored_repeat_mirrors_every_other_repeat():
    img = np.zeros((1, 4, 4), np.uint8)
    img[0, :, 0] = [0, 80, 160, 240]
    img[..., 3] = 255
    s = np.array([0.125, 0.875, 1.125, 1.875, 2.125, -0.125])
    st = np.column_stack([s, np.full(len(s), 0.5)])
    mirrored = sample_points(Atlas([Texture(image=img, mirror_s=True)]), 0, st)[:, 0] * 255
    repeated = sample_points(Atlas([Texture(image=img)]), 0, st)[:, 0] * 255
    np.testing.assert_allclose(mirrored, [0, 240, 240, 0, 0, 0], atol=1e-3)
    np.testing.assert_allclose(repeated, [0, 240, 0, 240, 0, 240], atol=1e-3)
    # along t, which runs up the image (its bottom row at t = 0)
    column = np.ascontiguousarray(img.transpose(1, 0, 2)[::-1])
    ts = np.column_stack([np.full(len(s), 0.5), s])
    mirrored = sample_points(Atlas([Texture(image=column, mirror_t=True)]), 0, ts)[:, 0]
    np.testing.assert_allclose(mirrored * 255, [0, 240, 240, 0, 0, 0], atol=1e-3)


def test_nearest_magnification_keeps_texels_unblended():
    img = np.zeros((1, 2, 4), np.uint8)
    img[0, 1, 0] = 255
    img[..., 3] = 255
    st = np.array([[0.45, 0.5], [0.55, 0.5]])
    nearest = sample_points(Atlas([Texture(image=img, mag_filter="nearest")]), 0, st)
    linear = sample_points(Atlas([Texture(image=img)]), 0, st)
    np.testing.assert_array_equal(nearest[:, 0], [0.0, 1.0])
    assert 0.0 < linear[0, 0] < 1.0 and 0.0 < linear[1, 0] < 1.0


@pytest.mark.parametrize("min_filter, grey", [(9987, True), (9729, False), (9728, False)])
def test_minification_filters_mipmap_or_not(tmp_path, min_filter, grey):
    """A 256 x 256 checkerboard of single texels drawn 32 pixels wide: mipmaps average it to
    an even grey (LINEAR_MIPMAP_LINEAR); without them (LINEAR, NEAREST) the samples alias,
    each the texels nearest to it (NEAREST: black or white)."""
    g = Gltf()
    check = (np.indices((256, 256)).sum(axis=0) % 2 * 255).astype(np.uint8)
    img = np.dstack([check, check, check, np.full_like(check, 255)])
    tex = g.texture(g.image(img), {"minFilter": min_filter, "magFilter": 9728})
    g.node(mesh=g.mesh(g.quad(material=g.material(**unlit(baseColorTexture={"index": tex})))))
    g.glb(tmp_path / "check.glb")
    v = seen(tmp_path / "check.glb", size=(40, 40))[:, 0]
    assert (v.std() < 10) if grey else (v.std() > 20), v.std()
    if min_filter == 9728:
        assert ((v == 0) | (v == 255)).all()


# ---- doubleSided, alpha modes, emissive, unlit, linear light -----------------------------

@pytest.mark.parametrize("double", [False, True])
def test_double_sided_false_culls_the_back_of_an_open_plane(tmp_path, double):
    g = Gltf()
    mat = g.material(doubleSided=double, **unlit(baseColorFactor=[1, 0, 0, 1]))
    g.node(mesh=g.mesh(g.quad(material=mat, flip=True)))  # facing away from the viewer
    g.glb(tmp_path / "plane.glb")
    if double:
        assert len(seen(tmp_path / "plane.glb")) > 1000
    else:
        # nothing drawn, and the render says why
        with pytest.warns(RenderWarning, match="back of a single-sided material"):
            assert len(seen(tmp_path / "plane.glb")) == 0
        # --no-cull draws it anyway
        assert len(seen(tmp_path / "plane.glb", cull=False)) > 1000


def ramp_texture() -> np.ndarray:
    """Opaque green, its alpha a ramp from 0 at the top row to 1 at the bottom one."""
    img = np.zeros((64, 4, 4), np.uint8)
    img[..., 1] = 255
    img[..., 3] = np.round(np.linspace(0, 255, 64))[:, None]
    return img


def alpha_file(tmp_path, mode, cutoff=None, behind=True) -> str:
    g = Gltf()
    tex = g.texture(g.image(ramp_texture()), {"minFilter": 9729})
    m = {"alphaMode": mode, **unlit(baseColorTexture={"index": tex})}
    if cutoff is not None:
        m["alphaCutoff"] = cutoff
    front = g.material(**m)
    prims = [g.quad(material=front, z=0.5)]
    if behind:
        prims.append(g.quad(material=g.material(**unlit(baseColorFactor=[1, 0, 0, 1])),
                            uv=False))
    g.node(mesh=g.mesh(*prims))
    path = tmp_path / f"alpha-{mode}-{cutoff}.glb"
    g.glb(path)
    return path


@pytest.mark.parametrize("hsr", ["zbuffer", "bsp", "depthsort"])
@pytest.mark.parametrize("cutoff", [None, 0.25, 0.75])
def test_mask_keeps_each_sample_whose_alpha_reaches_the_cutoff(tmp_path, hsr, cutoff):
    """MASK, per sample and in the depth test: above the cut line (alpha < cutoff) the red
    quad behind shows, below it the green one in front, nothing blended."""
    rgba = picture(alpha_file(tmp_path, "MASK", cutoff), hsr=hsr, size=(64, 64))
    column = rgba[:, 32, :3].astype(int)
    red = (column[:, 0] > 200) & (column[:, 1] < 30)
    green = (column[:, 1] > 200) & (column[:, 0] < 30)
    assert (red | green).sum() >= 55  # every sample is one or the other
    rows = np.flatnonzero(red | green)
    cut = np.flatnonzero(green)[0]
    assert red[rows[0]:cut].all() and green[cut:rows[-1] + 1].all()
    expected = rows[0] + (cutoff if cutoff is not None else 0.5) * (rows[-1] + 1 - rows[0])
    assert abs(cut - expected) <= 1.5, (cut, expected)


def test_opaque_ignores_alpha_and_blend_blends(tmp_path):
    opaque = picture(alpha_file(tmp_path, "OPAQUE"), background="black")[:, 32, :3]
    blend = picture(alpha_file(tmp_path, "BLEND"), background="black")[:, 32, :3]
    opaque, blend = opaque.astype(int), blend.astype(int)
    shown = opaque.sum(axis=1) > 0
    assert shown.sum() > 50 and ((opaque[shown, 1] > 200) & (opaque[shown, 0] < 30)).all()
    # blended: red at the top (alpha 0), green at the bottom, a mix between
    rows = np.flatnonzero(blend.sum(axis=1) > 0)
    top, bottom, mid = blend[rows[0]], blend[rows[-1]], blend[(rows[0] + rows[-1]) // 2]
    assert top[0] > top[1] + 80 and bottom[1] > bottom[0] + 80
    assert mid[0] > 60 and mid[1] > 60


def test_emissive_is_the_factor_times_the_emissive_texture(tmp_path):
    """A black surface that emits: what shows is emissiveFactor x emissiveTexture, in
    linear light, the texture on TEXCOORD_1."""
    g = Gltf()
    tex = g.texture(g.image(texel_image((255, 188, 64, 255))))
    mat = g.material(emissiveFactor=[1.0, 0.5, 1.0],
                     emissiveTexture={"index": tex, "texCoord": 1},
                     pbrMetallicRoughness={"baseColorFactor": [0, 0, 0, 1]})
    prim = g.quad(material=mat, TEXCOORD_1=g.accessor(np.full((4, 2), 0.5, np.float32)))
    g.node(mesh=g.mesh(prim))
    g.glb(tmp_path / "emit.glb")
    expected = level(np.array([1.0, 0.5, 1.0]) * decode(np.array([255, 188, 64]) / 255))
    for shading in ("flat", "gouraud", "phong"):
        assert np.abs(centre(picture(tmp_path / "emit.glb", shading=shading))
                      - expected).max() <= 1, shading


def test_unlit_ignores_every_light(tmp_path):
    g = Gltf()
    mat = g.material(**unlit(baseColorFactor=[0.2, 0.4, 0.6, 1.0]))
    g.node(mesh=g.mesh(g.quad(material=mat)))
    g.glb(tmp_path / "unlit.glb")
    for extra in ({}, {"lights": ("point location=0,0,3 color=red",)}, {"headlight": False}):
        got = centre(picture(tmp_path / "unlit.glb", **extra))
        assert np.abs(got - level([0.2, 0.4, 0.6])).max() <= 1, extra


def test_gltf_colours_are_linear_and_obj_colours_the_displays(tmp_path):
    """With no light at all, colours show as given (§10.7.3): glTF's factor 0.2176 (linear)
    is level 128 once encoded, an OBJ's Kd 0.2176 is level 55 (as it is)."""
    g = Gltf()
    g.node(mesh=g.mesh(g.quad(material=g.material(
        pbrMetallicRoughness={"baseColorFactor": [0.2176, 0.2176, 0.2176, 1],
                              "metallicFactor": 0}))))
    g.glb(tmp_path / "grey.glb")
    (tmp_path / "grey.mtl").write_text("newmtl g\nKd 0.2176 0.2176 0.2176\n")
    (tmp_path / "grey.obj").write_text("mtllib grey.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                       "usemtl g\nf 1 2 3 4\n")
    assert (centre(picture(tmp_path / "grey.glb", headlight=False)) == 128).all()
    assert (centre(picture(tmp_path / "grey.obj", headlight=False)) == 55).all()
    assert level([0.2176])[0] == 128


# ---- what is approximated, and the other outputs -----------------------------------------

def approximated_file(tmp_path):
    g = Gltf()
    tex = g.texture(g.image(texel_image((128, 128, 255, 255))))
    mat = g.material(name="shiny", normalTexture={"index": tex},
                     extensions={"KHR_materials_clearcoat": {"clearcoatFactor": 1}},
                     pbrMetallicRoughness={"baseColorFactor": [1, 0, 0, 1]})
    g.node(mesh=g.mesh(g.quad(material=mat)))
    g.doc["extensionsUsed"] = ["KHR_materials_clearcoat"]
    g.glb(tmp_path / "shiny.glb")
    return tmp_path / "shiny.glb"


def test_what_is_left_out_is_said_once_and_listed_per_material(tmp_path, capfdbinary):
    path = approximated_file(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scene(str(path))
    said = [str(w.message) for w in caught if issubclass(w.category, SceneWarning)]
    assert len(said) == 1 and "normalTexture" in said[0] \
        and "KHR_materials_clearcoat" in said[0]
    code, _, err = run(capfdbinary, path, "-o", tmp_path / "x.png")
    assert code == 0 and err.count("normalTexture") == 1
    code, out, _ = run(capfdbinary, "info", path)
    block = out[out.index("  shiny:"):]
    assert re.search(r"beyond VRML's model: normalTexture \(left out\)", block)
    assert re.search(r"beyond VRML's model: KHR_materials_clearcoat \(left out\)", block)


def test_an_unlit_svg_fills_with_the_encoded_factors(own_models):
    from vrender.renderer.export.vector import ApproximationWarning

    scene = load(own_models / "khronos-unlit-test" / "UnlitTest.glb")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ApproximationWarning)  # nothing approximated here
        data, _ = vrender.renderer.pipeline.export(scene, RenderOptions(
            **{**FRONT, "size": (200, 100)}, format="svg", hsr="bsp", shading="flat"))
    fills = set(re.findall(rb'fill="(#[0-9a-f]{6})"', data)) - {b"#ffffff"}  # background
    # the factors 0.2176 encoded: 128 (#80), "#FF7F00 in sRGB" within a level
    assert fills == {b"#ff8000", b"#0080ff"}, fills


def test_vector_outputs_say_what_one_fill_cannot_hold(own_models):
    from vrender.renderer.export.vector import ApproximationWarning

    scene = load(own_models / "khronos-alpha-blend-mode-test" / "AlphaBlendModeTest.glb")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data, _ = vrender.renderer.pipeline.export(scene, RenderOptions(
            **{**FRONT, "size": (200, 60)}, format="svg", hsr="bsp", vector="painter"))
    said = " ".join(str(w.message) for w in caught if w.category is ApproximationWarning)
    assert "MASK" in said and "mean colour" in said
    # the marble's fill is the mean of its texture, not the white factor
    fills = re.findall(rb'fill="#([0-9a-f]{6})"', data)
    assert len(set(fills)) > 5


def test_vrml_writes_the_nearest_materials_and_says_so(own_models, tmp_path):
    from vrender.renderer.export.vector import ApproximationWarning
    from vrender.renderer.export.output import file_bytes

    scene = load(own_models / "khronos-unlit-test" / "UnlitTest.glb")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        data, _ = vrender.renderer.pipeline.export(scene, RenderOptions(format="vrml"))
    text = file_bytes(data).decode()
    said = [str(w.message) for w in caught if w.category is ApproximationWarning]
    assert len(said) == 1 and "unlit materials as emissive colours" in said[0]
    assert "emissiveColor 1 0.5038672 0" in text and "diffuseColor 0 0 0" in text
    # UnlitTest's materials are single-sided (doubleSided false): solid in VRML
    assert "solid TRUE" in text and "solid FALSE" not in text


def test_vrml_bakes_the_base_colour_factor_into_the_texture(tmp_path):
    from vrender.renderer.export.output import file_bytes

    g = Gltf()
    tex = g.texture(g.image(texel_image((255, 255, 255, 255))))
    mat = g.material(doubleSided=True, pbrMetallicRoughness={
        "baseColorFactor": [0.2176, 1, 1, 1], "baseColorTexture": {"index": tex},
        "metallicFactor": 0})
    g.node(mesh=g.mesh(g.quad(material=mat)))
    g.glb(tmp_path / "tinted.glb")
    data, _ = vrender.renderer.pipeline.export(load(tmp_path / "tinted.glb"),
                                               RenderOptions(format="vrml"))
    text = file_bytes(data).decode()
    # the white texture times the factor, encoded: 0.2176 -> 128
    assert "PixelTexture" in text and "0x80FFFFFF" in text
    assert "diffuseColor 0.5038265 1 1" in text and "solid FALSE" in text


def test_every_texture_coordinate_set_survives_the_scene_operations(own_models):
    from vrender.renderer.model import operations

    scene = load(own_models / "khronos-multi-uv-test" / "MultiUVTest.glb")
    assert scene.n_uv_sets == 2
    cut = operations.section(scene, (1.0, 0.0, 0.0, 0.0))
    assert cut.uv.shape == (cut.n_vertices, 4) and cut.linear
    apart = operations.explode(scene, (1.5, 1.5, 1.5), "polygons")
    assert apart.uv.shape == (apart.n_vertices, 4)
