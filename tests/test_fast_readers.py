"""Our binary PLY and STL readers (renderer/load/ply.py, stl.py) against trimesh's reading of
the same files, colours per face as one array through the pipeline, and closedness decided
on first use.

Files are written by trimesh's exporters (a writer we did not write) or byte by byte here for
the layouts trimesh does not write (big-endian, doubles, extra properties).
"""
from __future__ import annotations

import struct
import warnings

import numpy as np
import pytest
import trimesh

from vrender.renderer.shading import face_colours, shade
from vrender.renderer.load import load_scene
from vrender.renderer.load.mesh import load_mesh
from vrender.renderer.options import RenderOptions, Shading
from vrender.renderer.pipeline import render
from vrender.renderer.model.scene import Scene
from vrender.renderer.info import scene_info

FIELDS = ("positions", "poly_start", "poly_vert", "face_material", "vertex_colors",
          "vertex_normals", "uv", "part_start")


def knot(n=400):
    """A closed tube (a torus) of about 2 n triangles with float32 vertices."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n // 10, endpoint=False),
                       np.linspace(0, 2 * np.pi, 10, endpoint=False), indexing="ij")
    x = (2 + np.cos(v)) * np.cos(u)
    y = (2 + np.cos(v)) * np.sin(u)
    z = np.sin(v)
    verts = np.column_stack([x.ravel(), y.ravel(), z.ravel()]).astype(np.float32)
    nu, nv = u.shape
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * nv + j).ravel()
    b = (((i + 1) % nu) * nv + j).ravel()
    c = (((i + 1) % nu) * nv + (j + 1) % nv).ravel()
    d = (i * nv + (j + 1) % nv).ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return verts, faces.astype(np.int32)


def exported(tmp_path, mesh, name):
    path = tmp_path / name
    data = mesh.export(file_type=name.rsplit(".", 1)[1])
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def same_scene(ours: Scene, theirs: Scene):
    for name in FIELDS:
        a, b = getattr(ours, name), getattr(theirs, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_array_equal(a, b, err_msg=name)
    assert ours.materials == theirs.materials
    assert ours.part_names == theirs.part_names
    assert ours.sources == theirs.sources
    assert ours.closed == theirs.closed


def quietly(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kw)


# ---- the readers give what trimesh's reading gives ---------------------------------------

def test_binary_ply_reads_as_trimesh_reads_it(tmp_path):
    v, f = knot()
    path = exported(tmp_path, trimesh.Trimesh(v, f, process=False), "knot.ply")
    same_scene(load_mesh(path), quietly(load_mesh, path, own_readers=False))


def test_binary_ply_with_colours_per_vertex_reads_as_trimesh_reads_it(tmp_path):
    v, f = knot()
    m = trimesh.Trimesh(v, f, process=False)
    rgba = np.random.default_rng(1).integers(0, 256, (len(v), 4)).astype(np.uint8)
    m.visual.vertex_colors = rgba
    path = exported(tmp_path, m, "coloured.ply")
    ours = load_mesh(path)
    same_scene(ours, quietly(load_mesh, path, own_readers=False))
    np.testing.assert_array_equal(ours.vertex_colors, rgba / np.float32(255.0))


def test_binary_ply_with_normals_reads_as_trimesh_reads_it(tmp_path):
    v, f = knot()
    m = trimesh.Trimesh(v, f, process=False)
    path = tmp_path / "normals.ply"
    path.write_bytes(trimesh.exchange.ply.export_ply(m, vertex_normal=True))
    ours = load_mesh(path)
    assert ours.vertex_normals is not None
    same_scene(ours, quietly(load_mesh, path, own_readers=False))


def test_binary_ply_colours_per_face_are_one_array_not_a_material_each(tmp_path):
    v, f = knot()
    m = trimesh.Trimesh(v, f, process=False)
    rgba = np.random.default_rng(2).integers(0, 256, (len(f), 4)).astype(np.uint8)
    rgba[:, 3] = 255
    m.visual.face_colors = rgba
    path = exported(tmp_path, m, "faces.ply")
    for own in (True, False):
        scene = quietly(load_mesh, path, own_readers=own)
        assert len(scene.materials) == 1
        np.testing.assert_array_equal(scene.face_colors, rgba / np.float32(255.0))


def big_endian_ply(tmp_path, v, f, extra_vertex_property=True):
    """A big-endian PLY with double coordinates, an extra vertex property and int indices
    after a uchar count, written byte by byte."""
    head = ["ply", "format binary_big_endian 1.0", "comment written by the test",
            f"element vertex {len(v)}", "property double x", "property double y",
            "property double z"]
    if extra_vertex_property:
        head.append("property float quality")
    head += [f"element face {len(f)}", "property list uchar uint vertex_indices",
             "end_header"]
    body = bytearray()
    for p in v:
        body += struct.pack(">ddd", *map(float, p))
        if extra_vertex_property:
            body += struct.pack(">f", 0.5)
    for tri in f:
        body += struct.pack(">BIII", 3, *map(int, tri))
    path = tmp_path / "big.ply"
    path.write_bytes(("\n".join(head) + "\n").encode() + bytes(body))
    return path


def test_big_endian_double_ply_with_an_extra_property(tmp_path):
    v, f = knot(100)
    path = big_endian_ply(tmp_path, v, f)
    ours = load_mesh(path)
    np.testing.assert_array_equal(ours.positions, v.astype(np.float64))
    np.testing.assert_array_equal(ours.poly_vert, f.reshape(-1))
    same_scene(ours, quietly(load_mesh, path, own_readers=False))


def little_endian_ply(tmp_path, v, f, index="uint", name="little.ply"):
    """A little-endian PLY whose face records hold a float before the corner list and a
    colour after it (the list is not where trimesh's writer puts it), written byte by byte."""
    head = ["ply", "format binary_little_endian 1.0", f"element vertex {len(v)}",
            "property float x", "property float y", "property float z",
            f"element face {len(f)}", "property float quality",
            f"property list uchar {index} vertex_indices", "property uchar red",
            "property uchar green", "property uchar blue", "end_header"]
    code = "I" if index == "uint" else "i"
    body = bytearray(np.asarray(v, "<f4").tobytes())
    for k, tri in enumerate(f):
        body += struct.pack(f"<fB{code}{code}{code}BBB", 0.25, 3, *map(int, tri),
                            k % 256, 7, 200)
    path = tmp_path / name
    path.write_bytes(("\n".join(head) + "\n").encode() + bytes(body))
    return path


@pytest.mark.parametrize("index", ["uint", "int"])
def test_face_records_with_fields_around_the_corners_read_as_trimesh_reads_them(
        tmp_path, index):
    v, f = knot(100)
    path = little_endian_ply(tmp_path, v, f, index)
    ours = load_mesh(path)
    np.testing.assert_array_equal(ours.poly_vert, f.reshape(-1))
    np.testing.assert_array_equal(ours.face_colors[:, 0] * 255, np.arange(len(f)) % 256)
    same_scene(ours, quietly(load_mesh, path, own_readers=False))


@pytest.mark.parametrize("index, vertex", [("uint", 3_000_000_000), ("int", -2)])
def test_a_corner_beyond_the_vertices_is_named_as_the_file_gives_it(tmp_path, index, vertex):
    from vrender.renderer.errors import SceneError

    v, f = knot(100)
    f = f.astype(np.int64)
    f[7, 1] = vertex
    path = little_endian_ply(tmp_path, v, f, index)
    with pytest.raises(SceneError, match=f"face 7 .* refers to vertex {vertex},"):
        load_mesh(path)


def test_ply_quads_and_ascii_ply_are_left_to_trimesh(tmp_path):
    quad = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")
    path = tmp_path / "quad.ply"
    path.write_text(quad)
    from vrender.renderer.load import ply

    assert ply.read(path) is None
    assert load_scene(str(path)).n_faces >= 1
    head = (b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
            b"property float y\nproperty float z\nelement face 1\n"
            b"property list uchar int vertex_indices\nend_header\n")
    body = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], "<f4").tobytes() + \
        struct.pack("<Biiii", 4, 0, 1, 2, 3)
    path = tmp_path / "bquad.ply"
    path.write_bytes(head + body)
    assert ply.read(path) is None


