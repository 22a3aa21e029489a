"""``--texture FILE`` (SPEC §2): the diffuse texture of every material that names none, for
OBJ, PLY, OFF and STL; never replacing a texture the file names; refused for glTF."""
import json

import numpy as np
import pytest
import trimesh
from PIL import Image

import vrender
from vrender.cli.main import main
from vrender.renderer.errors import OptionError
from vrender.renderer.load import load_scene
from vrender.renderer.model.operations import apply
from vrender.renderer.options import RenderOptions


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out.decode(errors="replace"), err.decode(errors="replace")


@pytest.fixture(scope="module")
def spot(models):
    return models / "spot"


def _drawn_colours(rgba):
    drawn = np.any(rgba[..., :3] != 255, axis=2)
    return rgba[drawn][:, :3].astype(float)


def test_spot_gets_its_texture_on_its_coordinates(spot, capfdbinary, tmp_path):
    """spot: quads with texture coordinates and no .mtl, so one default material: grey
    without the option, the texture's black patches on white with it."""
    obj, png = spot / "spot_quadrangulated.obj", spot / "spot_texture.png"
    scene = load_scene(str(obj))
    assert len(scene.materials) == 1 and scene.materials[0].texture is None
    assert scene.uv is not None
    plain = vrender.render(scene, size="200x150")
    textured = vrender.render(scene, size="200x150", texture=str(png))
    grey = _drawn_colours(plain)
    assert np.ptp(grey, axis=1).max() < 12  # neutral greys, shaded
    colours = _drawn_colours(textured)
    dark = colours.max(axis=1) < 70          # the black patches
    light = colours.min(axis=1) > 170        # the white coat
    assert dark.mean() > 0.05 and light.mean() > 0.15
    # the same through the command, byte for byte as the API
    out = tmp_path / "spot.png"
    code, _, err = run(capfdbinary, obj, "--texture", png, "--size", "200x150", "-o", out)
    assert code == 0, err
    with Image.open(out) as im:
        np.testing.assert_array_equal(np.asarray(im), np.asarray(textured)[..., :3])


def test_the_texture_lies_on_the_files_coordinates(spot, tmp_path):
    """A picture red for u < 1/2 and blue beyond: each pixel of spot has the colour of the
    half its face's texture coordinates are in."""
    from vrender.renderer.pipeline import render

    halves = np.zeros((64, 64, 3), np.uint8)
    halves[:, :32] = (255, 0, 0)
    halves[:, 32:] = (0, 0, 255)
    Image.fromarray(halves).save(tmp_path / "halves.png")
    scene = load_scene(str(spot / "spot_quadrangulated.obj"))
    result = render(scene, RenderOptions(size=(200, 150), texture=str(tmp_path / "halves.png"),
                                         edges=False))
    face = result.face_id
    drawn = face >= 0
    corner_u = scene.uv[scene.poly_vert, 0]
    face_of_corner = np.repeat(np.arange(scene.n_faces), np.diff(scene.poly_start))
    lo = np.full(scene.n_faces, np.inf)
    hi = np.full(scene.n_faces, -np.inf)
    np.minimum.at(lo, face_of_corner, corner_u)
    np.maximum.at(hi, face_of_corner, corner_u)
    rgb = result.rgba[..., :3].astype(int)
    red = drawn & (hi[np.maximum(face, 0)] < 0.5)
    blue = drawn & (lo[np.maximum(face, 0)] > 0.5)
    assert red.sum() > 500 and blue.sum() > 500
    assert (rgb[red, 0] > rgb[red, 2]).mean() > 0.99
    assert (rgb[blue, 2] > rgb[blue, 0]).mean() > 0.99


def _two_material_obj(tmp_path):
    """Two squares with texture coordinates: 'named' has a map_Kd (a red picture), 'plain'
    only a colour."""
    Image.new("RGB", (8, 8), (255, 0, 0)).save(tmp_path / "red.png")
    (tmp_path / "two.mtl").write_text("newmtl named\nKd 1 1 1\nmap_Kd red.png\n"
                                      "newmtl plain\nKd 1 1 1\n")
    (tmp_path / "two.obj").write_text(
        "mtllib two.mtl\n"
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3 1 0\nv 2 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "usemtl named\nf 1/1 2/2 3/3 4/4\nusemtl plain\nf 5/1 6/2 7/3 8/4\n")
    Image.new("RGB", (8, 8), (0, 0, 255)).save(tmp_path / "blue.png")
    return tmp_path / "two.obj", tmp_path / "blue.png"


