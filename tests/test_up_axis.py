"""The up axis (SPEC §2): a scene's up direction is turned onto +z, the view models' up, by a
rotation; auto takes the convention of the file's format; ``render info`` says which."""
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

import vrender
from vrender.cli.main import main
from vrender.renderer.model import operations
from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
from vrender.renderer.pipeline import render
from vrender.renderer.model.scene import Light

from scenes_for_tests import cube_scene

ROOT = Path(__file__).resolve().parents[1]
AXES = ("+x", "-x", "+y", "-y", "+z", "-z")
UNIT = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0),
        "+z": (0, 0, 1), "-z": (0, 0, -1)}


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out.decode(errors="replace"), err.decode(errors="replace")


@pytest.mark.parametrize("axis", AXES)
def test_each_up_axis_is_turned_onto_plus_z_by_a_rotation_never_a_mirror(axis):
    m = operations.up_matrix(axis)
    np.testing.assert_array_equal(m @ m.T, np.eye(3))
    assert np.linalg.det(m) == pytest.approx(1.0)  # a mirror would have -1
    np.testing.assert_array_equal(m @ np.array(UNIT[axis], float), [0, 0, 1])


@pytest.mark.parametrize("axis", AXES)
def test_turning_moves_points_normals_and_lights_and_keeps_the_winding(axis):
    scene = cube_scene((0.5, 1.0, 2.0), (1.5, 3.0, 5.0))
    lamp = Light(kind="point", location=(1.0, 2.0, 3.0), direction=(0.0, 1.0, 0.0))
    scene = scene.replace(lights=(lamp,),
                          vertex_normals=scene.positions / np.linalg.norm(scene.positions,
                                                                          axis=1)[:, None])
    turned = operations.turn_up(scene, axis)
    m = operations.up_matrix(axis)
    np.testing.assert_array_equal(turned.positions, scene.positions @ m.T)
    np.testing.assert_array_equal(turned.vertex_normals, scene.vertex_normals @ m.T)
    np.testing.assert_array_equal(turned.lights[0].location, m @ lamp.location)
    np.testing.assert_array_equal(turned.lights[0].direction, m @ lamp.direction)
    # the faces keep their vertex order, and their outward normals turn with them
    np.testing.assert_array_equal(turned.poly_vert, scene.poly_vert)
    np.testing.assert_allclose(turned.unit_normals(), scene.unit_normals() @ m.T, atol=1e-12)
    assert turned.closed == scene.closed


@pytest.mark.parametrize("axis", AXES)
def test_turned_points_are_exact_and_have_no_negative_zeros(axis):
    points = np.array([[0.0, -0.0, 1.5], [-0.0, 0.0, -0.0], [-2.5, 3.0, 0.0],
                       [1e-300, -1e300, 7.0]])
    turned = operations._turned(points, axis)
    m = operations.up_matrix(axis)
    np.testing.assert_array_equal(turned, points @ m.T)
    assert not np.signbit(turned[turned == 0.0]).any()


def _box_file(tmp_path, ext):
    path = tmp_path / f"box{ext}"
    trimesh.creation.box().export(path)
    return path


@pytest.mark.parametrize("ext, up", [(".glb", "+y"), (".gltf", "+y"), (".obj", "+y"),
                                     (".ply", "+y"), (".off", "+y"), (".stl", "+z")])
def test_auto_takes_the_up_axis_of_the_files_format(tmp_path, ext, up):
    scene = load_scene(str(_box_file(tmp_path, ext)))
    assert scene.up_axis == up and scene.up_reason
    assert operations.resolve_up(scene, None) == (up, scene.up_reason)
    assert operations.resolve_up(scene, "auto")[0] == up
    assert operations.resolve_up(scene, "-x") == ("-x", "asked with --up-axis")


def test_built_in_scenes_and_trimesh_objects_are_plus_z_up():
    assert load_scene("house").up_axis == "+z"
    assert "built-in" in load_scene("house").up_reason
    box = vrender.load(trimesh.creation.box())
    assert box.up_axis == "+z" and "trimesh" in box.up_reason


def _height_on_screen_correlation(scene, picture, file_axis):
    """Correlation between a pixel's height on screen and the file coordinate ``file_axis``
    of the face it shows (its centroid), over the drawn pixels."""
    fid = picture.face_id
    rows, cols = np.nonzero(fid >= 0)
    face = fid[rows, cols]
    sizes = np.diff(scene.poly_start)
    corner_face = np.repeat(np.arange(scene.n_faces), sizes)
    centroid = np.bincount(corner_face, scene.positions[scene.poly_vert, file_axis]) / sizes
    return np.corrcoef(-rows, centroid[face])[0, 1]


@pytest.mark.parametrize("model, view", [("khronos-duck/Duck.glb", "trimetric"),
                                         ("khronos-duck/Duck.glb", "orthox"),
                                         ("stanford-bunny/stanford-bunny.obj", "trimetric"),
                                         ("stanford-bunny/stanford-bunny.obj", "orthoy")])