def test_binary_stl_reads_as_trimesh_reads_it(tmp_path):
    v, f = knot()
    path = exported(tmp_path, trimesh.Trimesh(v, f, process=False), "knot.stl")
    ours = load_mesh(path)
    assert ours.n_vertices == 3 * len(f)
    same_scene(ours, quietly(load_mesh, path, own_readers=False))
    assert ours.closed  # the corners are matched by position


def test_a_truncated_binary_ply_is_still_refused_in_one_line(tmp_path):
    v, f = knot(100)
    path = exported(tmp_path, trimesh.Trimesh(v, f, process=False), "cut.ply")
    path.write_bytes(path.read_bytes()[:-7])
    from vrender.renderer.errors import SceneError

    with pytest.raises(SceneError, match="truncated or malformed PLY"):
        load_scene(str(path))


# ---- closedness on first use ---------------------------------------------------------------

def test_closedness_is_decided_on_first_use_not_when_loading(tmp_path):
    v, f = knot()
    path = exported(tmp_path, trimesh.Trimesh(v, f, process=False), "knot.ply")
    scene = load_scene(str(path))
    assert scene.closed_if_known is None
    assert scene.replace(name="other").closed_if_known is None
    assert scene.closed is True
    assert scene.closed_if_known is True
    assert scene.replace(name="other").closed_if_known is True


