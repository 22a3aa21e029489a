"""Loading scenes from files: OBJ (our parser), glTF / glb / PLY / STL / OFF (trimesh).

The third-party models come from the ``models`` fixture (``../shared/models``, conftest.py).
"""
from __future__ import annotations

import json
import shutil
import struct
import warnings

import numpy as np
import pytest

from vrender.renderer.errors import SceneError
from vrender.renderer.load import load_scene
from vrender.renderer.model.scene import SceneWarning


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def face_points(scene, f):
    return scene.positions[scene.poly_vert[scene.poly_start[f]:scene.poly_start[f + 1]]]


def newell(p):
    q = np.roll(p, -1, axis=0)
    return np.array([np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
                     np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
                     np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1]))]) / 2


def triangle_normals(scene):
    """(F, 3) area vectors of a scene made of triangles, in its winding."""
    tri = scene.poly_vert.reshape(-1, 3)
    p = scene.positions
    return np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]) / 2


QUAD = """v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3 4
"""


# ------------------------------------------------------------------ OBJ polygons

def test_obj_planar_convex_quad_stays_one_quad(tmp_path):
    s = load_scene(str(write(tmp_path, "q.obj", QUAD)))
    assert s.n_faces == 1 and list(s.face_sizes) == [4]


def test_obj_convex_ngon_stays_one_polygon(tmp_path):
    ring = [(np.cos(a), np.sin(a), 0.0) for a in np.linspace(0, 2 * np.pi, 7)[:-1]]
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in ring) + "f 1 2 3 4 5 6\n"
    s = load_scene(str(write(tmp_path, "hex.obj", text)))
    assert list(s.face_sizes) == [6]


def test_obj_concave_quad_is_triangulated_covering_its_area(tmp_path):
    # a dart: the reflex corner at vertex 4
    text = "v 0 0 0\nv 2 0 0\nv 1 2 0\nv 1 0.5 0\nf 1 4 2 3\n"
    s = load_scene(str(write(tmp_path, "dart.obj", text)))
    assert list(s.face_sizes) == [3, 3]
    normals = triangle_normals(s)
    assert np.all(normals[:, 2] > 0)
    assert normals[:, 2].sum() == pytest.approx(0.5 * 2 * 2 - 0.5 * 2 * 0.5)