def test_y_up_models_stand_upright_on_screen(models, model, view):
    """What the file calls up (+y) is up in the picture: the higher a face is in the file,
    the higher it is drawn; taken as +z up (as before), it is not."""
    scene = vrender.load(models / model)
    upright = vrender.render(scene, view=view, size="160x120")
    assert _height_on_screen_correlation(scene, upright, 1) > 0.8
    lying = vrender.render(scene, view=view, size="160x120", up_axis="+z")
    assert _height_on_screen_correlation(scene, lying, 1) < 0.5


ZUP_GOLDENS = [("bunny/trimetric-zbuffer-zup.png", "stanford-bunny/stanford-bunny.obj",
                "trimetric"),
               ("box-vertex-colors/isometric-zbuffer-zup.png",
                "khronos-box-vertex-colors/BoxVertexColors.glb", "isometric")]


@pytest.mark.parametrize("golden, model, view", ZUP_GOLDENS)
def test_up_axis_plus_z_restores_the_pictures_of_before_pixel_for_pixel(
        capfdbinary, tmp_path, models, golden, model, view):
    """The goldens kept from before the up axis existed, through the command: every pixel
    (the PNG encoder may change, so the bytes of a file written before may not)."""
    from PIL import Image

    out = tmp_path / "out.png"
    code, _, err = run(capfdbinary, models / model, "--view", view, "--size", "320x240",
                       "--up-axis", "+z", "-o", out)
    assert code == 0, err
    with Image.open(out) as got, Image.open(ROOT / "golden" / golden) as kept:
        assert got.mode == kept.mode and got.size == kept.size
        assert np.array_equal(np.asarray(got), np.asarray(kept))


def test_plus_z_up_leaves_the_scene_itself():
    scene = load_scene("house")
    assert operations.apply(scene, RenderOptions(up_axis="+z")) is scene
    assert operations.apply(scene, RenderOptions()) is scene


def test_render_info_says_which_up_axis_it_assumed_and_why(capfdbinary, models):
    code, out, _ = run(capfdbinary, "info", models / "khronos-duck/Duck.glb")
    assert code == 0
    line = next(ln for ln in out.splitlines() if ln.startswith("up axis"))
    assert "+y" in line and "glTF" in line and "turned onto +z" in line
    code, out, _ = run(capfdbinary, "info", "house")
    assert "+z: built-in scenes" in out and "taken as it is" in out
    code, out, _ = run(capfdbinary, "info", "house", "--up-axis", "-x", "--json")
    assert json.loads(out)["up"] == {"axis": "-x", "reason": "asked with --up-axis"}


def test_a_view_file_may_set_the_up_axis_and_the_option_wins(tmp_path):
    view = tmp_path / "side.toml"
    view.write_text('[view]\nbase = "orthox"\nup_axis = "-y"\n')
    assert RenderOptions(view_file=str(view)).up_axis == "-y"
    assert RenderOptions(view_file=str(view), up_axis="+x").up_axis == "+x"
    (tmp_path / "v.json").write_text('{"vpn": [1, 1, 1], "prp": [0, 0, 1], "up-axis": "y"}')
    assert RenderOptions(view_file=str(tmp_path / "v.json")).up_axis == "+y"


def test_a_turned_scene_is_turned_once(models):
    """The pipeline applies the operations; a scene they made is not turned again."""
    scene = vrender.load(models / "khronos-duck/Duck.glb")
    opts = RenderOptions(size=(80, 60))
    derived = operations.apply(scene, opts)
    assert derived is not scene and derived.up_axis == "+z"
    assert operations.apply(derived, opts) is derived
    assert operations.apply(scene, opts) is derived  # kept in the source scene's cache
    a, b = render(scene, opts).rgba, render(derived, opts).rgba
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bad, message", [
    ("w", "'w' is not one of auto, +x, -x, +y, -y, +z, -z"),
    ("+yz", "'+yz' is not one of")])
def test_a_bad_up_axis_is_a_one_line_usage_error(capfdbinary, tmp_path, bad, message):
    code, _, err = run(capfdbinary, "house", "--up-axis", bad, "-o", tmp_path / "x.png")
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_stats_say_what_the_scene_operations_did(capfdbinary, tmp_path, models):
    code, _, err = run(capfdbinary, models / "khronos-duck/Duck.glb", "--explode", "1.2",
                       "--stats", "--size", "80x60", "-o", tmp_path / "d.png")
    assert code == 0
    assert "scene: up axis +y turned onto +z (glTF 2.0" in err
    assert "exploded by 1.2,1.2,1.2 (nodes)" in err


def _texture_up(scene, f):
    """The world direction in which texture v (image up) grows across face f."""
    idx = scene.poly_vert[scene.poly_start[f]:scene.poly_start[f + 1]]
    p, uv = scene.positions[idx], scene.uv[idx]
    jacobian = np.linalg.solve(np.array([uv[1] - uv[0], uv[2] - uv[0]]),
                               np.array([p[1] - p[0], p[2] - p[0]]))
    return jacobian[1] / np.linalg.norm(jacobian[1])