def test_an_open_mesh_is_found_open_on_first_use(tmp_path):
    v, f = knot()
    path = exported(tmp_path, trimesh.Trimesh(v, f[:-1], process=False), "open.ply")
    assert load_scene(str(path)).closed is False


# ---- colours per face through the pipeline -------------------------------------------------

def coloured_box_scenes(alpha=255):
    """The same six-sided box twice: a colour per face as an array, and as materials."""
    from scenes_for_tests import cube_scene

    box = cube_scene()
    rng = np.random.default_rng(3)
    rgba = np.column_stack([rng.integers(0, 256, (box.n_faces, 3)),
                            np.full(box.n_faces, 255)]).astype(np.float32) / 255.0
    rgba[::2, 3] = np.float32(alpha / 255.0)  # every other face, when alpha < 255
    arrays = box.replace(face_colors=rgba)
    return arrays, face_colours.as_materials(arrays)


def test_as_materials_has_one_material_per_colour_and_no_face_colours():
    arrays, materials = coloured_box_scenes()
    assert materials.face_colors is None
    assert len(materials.materials) == len(np.unique(arrays.face_colors, axis=0))
    np.testing.assert_allclose(shade.face_base_colours(materials),
                               shade.face_base_colours(arrays), atol=1e-6)


@pytest.mark.parametrize("hsr", ["zbuffer", "bsp", "depthsort"])
def test_colours_per_face_draw_as_materials_of_those_colours_do(hsr):
    arrays, materials = coloured_box_scenes()
    opts = RenderOptions(view="isometric", size=(96, 72), hsr=hsr)
    a, b = render(arrays, opts), render(materials, opts)
    np.testing.assert_array_equal(a.rgba, b.rgba)
    assert len(np.unique(a.rgba.reshape(-1, 4), axis=0)) > 3


def test_smooth_shading_and_translucent_colours_per_face_go_by_materials():
    arrays, materials = coloured_box_scenes()
    opts = RenderOptions(view="isometric", size=(96, 72), shading=Shading.GOURAUD)
    assert face_colours.readable(arrays, opts) is face_colours.as_materials(arrays)
    np.testing.assert_array_equal(render(arrays, opts).rgba, render(materials, opts).rgba)
    clear, clear_materials = coloured_box_scenes(alpha=128)
    opts = RenderOptions(view="isometric", size=(96, 72))
    assert face_colours.readable(clear, opts) is not clear
    np.testing.assert_array_equal(render(clear, opts).rgba, render(clear_materials, opts).rgba)


def test_a_section_keeps_each_faces_colour():
    from scenes_for_tests import scene_from, uv_sphere

    sphere = scene_from(*uv_sphere(8, 16))
    rgba = np.random.default_rng(4).uniform(0.2, 1.0, (sphere.n_faces, 4)).astype(np.float32)
    rgba[:, 3] = 1.0
    arrays = sphere.replace(face_colors=rgba)
    materials = face_colours.as_materials(arrays)
    opts = RenderOptions(view="isometric", size=(96, 72), section=(1.0, 0.0, 0.0, -0.2))
    a, b = render(arrays, opts), render(materials, opts)
    np.testing.assert_array_equal(a.rgba, b.rgba)
    assert (a.face_id >= 0).any()


def test_info_says_a_scene_has_colours_per_face():
    arrays, _ = coloured_box_scenes()
    assert scene_info(arrays)["face_colors"] is True