def test_obj_non_planar_quad_is_triangulated(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0.3\nv 0 1 0\nf 1 2 3 4\n"
    s = load_scene(str(write(tmp_path, "twist.obj", text)))
    assert list(s.face_sizes) == [3, 3]
    assert np.all(triangle_normals(s)[:, 2] > 0)


def test_obj_negative_indices_count_back_from_the_last_vertex(tmp_path):
    text = QUAD.replace("f 1 2 3 4", "f -4 -3 -2 -1") + "v 5 5 5\n"
    s = load_scene(str(write(tmp_path, "neg.obj", text)))
    np.testing.assert_allclose(s.bounds(), [[0, 0, 0], [1, 1, 0]])


def test_obj_groups_become_parts_and_a_repeated_name_continues_its_part(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
            "g A\nf 1 2 3\ng B\nf 2 4 3\ng A\nf 1 2 4\n")
    s = load_scene(str(write(tmp_path, "groups.obj", text)))
    assert s.part_names == ("A", "B")
    assert list(np.diff(s.part_start)) == [2, 1]


def test_obj_objects_become_parts(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\no first\nf 1 2 3\no second\nf 1 3 2\n"
    s = load_scene(str(write(tmp_path, "objs.obj", text)))
    assert s.part_names == ("first", "second")


def test_obj_line_continuation_joins_lines(tmp_path):
    text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 \\\n 3 4\n"
    s = load_scene(str(write(tmp_path, "cont.obj", text)))
    assert list(s.face_sizes) == [4]


def test_obj_comments_and_blank_lines_are_ignored(tmp_path):
    text = "# a square\n\n   \n" + QUAD.replace("f", "# f 9 9 9\nf")
    assert load_scene(str(write(tmp_path, "c.obj", text))).n_faces == 1


def test_obj_vertex_colours_per_vertex(tmp_path):
    text = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n"
    s = load_scene(str(write(tmp_path, "rgb.obj", text)))
    assert s.vertex_colors.shape == (3, 4)
    np.testing.assert_allclose(sorted(map(tuple, s.vertex_colors)),
                               [(0, 0, 1, 1), (0, 1, 0, 1), (1, 0, 0, 1)])


def test_obj_corner_forms_give_uv_and_normals_per_vertex(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
            "f 1/1/1 2/2/1 3/3/1\nf 1//1 3//1 2//1\nf 1/1 2/2 3/3\n")
    s = load_scene(str(write(tmp_path, "forms.obj", text)))
    assert s.n_faces == 3
    assert s.uv is not None and s.vertex_normals is not None
    for f in range(3):
        idx = s.poly_vert[s.poly_start[f]:s.poly_start[f + 1]]
        if f in (0, 2):
            np.testing.assert_allclose(s.uv[idx], [[0, 0], [1, 0], [0, 1]])
    np.testing.assert_allclose(np.linalg.norm(s.vertex_normals, axis=1), 1.0)


def test_obj_vertex_with_two_texture_coordinates_is_split(tmp_path):
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 0.5 0.5\n"
            "f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n")
    s = load_scene(str(write(tmp_path, "seam.obj", text)))
    assert s.n_vertices == 5  # vertex 2 appears with vt 2 and vt 5


def test_obj_mtl_colours_and_vrml_fields(tmp_path):
    write(tmp_path, "m.mtl", "newmtl red\nKd 1 0 0\nKa 0.5 0 0\nKs 0.2 0.2 0.2\nNs 64\nd 0.75\n"
                             "newmtl green\nKd 0 1 0\nTr 0.1\n")
    text = ("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
            "usemtl red\nf 1 2 3\nusemtl green\nf 2 4 3\n")
    s = load_scene(str(write(tmp_path, "m.obj", text)))
    colours = [s.materials[m].diffuse for m in s.face_material]
    assert colours == [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    red, green = s.materials[s.face_material[0]], s.materials[s.face_material[1]]
    assert red.ambient_intensity == pytest.approx((0.5 / 3) / (1 / 3))
    assert red.specular == (0.2, 0.2, 0.2)
    assert red.shininess == pytest.approx(0.5)
    assert red.transparency == pytest.approx(0.25)
    assert green.transparency == pytest.approx(0.1)
    assert green.ambient_intensity == pytest.approx(0.2)  # no Ka: the VRML default


def test_obj_several_material_libraries(tmp_path):
    write(tmp_path, "a.mtl", "newmtl a\nKd 1 0 0\n")
    write(tmp_path, "b.mtl", "newmtl b\nKd 0 0 1\n")
    text = ("mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
            "usemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n")
    s = load_scene(str(write(tmp_path, "ab.obj", text)))
    assert [s.materials[m].diffuse for m in s.face_material] == [(1, 0, 0), (0, 0, 1)]


def test_obj_texture_loads_as_rgba_with_windows_path(tmp_path):
    from PIL import Image

    (tmp_path / "tex").mkdir()
    Image.new("RGB", (4, 2), (10, 20, 30)).save(tmp_path / "tex" / "t.png")
    write(tmp_path, "t.mtl", "newmtl t\nKd 1 1 1\nmap_Kd -s 1 1 1 .\\tex\\t.png\n")
    text = ("mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
            "usemtl t\nf 1/1 2/2 3/3\n")
    s = load_scene(str(write(tmp_path, "t.obj", text)))
    tex = s.materials[0].texture.image
    assert tex.shape == (2, 4, 4) and tex.dtype == np.uint8
    assert tuple(tex[0, 0]) == (10, 20, 30, 255)


def test_obj_missing_mtl_warns_and_renders_with_defaults(tmp_path):
    text = "mtllib gone.mtl\n" + QUAD.replace("f", "usemtl x\nf")
    with pytest.warns(SceneWarning, match="gone.mtl"):
        s = load_scene(str(write(tmp_path, "nomtl.obj", text)))
    assert s.n_faces == 1


def test_obj_missing_texture_warns_and_renders_without_it(tmp_path):
    write(tmp_path, "t.mtl", "newmtl t\nKd 1 0 0\nmap_Kd missing.png\n")
    text = "mtllib t.mtl\n" + QUAD.replace("f", "usemtl t\nf")
    with pytest.warns(SceneWarning, match="missing.png"):
        s = load_scene(str(write(tmp_path, "t.obj", text)))
    assert s.materials[0].texture is None and s.materials[0].diffuse == (1.0, 0.0, 0.0)


def test_spider_finds_its_backslash_texture_paths(models):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = load_scene(str(models / "assimp-spider" / "spider.obj"))
    assert not [w for w in caught if "texture" in str(w.message)]
    assert all(m.texture is not None for m in s.materials)
    assert len(s.materials) == 4  # Brusttex is defined but never used


def test_concave_66_gon_triangles_cover_its_area_facing_one_way(models):
    path = models / "assimp-concave-polygon" / "concave_polygon.obj"
    pts, face = [], None
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            pts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            face = [int(c.split("/")[0]) - 1 for c in line.split()[1:]]
    polygon = np.array(pts)[face]
    assert len(face) == 66
    s = load_scene(str(path))
    assert s.n_faces == 64 and np.all(s.face_sizes == 3)
    expected = newell(polygon)  # shoelace area vector of the polygon
    normals = triangle_normals(s)
    unit = expected / np.linalg.norm(expected)
    assert np.all(normals @ unit > 0)
    assert np.linalg.norm(normals, axis=1).sum() == pytest.approx(np.linalg.norm(expected))


def test_bunny_has_69451_triangles_same_as_in_the_file(models):
    import trimesh

    path = models / "stanford-bunny" / "stanford-bunny.obj"
    s = load_scene(str(path))
    assert s.n_triangles() == 69451 and s.n_faces == 69451
    ref = trimesh.load(str(path), process=False)
    np.testing.assert_array_equal(s.positions[s.poly_vert].reshape(-1, 3, 3),
                                  ref.vertices[ref.faces])


# ------------------------------------------------------------------ OBJ errors

@pytest.mark.parametrize("text, message", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
     "line 4: a face refers to vertex 4, but there are 3 vertices"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4: vertex index 0 is invalid"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 1 2\n", "line 4: a face refers to vertex -4"),
    ("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", "line 2: malformed number 'zero'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "line 4: malformed face corner 'x'"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4: a face needs at least 3 vertices"),
    ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2: a vertex needs x y z"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2/1 3/1\n", "line 5: a face refers to texture"),
    ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "non-finite"),
    ("v 0 0 0\n", "no faces"),
])
def test_obj_errors_name_the_file_and_line(tmp_path, text, message):
    p = write(tmp_path, "bad.obj", text)
    with pytest.raises(SceneError) as err:
        load_scene(str(p))
    assert str(p) in str(err.value) and message in str(err.value)
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------ glTF