def test_the_textured_box_has_its_labels_the_right_way_up(models):
    """Textures are not drawn yet; what decides whether they will be upright is already
    here: on every side face of the turned box the image's up (v) is world +z."""
    scene = vrender.load(models / "khronos-box-textured/BoxTextured.glb")
    turned = operations.apply(scene, RenderOptions())
    sides = [f for f in range(turned.n_faces) if abs(turned.unit_normals()[f][2]) < 1e-9]
    assert len(sides) == 8  # four sides, two triangles each
    for f in sides:
        np.testing.assert_allclose(_texture_up(turned, f), [0, 0, 1], atol=1e-9)
    as_is = [f for f in range(scene.n_faces) if abs(scene.unit_normals()[f][2]) < 1e-9]
    assert not all(np.allclose(_texture_up(scene, f), [0, 0, 1]) for f in as_is)


# ---- the turn for y-up files shows a model's front where the house shows its door --------

@pytest.mark.parametrize("axis, image", [
    ("+z", lambda x, y, z: (x, y, z)), ("+y", lambda x, y, z: (z, x, y)),
    ("+x", lambda x, y, z: (y, z, x)), ("-z", lambda x, y, z: (x, -y, -z)),
    ("-y", lambda x, y, z: (z, -x, -y)), ("-x", lambda x, y, z: (y, -z, -x))])
def test_each_up_axis_takes_the_turn_spec_section_2_names(axis, image):
    """+y: (x, y, z) -> (z, x, y), the front (+z) onto +x; +x: (y, z, x); +z: identity; a
    negative axis: a half turn about the axis that becomes +x, then its positive axis's."""
    m = operations.up_matrix(axis)
    for p in np.eye(3):
        np.testing.assert_array_equal(m @ p, image(*p))
    if axis[0] == "-":
        positive = operations.up_matrix("+" + axis[1])
        first = positive.T[:, 0]  # the file's axis that becomes +x
        half = 2.0 * np.outer(first, first) - np.eye(3)  # half a turn about it
        np.testing.assert_array_equal(m, positive @ half)


FACE_COLOURS = {(0, 0, 1): (1, 0, 0), (0, 0, -1): (0, 1, 1), (1, 0, 0): (0, 1, 0),
                (-1, 0, 0): (1, 0, 1), (0, 1, 0): (0, 0, 1), (0, -1, 0): (1, 1, 0)}


def _cube_gltf(path):
    """A unit cube in a .gltf, one primitive and material per face, counter-clockwise from
    outside: +z red (the asset's front, glTF 2.0), +y blue (up), -z cyan, +x green, -x
    magenta, -y yellow."""
    import base64

    blob, accessors, views, prims, materials = b"", [], [], [], []
    for k, (normal, colour) in enumerate(FACE_COLOURS.items()):
        n = np.array(normal, float)
        a = np.array([n[1], n[2], n[0]]) if n[0] == 0 else np.array([0.0, 1.0, 0.0])
        b = np.cross(n, a)
        corners = [n * 0.5 + sa * a * 0.5 + sb * b * 0.5
                   for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        pos = np.array(corners, np.float32)
        index = np.array([0, 1, 2, 0, 2, 3], np.uint16)
        for data, target, kind, count, extra in (
                (pos.tobytes(), 34962, "VEC3", 4, {"min": pos.min(0).tolist(),
                                                   "max": pos.max(0).tolist()}),
                (index.tobytes() + b"\0\0", 34963, "SCALAR", 6, {})):
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data),
                          "target": target})
            accessors.append({"bufferView": len(views) - 1, "count": count, "type": kind,
                              "componentType": 5126 if kind == "VEC3" else 5123, **extra})
            blob += data
        prims.append({"attributes": {"POSITION": 2 * k}, "indices": 2 * k + 1,
                      "material": k})
        materials.append({"pbrMetallicRoughness": {"baseColorFactor": [*colour, 1],
                                                   "metallicFactor": 0}})
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}], "meshes": [{"primitives": prims}],
           "materials": materials, "accessors": accessors, "bufferViews": views,
           "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;"
                        "base64," + base64.b64encode(blob).decode()}]}
    path.write_text(json.dumps(doc))
    return path


def _mostly(rgba, colour):
    drawn = np.any(rgba[..., :3] != 255, axis=2)
    mean = rgba[drawn][:, :3].mean(axis=0) / 255
    return drawn.mean() > 0.05 and all((m > 0.35) == bool(c) for m, c in zip(mean, colour))


@pytest.mark.parametrize("view", ["orthox", "onepoint"])
def test_a_gltf_boxs_front_faces_where_the_houses_door_does(tmp_path, view):
    """The +z face of a glTF asset (its front) turned to +x: orthox and onepoint look at it
    from there, as at the house's door wall (before, +z went to -y and every view saw the
    back of glTF assets)."""
    scene = vrender.load(_cube_gltf(tmp_path / "cube.gltf"))
    assert scene.up_axis == "+y"
    assert _mostly(vrender.render(scene, view=view, size="80x60"), (1, 0, 0))
    assert _mostly(vrender.render(scene, view="orthoz", size="80x60"), (0, 0, 1))  # up
    # taken as it is (+z up), its top is what the file calls the front
    assert _mostly(vrender.render(scene, view="orthoz", size="80x60", up_axis="+z"),
                   (1, 0, 0))
