"""VRML97 and X3D files of the scene itself (§10.7, SPEC §7): what they hold of the scene
and of the view. test_clients.py opens them in view3dscene, tovrmlx3d and Coin3D."""
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import vrender
from scene_features import LIGHTS, TRANSFORM, feature_scene
from scenes_for_tests import box, scene_from
from vrender.renderer.export.scenegraph import X3D_ONLY

#: the nodes of ISO/IEC 14772-1 (VRML97) that the writer may use
VRML97_NODES = {"WorldInfo", "NavigationInfo", "Background", "Viewpoint", "Transform", "Shape",
                "Appearance", "Material", "ImageTexture", "PixelTexture", "TextureTransform",
                "IndexedFaceSet", "Coordinate", "Color", "Normal", "TextureCoordinate",
                "DirectionalLight", "PointLight", "SpotLight"}


def wrl(scene, **options) -> str:
    return vrender.export(scene, None, format="vrml", **options).decode()


def node_types(text: str) -> set:
    return set(re.findall(r"(?:^|[\s\[])([A-Z][A-Za-z]+) \{", text, re.M))


@pytest.fixture(scope="module")
def features(tmp_path_factory):
    return feature_scene(tmp_path_factory.mktemp("tex") / "checker.png")


def test_strict_file_uses_only_vrml97_nodes_for_every_kind_of_view(features):
    for view in ("isometric", "cabinet", "threepoints", "xCavalier"):
        text = wrl(features, view=view)
        assert text.startswith("#VRML V2.0 utf8\n")
        assert node_types(text) <= VRML97_NODES, node_types(text) - VRML97_NODES
        assert not X3D_ONLY & node_types(text)


def test_vrml_ortho_adds_the_orthoviewpoint_before_the_approximation():
    scene = scene_from(*box())
    text = wrl(scene, view="isometric", vrml_ortho=True)
    assert text.index("OrthoViewpoint {") < text.index("Viewpoint {\n  position", text.index(
        "OrthoViewpoint {") + 20)
    # a perspective view has no parallel camera to add: the option would do nothing
    assert "OrthoViewpoint" not in wrl(scene, view="threepoints")
    from vrender.renderer.errors import InertOption

    with pytest.raises(InertOption, match="is a perspective"):
        wrl(scene, view="threepoints", vrml_ortho=True)


def test_every_part_is_a_transform_with_one_shape_per_material(features):
    text = wrl(features)
    assert re.findall(r"DEF (\w+) Transform", text) == ["left_box", "right_box"]
    assert text.count("Shape {") == 2
    # one Coordinate (and one of each per-vertex node) for the scene, used again after
    for node in ("Coordinate", "Color", "Normal", "TextureCoordinate"):
        assert text.count(f"DEF {node} {node} {{") == 1 and text.count(f"USE {node}") == 1


def test_indexed_face_sets_hold_the_faces_and_the_per_vertex_data(features):
    text = wrl(features)
    index = [int(i) for i in " ".join(re.findall(r"coordIndex \[([^\]]*)\]", text)).split()]
    faces = np.split(np.array(index), np.flatnonzero(np.array(index) == -1) + 1)[:-1]
    assert len(faces) == features.n_faces
    assert [list(f[:-1]) for f in faces] == [
        list(features.poly_vert[features.poly_start[i]:features.poly_start[i + 1]])
        for i in range(features.n_faces)]
    assert text.count("colorPerVertex TRUE") == 2 and text.count("normalPerVertex TRUE") == 2
    points = re.search(r"point \[([^\]]*)\]", text).group(1)
    assert np.allclose(np.array(points.replace(",", " ").split(), float).reshape(-1, 3),
                       features.positions)


def test_materials_textures_and_texture_transforms_are_the_scenes(features):
    text = wrl(features)
    m = features.materials[0]
    assert "diffuseColor 0.7 0.5 0.3" in text and "transparency 0.1" in text
    assert "emissiveColor 0.05 0 0" in text and "shininess 0.4" in text
    # without a file to write beside, every texture is held in the file
    assert text.count("PixelTexture {") == 2 and "ImageTexture" not in text
    # the node's fields are the stored inverse parameters, written as they are (§10.7.6)
    t = TRANSFORM
    assert (f"center {t.center[0]:g} {t.center[1]:g}\n          rotation 0.7853982\n"
            f"          scale 2 2\n          translation 0.25 0") in text
    # a texture in the file: RGBA pixels, bottom row first (the generated one is 4 x 4)
    image = re.findall(r"image (\d+) (\d+) 4\n((?:\s*0x[0-9A-F]{8})+)", text)
    assert [i[:2] for i in image] == [("8", "8"), ("4", "4")]
    image = re.search(r"image (\d+) (\d+) 4\n((?:\s*0x[0-9A-F]{8})+)",
                      text[text.index("image 4 4 4") - 6:])
    assert image.group(1, 2) == ("4", "4")
    pixels = image.group(3).split()
    # the checker's top-left pixel is red, its bottom-left one white
    assert len(pixels) == 16 and pixels[:2] == ["0xFFFFFFFF", "0xFF0000FF"]
    assert m.name == "painted wood" and "DEF painted_wood Appearance" in text


def test_lights_are_the_scenes_and_the_headlight_is_off_with_them(features):
    text = wrl(features)
    assert "DirectionalLight {\n  on TRUE\n  intensity 0.8\n  ambientIntensity 0.1\n" \
           "  color 1 0.9 0.8\n  direction -1 -0.5 -2\n}" in text
    assert re.search(r"PointLight \{\s+on FALSE[^}]*location 2 3 4\s+radius 50\s+"
                     r"attenuation 1 0.1 0", text)
    assert re.search(r"SpotLight \{[^}]*direction 0 0 -1\s+beamWidth 0.4\s+cutOffAngle 0.6",
                     text)
    assert len(LIGHTS) == 3 and "headlight FALSE" in text
    assert "headlight TRUE" in wrl(scene_from(*box()))