def glb_json(path):
    data = path.read_bytes()
    length = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20:20 + length])


def world_matrices(doc):
    """Node index -> world matrix from the glTF JSON (column-major 'matrix' or TRS)."""
    def local(node):
        if "matrix" in node:
            return np.array(node["matrix"], float).reshape(4, 4).T
        m = np.eye(4)
        if "scale" in node:
            m = np.diag([*node["scale"], 1.0]) @ m
        if "rotation" in node:
            x, y, z, w = node["rotation"]
            r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                          [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                          [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            rm = np.eye(4)
            rm[:3, :3] = r
            m = rm @ m
        if "translation" in node:
            t = np.eye(4)
            t[:3, 3] = node["translation"]
            m = t @ m
        return m

    out = {}

    def walk(i, parent):
        w = parent @ local(doc["nodes"][i])
        out[i] = w
        for c in doc["nodes"][i].get("children", []):
            walk(c, w)

    for root in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        walk(root, np.eye(4))
    return out


def test_box_glb_is_12_triangles_closed_after_merging(models):
    s = load_scene(str(models / "khronos-box" / "Box.glb"))
    assert s.n_triangles() == 12 and s.n_vertices == 24
    assert s.closed


def test_box_glb_parent_matrix_z_up_to_y_up_is_applied(models):
    import trimesh

    path = models / "khronos-box" / "Box.glb"
    doc = glb_json(path)
    worlds = world_matrices(doc)
    mesh_node = next(i for i, n in enumerate(doc["nodes"]) if "mesh" in n)
    world = worlds[mesh_node]
    assert not np.allclose(world, np.eye(4))  # the test means something
    raw = next(iter(trimesh.load(str(path), process=False).geometry.values()))
    s = load_scene(str(path))
    expected = raw.vertices @ world[:3, :3].T + world[:3, 3]
    np.testing.assert_allclose(s.positions, expected, atol=1e-12)
    np.testing.assert_allclose(s.bounds(), [expected.min(axis=0), expected.max(axis=0)])
    # and the box's faces still point out of it
    centre = s.positions.mean(axis=0)
    tri = s.poly_vert.reshape(-1, 3)
    outward = (s.positions[tri].mean(axis=1) - centre)
    assert np.all(np.einsum("ij,ij->i", triangle_normals(s), outward) > 0)


def test_box_vertex_colors_glb_has_vertex_colours(models):
    s = load_scene(str(models / "khronos-box-vertex-colors" / "BoxVertexColors.glb"))
    assert s.vertex_colors is not None and s.vertex_colors.shape == (s.n_vertices, 4)
    assert s.vertex_colors.dtype == np.float32
    assert 0.0 <= s.vertex_colors.min() and s.vertex_colors.max() <= 1.0
    assert len(np.unique(s.vertex_colors, axis=0)) > 1


def test_box_textured_glb_has_base_colour_texture(models):
    s = load_scene(str(models / "khronos-box-textured" / "BoxTextured.glb"))
    assert s.materials[0].texture.image.shape == (256, 256, 4)
    assert s.uv is not None and s.uv.shape == (s.n_vertices, 2)


def test_duck_has_4212_triangles_and_its_texture(models):
    s = load_scene(str(models / "khronos-duck" / "Duck.glb"))
    assert s.n_triangles() == 4212
    assert s.materials[0].texture.image.shape == (512, 512, 4)


def test_suzanne_gltf_reads_external_bin_and_png(models):
    s = load_scene(str(models / "khronos-suzanne" / "Suzanne.gltf"))
    assert s.n_triangles() == 3936
    assert s.materials[0].texture.image.shape == (1024, 1024, 4)
    assert s.uv is not None


def test_negative_scale_test_places_7724_triangles_one_part_per_node(models):
    path = models / "khronos-negative-scale-test" / "NegativeScaleTest.glb"
    s = load_scene(str(path))
    assert s.n_triangles() == 7724
    doc = glb_json(path)
    assert len(s.part_names) == sum("mesh" in n for n in doc["nodes"]) == 11


def test_negative_scale_test_faces_keep_outward_orientation(models):
    """Against trimesh's own placement (Scene.dump reverses mirrored faces) node by node, and
    every mirrored sphere keeps a positive signed volume."""
    import trimesh

    path = models / "khronos-negative-scale-test" / "NegativeScaleTest.glb"
    s = load_scene(str(path))
    loaded = trimesh.load(str(path))
    # trimesh lists its nodes in its own order; ours go depth first from the scene's roots
    placed = dict(zip(loaded.graph.nodes_geometry, loaded.dump()))
    assert sorted(placed) == sorted(s.part_names)
    normals = triangle_normals(s)
    for k, name in enumerate(s.part_names):
        ref = placed[name]
        a, b = s.part_start[k], s.part_start[k + 1]
        ours = normals[a:b] / np.linalg.norm(normals[a:b], axis=1, keepdims=True)
        np.testing.assert_allclose(ours, ref.face_normals, atol=1e-9, err_msg=name)
        if ref.is_watertight:
            tri = s.poly_vert[3 * a:3 * b].reshape(-1, 3)
            p = s.positions
            volume = np.einsum("ij,ij->i", p[tri[:, 0]], np.cross(p[tri[:, 1]], p[tri[:, 2]]))
            assert volume.sum() > 0, name
    doc = glb_json(path)
    worlds = world_matrices(doc)
    mirrored = sum(np.linalg.det(worlds[i][:3, :3]) < 0 for i, n in enumerate(doc["nodes"])
                   if "mesh" in n)
    assert mirrored >= 3  # the model does test mirrored nodes


def test_negative_scale_test_normals_agree_with_winding(models):
    s = load_scene(str(models / "khronos-negative-scale-test" / "NegativeScaleTest.glb"))
    tri = s.poly_vert.reshape(-1, 3)
    given = s.vertex_normals[tri].sum(axis=1)
    assert np.all(np.einsum("ij,ij->i", triangle_normals(s), given) > 0)


# ------------------------------------------------------------------ glTF safety and damage

def suzanne_copy(tmp_path, models, edit):
    src = models / "khronos-suzanne"
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    doc = json.loads((tmp_path / "Suzanne.gltf").read_text())
    edit(doc)
    p = tmp_path / "Suzanne.gltf"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("uri, message", [
    ("http://example.com/Suzanne.bin", "URLs are not fetched"),
    ("file:///etc/passwd", "URLs are not fetched"),
    ("/etc/passwd", "absolute path"),
    ("../Suzanne.bin", "outside the scene's folder"),
    ("sub/../../Suzanne.bin", "outside the scene's folder"),
])
def test_gltf_buffer_uri_leaving_the_folder_is_refused(tmp_path, models, uri, message):
    def edit(doc):
        doc["buffers"][0]["uri"] = uri

    p = suzanne_copy(tmp_path, models, edit)
    with pytest.raises(SceneError, match=message) as err:
        load_scene(str(p))
    assert str(p) in str(err.value)


def test_gltf_image_url_is_refused(tmp_path, models):
    def edit(doc):
        doc["images"][0]["uri"] = "https://example.com/x.png"

    with pytest.raises(SceneError, match="image 0 .* URLs are not fetched"):
        load_scene(str(suzanne_copy(tmp_path, models, edit)))


def test_gltf_missing_buffer_file(tmp_path, models):
    def edit(doc):
        doc["buffers"][0]["uri"] = "nothere.bin"

    with pytest.raises(SceneError, match="'nothere.bin' not found"):
        load_scene(str(suzanne_copy(tmp_path, models, edit)))


def test_gltf_malformed_json(tmp_path):
    p = write(tmp_path, "bad.gltf", '{"asset": {"version": "2.0"}, "nodes": [')
    with pytest.raises(SceneError, match="malformed glTF") as err:
        load_scene(str(p))
    assert str(p) in str(err.value)


def test_glb_truncated_says_how_long_it_should_be(tmp_path, models):
    data = (models / "khronos-box" / "Box.glb").read_bytes()
    p = tmp_path / "cut.glb"
    p.write_bytes(data[:300])
    with pytest.raises(SceneError, match=f"truncated glb: header says {len(data)} bytes, "
                                         "file has 300"):
        load_scene(str(p))


@pytest.mark.parametrize("data, message", [
    (b"glTF", "truncated glb"),
    (b"NOPE" + struct.pack("<II", 2, 12), "not a glb file"),
    (b"glTF" + struct.pack("<II", 1, 12), "version 1"),
])
def test_glb_bad_header(tmp_path, data, message):
    p = tmp_path / "h.glb"
    p.write_bytes(data)
    with pytest.raises(SceneError, match=message):
        load_scene(str(p))


@pytest.mark.parametrize("name, fraction", [
    ("khronos-duck/Duck.glb", 0.5), ("khronos-box-textured/BoxTextured.glb", 0.9),
    ("assimp-spider/spider.obj", 0.37), ("khronos-suzanne/Suzanne.bin", 0.5),
])
def test_damaged_files_give_scene_errors_only(tmp_path, models, name, fraction):
    """Cut files anywhere: either they still load or the error is a one-line SceneError."""
    src = models / name
    for f in src.parent.iterdir():
        shutil.copy(f, tmp_path / f.name)
    data = src.read_bytes()
    target = tmp_path / src.name
    target.write_bytes(data[:int(len(data) * fraction)])
    entry = tmp_path / ("Suzanne.gltf" if name.endswith(".bin") else src.name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            load_scene(str(entry))
        except SceneError as err:
            assert str(entry) in str(err) and "\n" not in str(err)


# ------------------------------------------------------------------ PLY / STL / OFF

@pytest.mark.parametrize("file_type", ["ply", "stl", "off"])
def test_trimesh_exported_box_loads_with_same_triangles_and_bounds(tmp_path, file_type):
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    p = tmp_path / f"box.{file_type}"
    p.write_bytes(box.export(file_type=file_type) if file_type != "off"
                  else box.export(file_type=file_type).encode())
    s = load_scene(str(p))
    assert s.n_triangles() == len(box.faces) == 12
    np.testing.assert_allclose(s.bounds(), box.bounds, atol=1e-6)
    assert s.closed


def test_ply_vertex_colours_are_read(tmp_path):
    import trimesh

    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([255, 0, 0, 255], (len(box.vertices), 1))
    p = tmp_path / "red.ply"
    p.write_bytes(box.export(file_type="ply"))
    s = load_scene(str(p))
    np.testing.assert_allclose(s.vertex_colors, np.tile([1, 0, 0, 1], (s.n_vertices, 1)))


@pytest.mark.parametrize("name, data", [
    ("junk.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n"),
    ("junk.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n"),
    ("junk.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n"),
    ("empty.stl", b""),
])
def test_bad_mesh_files_raise_scene_error_naming_the_file(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(SceneError) as err:
        load_scene(str(p))
    assert str(p) in str(err.value) and "\n" not in str(err.value)


# ------------------------------------------------------------------ choosing the source

def test_extension_is_matched_case_insensitively(tmp_path):
    assert load_scene(str(write(tmp_path, "Q.OBJ", QUAD))).n_faces == 1


def test_builtin_name_is_found_case_insensitively():
    assert load_scene("House").name == "house"


def test_unknown_name_lists_the_builtins():
    with pytest.raises(SceneError, match=r"no such file or built-in scene \(built-ins: .*house"):
        load_scene("nothing-called-this")


def test_missing_file_with_known_extension(tmp_path):
    with pytest.raises(SceneError, match="no such file"):
        load_scene(str(tmp_path / "gone.obj"))


def test_unknown_extension_lists_known_formats(tmp_path):
    p = write(tmp_path, "s.xyz", "1 2 3\n")
    with pytest.raises(SceneError, match=r"unknown format '\.xyz' \(known: \.obj, .*\.off\)"):
        load_scene(str(p))


def test_directory_is_an_error(tmp_path):
    with pytest.raises(SceneError, match="directory"):
        load_scene(str(tmp_path))