def test_a_texture_the_file_names_is_never_replaced(tmp_path):
    obj, blue = _two_material_obj(tmp_path)
    scene = load_scene(str(obj))
    derived = apply(scene, RenderOptions(texture=str(blue), up_axis="+z"))
    named, plain = derived.materials
    assert named.texture is scene.materials[0].texture          # the file's red, kept
    assert plain.texture is not None and plain.texture.image[0, 0, :3].tolist() == [0, 0, 255]
    from vrender.renderer.pipeline import render

    result = render(scene, RenderOptions(view="orthoz", size=(120, 60), texture=str(blue),
                                         up_axis="+z", headlight=False, edges=False))
    rgb = result.rgba[..., :3]
    assert {tuple(c) for c in rgb[result.face_id == 0]} == {(255, 0, 0)}
    assert {tuple(c) for c in rgb[result.face_id == 1]} == {(0, 0, 255)}


def test_a_file_whose_materials_all_name_a_texture_refuses_it(tmp_path, capfdbinary):
    obj, blue = _two_material_obj(tmp_path)
    named_only = tmp_path / "named.obj"
    named_only.write_text("\n".join(l for l in obj.read_text().splitlines()
                                    if "plain" not in l and not l.startswith("f 5")))
    code, _, err = run(capfdbinary, named_only, "--texture", blue, "-o", tmp_path / "x.png")
    assert code == 2 and "names its own texture" in err and "would do nothing" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("model", ["khronos-duck/Duck.glb", "khronos-box/Box.glb"])
def test_gltf_refuses_a_texture_with_a_one_line_reason(models, spot, capfdbinary, tmp_path,
                                                       model):
    code, _, err = run(capfdbinary, models / model, "--texture", spot / "spot_texture.png",
                       "-o", tmp_path / "x.png")
    assert code == 2
    assert "is glTF, whose materials name their own" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x.png").exists()
    with pytest.raises(OptionError, match="glTF"):
        vrender.render(vrender.load(models / model), texture=spot / "spot_texture.png")


@pytest.mark.parametrize("ext", ["ply", "off", "stl"])
def test_ply_off_and_stl_take_it_too(tmp_path, spot, ext):
    """PLY with texture coordinates (through trimesh) on them; OFF and STL have none, and
    get VRML's default mapping (the two longest sides of the box)."""
    mesh = trimesh.load(spot / "spot_triangulated.obj", process=False)
    # texture coordinates without a picture (trimesh would write spot's with them)
    mesh.visual = trimesh.visual.TextureVisuals(uv=mesh.visual.uv)
    path = tmp_path / f"spot.{ext}"
    mesh.export(path)
    scene = load_scene(str(path))
    assert (scene.uv is not None) == (ext == "ply")
    colours = _drawn_colours(vrender.render(scene, size="160x120",
                                            texture=spot / "spot_texture.png"))
    assert (colours.max(axis=1) < 70).mean() > 0.02  # black patches of the texture


def test_bad_texture_files_are_one_line_errors(tmp_path, capfdbinary, spot):
    obj = spot / "spot_quadrangulated.obj"
    code, _, err = run(capfdbinary, obj, "--texture", tmp_path / "none.png",
                       "-o", tmp_path / "x.png")
    assert code == 1 and "none.png: cannot read texture" in err
    (tmp_path / "bad.png").write_bytes(b"not a picture")
    code, _, err = run(capfdbinary, obj, "--texture", tmp_path / "bad.png",
                       "-o", tmp_path / "x.png")
    assert code == 1 and "bad.png: not a picture" in err
    png = tmp_path / "t.png"
    Image.new("RGB", (4, 4), "white").save(png)
    code, _, err = run(capfdbinary, obj, "--texture", png, "-o", png)
    assert code == 2 and "texture" in err   # the output would overwrite an input
    assert not list(tmp_path.glob("x.png"))


def test_a_batch_job_is_redone_when_its_texture_changes(tmp_path, spot, capfdbinary):
    """A manifest's texture is relative to the manifest, and the state knows its contents."""
    obj = tmp_path / "spot.obj"
    obj.write_bytes((spot / "spot_quadrangulated.obj").read_bytes())
    Image.open(spot / "spot_texture.png").save(tmp_path / "coat.png")
    (tmp_path / "m.toml").write_text('scenes = ["spot.obj"]\ntexture = "coat.png"\n'
                                     'size = "64x48"\noutput = "out/{scene}-{texture}.png"\n')
    code, _, err = run(capfdbinary, "batch", tmp_path / "m.toml", "-j", "1", "--report",
                       tmp_path / "r.json")
    assert code == 0, err
    first = (tmp_path / "out" / "spot-coat.png").read_bytes()
    Image.new("RGB", (8, 8), (0, 160, 0)).save(tmp_path / "coat.png")
    code, _, err = run(capfdbinary, "batch", tmp_path / "m.toml", "-j", "1", "--report",
                       tmp_path / "r.json")
    assert code == 0, err
    report = json.loads((tmp_path / "r.json").read_text())
    assert [j["status"] for j in report["jobs"]] == ["done"]
    assert (tmp_path / "out" / "spot-coat.png").read_bytes() != first