def test_shading_culling_and_background_become_fields():
    scene = scene_from(*box())
    flat = wrl(scene, shading="flat")
    smooth = wrl(scene, shading="gouraud")
    assert "creaseAngle" not in flat and "creaseAngle 3.1416" in smooth
    assert "solid TRUE" in flat                       # a closed box: back faces culled
    assert "solid FALSE" in wrl(scene, cull=False)
    assert "skyColor [ 1 0 1 ]" in wrl(scene, background="magenta")
    assert "Background" not in wrl(scene, transparent=True)


def test_texture_images_are_files_in_a_folder_beside_the_scene_file(features, tmp_path):
    vrender.export(features, tmp_path / "boxes.wrl")
    text = (tmp_path / "boxes.wrl").read_text()
    assert re.search(r'DEF checker_texture ImageTexture \{\s+url \[ "boxes_textures/checker.png" \]'
                     r"\s+repeatS TRUE\s+repeatT FALSE", text)
    assert re.search(r'ImageTexture \{\s+url \[ "boxes_textures/2_generated.png" \]'
                     r"\s+repeatS FALSE\s+repeatT TRUE", text)
    assert "PixelTexture" not in text
    folder = tmp_path / "boxes_textures"
    assert sorted(p.name for p in folder.iterdir()) == [".vrender-files.json",
                                                        "2_generated.png", "checker.png"]
    # the images are the scene's, pixel for pixel
    from PIL import Image

    for name, mat in zip(("checker.png", "2_generated.png"), features.materials):
        assert np.array_equal(np.asarray(Image.open(folder / name).convert("RGBA")),
                              mat.texture.image)
    # nothing else is left in the folder the file was written to
    assert sorted(p.name for p in tmp_path.iterdir()) == ["boxes.wrl", "boxes_textures"]


def test_embed_textures_keeps_one_self_contained_file(features, tmp_path):
    vrender.export(features, tmp_path / "boxes.wrl", embed_textures=True)
    text = (tmp_path / "boxes.wrl").read_text()
    assert text.count("PixelTexture {") == 2 and "ImageTexture" not in text
    assert [p.name for p in tmp_path.iterdir()] == ["boxes.wrl"]
    with pytest.raises(vrender.OptionError, match="VRML and X3D files only"):
        vrender.export(features, tmp_path / "boxes.svg", embed_textures=True)


def test_x3d_xml_is_the_same_scene_with_the_exact_orthoviewpoint(features, tmp_path):
    data = vrender.export(features, tmp_path / "boxes.x3d", view="cabinet")
    root = ET.fromstring(data)
    assert root.tag == "X3D" and root.get("profile") == "Immersive"
    scene = root.find("Scene")
    ortho = scene.find("OrthoViewpoint")
    assert ortho is not None and scene.find("Viewpoint") is None
    assert len(ortho.get("fieldOfView").split()) == 4
    shapes = scene.findall(".//Shape")
    assert len(shapes) == 2
    ifs = shapes[0].find("IndexedFaceSet")
    assert ifs.find("Coordinate").get("DEF") == "Coordinate"
    assert shapes[1].find("IndexedFaceSet/Coordinate").get("USE") == "Coordinate"
    assert shapes[0].find("Appearance/ImageTexture").get("url") == \
        '"boxes_textures/checker.png"'
    assert {e.tag for e in scene.iter()} >= {"DirectionalLight", "PointLight", "SpotLight",
                                            "TextureTransform", "ImageTexture", "Transform"}


def test_x3d_classic_encoding_has_its_header_and_the_orthoviewpoint():
    text = vrender.export(scene_from(*box()), None, format="x3dv", view="isometric").decode()
    assert text.startswith("#X3D V3.3 utf8\nPROFILE Immersive\n")
    assert "OrthoViewpoint {" in text and "\nViewpoint {" not in text


def test_an_oblique_view_is_baked_into_one_top_level_transform():
    scene = scene_from(*box())
    text = wrl(scene, view="cabinet")
    assert text.count("DEF View Transform") == 1
    assert "DEF View Transform" not in wrl(scene, view="isometric")


def test_edges_are_the_creases_and_boundaries_as_one_indexed_line_set():
    from vrender.renderer.export.scenegraph import edge_lines

    v, f = box()
    cube = scene_from(v, f)
    lines = {tuple(sorted(e)) for e in edge_lines(cube, 45.0).tolist()}
    assert lines == {tuple(sorted((a, b))) for q in f.tolist() for a, b in zip(q, q[1:] + q[:1])}
    # the box split into triangles: the diagonals lie in flat faces, not drawn
    tris = [t for q in f.tolist() for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    assert {tuple(sorted(e)) for e in edge_lines(scene_from(v, tris), 45.0).tolist()} == lines
    # without its top, the top's edges are boundaries; beyond 90 degrees nothing is a crease
    open_box = scene_from(v, f[[0, 2, 3, 4, 5]])
    assert len(edge_lines(open_box, 45.0)) == 12 and len(edge_lines(open_box, 95.0)) == 4
    text = wrl(cube, edges=True, line_color="red")
    line_set = text[text.index("IndexedLineSet"):]
    assert "coord USE Coordinate" in line_set and line_set.count("-1") == 12
    assert re.search(r"Material \{\s+diffuseColor 0 0 0\s+emissiveColor 1 0 0", text)
    # off by default in a 3D file
    assert "IndexedLineSet" not in wrl(cube)
