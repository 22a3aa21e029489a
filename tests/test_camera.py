"""The camera form (SPEC §3): eye, target, up and field of view frame the picture by the
field of view; camera options never do nothing; no output replaces an input."""
import math
import os
import warnings

import numpy as np
import pytest

import vrender
from vrender.cli.main import main
from vrender.renderer.errors import OptionError, RenderError, RenderWarning
from vrender.renderer.load import load_scene

from scenes_for_tests import box, scene_from


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out, err.decode(errors="replace")


def markers(points, half=0.02):
    """Small squares in planes x = const (facing the eye at the origin looking along +x),
    one per point, each its own colour."""
    verts, faces, colours = [], [], []
    for k, (x, y, z) in enumerate(points):
        base = len(verts)
        verts += [(x, y - half, z - half), (x, y - half, z + half), (x, y + half, z + half),
                  (x, y + half, z - half)]
        faces.append((base, base + 1, base + 2, base + 3))
        colours.append((k / 8.0, 0.5, 1.0 - k / 8.0))
    return scene_from(np.array(verts, float), faces, colours)


def centroid(face_id, face):
    ys, xs = np.nonzero(face_id == face)
    assert len(xs), f"marker {face} not in the picture"
    return xs.mean() + 0.5, ys.mean() + 0.5


@pytest.mark.parametrize("fov", [30.0, 70.0])
@pytest.mark.parametrize("size", [(400, 300), (300, 400)])
def test_a_point_off_the_axis_lands_where_the_pinhole_formula_puts_it(fov, size):
    w, h = size
    t = math.tan(math.radians(fov) / 2)
    aspect = w / h
    # angles off the axis: horizontal (to the left, +y) and vertical (up, +z), inside the cone
    angles = [(0.0, 0.0), (0.6, 0.0), (-0.4, 0.3), (0.2, -0.7), (-0.85, -0.85)]
    depth = 10.0
    pts = [(depth, depth * a * t * aspect, depth * b * t) for a, b in angles]
    p = vrender.render(markers(pts, half=depth * t * 0.05), eye=(0, 0, 0), target=(1, 0, 0),
                       fov=fov, size=size, cull=False)
    for k, (a, b) in enumerate(angles):
        x, y = centroid(p.face_id, k)
        # +y is to the left of a viewer looking along +x with z up
        assert x == pytest.approx(w / 2 - a * w / 2, abs=0.6)
        assert y == pytest.approx(h / 2 - b * h / 2, abs=0.6)


def test_a_horizontal_field_of_view_spans_the_width():
    w, h, fov = 400, 200, 60.0
    t = math.tan(math.radians(fov) / 2)
    pts = [(10.0, -10 * 0.5 * t, 10 * 0.25 * t)]
    p = vrender.render(markers(pts, half=0.3), eye=(0, 0, 0), target=(1, 0, 0), fov=fov,
                       fov_axis="horizontal", size=(w, h), cull=False)
    x, y = centroid(p.face_id, 0)
    assert x == pytest.approx(w / 2 + 0.5 * w / 2, abs=0.6)
    assert y == pytest.approx(h / 2 - 0.25 * (w / 2), abs=0.6)


def test_the_field_of_view_changes_the_picture(capfdbinary, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for out, fov in ((a, 20), (b, 60)):
        code, _, err = run(capfdbinary, "house", "--eye", "30,20,10", "--target", "7,5,3",
                           "--fov", fov, "--size", "160x120", "-o", out)
        assert code == 0, err
    assert a.read_bytes() != b.read_bytes()
    # fitting is still there when asked for, and then the field of view cannot matter: so
    # giving one with it is refused (an option that would do nothing)
    fit = tmp_path / "fit.png"
    code, _, err = run(capfdbinary, "house", "--eye", "30,20,10", "--target", "7,5,3",
                       "--frame", "fit", "--size", "160x120", "-o", fit)
    assert code == 0, err
    code, _, err = run(capfdbinary, "house", "--eye", "30,20,10", "--target", "7,5,3",
                       "--fov", 20, "--frame", "fit", "--size", "160x120",
                       "-o", tmp_path / "fa.png")
    assert code == 2 and "a fitted picture does not use" in err
    assert not (tmp_path / "fa.png").exists()


def test_the_eye_inside_the_house_sees_the_back_wall_fill_its_share_of_the_picture():
    house = load_scene("house")
    eye, target, fov, (w, h) = np.array([7.0, 5, 2]), np.array([0.0, 5, 3]), 90.0, (400, 300)
    p = vrender.render(house, eye=tuple(eye), target=tuple(target), fov=fov, size=(w, h))
    # the back wall: the faces lying in the plane x = 0
    xs = house.positions[:, 0]
    back = [f for f in range(house.n_faces)
            if np.all(xs[house.poly_vert[house.poly_start[f]:house.poly_start[f + 1]]] == 0)]
    assert back
    seen = np.isin(p.face_id, back).mean()
    # the pinhole camera: the wall's corners in camera coordinates, projected, and the
    # quadrilateral's share of the image rectangle (sampled on a fine grid)
    n = (eye - target) / np.linalg.norm(eye - target)
    u = np.cross((0, 0, 1), n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    t = math.tan(math.radians(fov) / 2)
    corners = np.array([(0, 0, 0), (0, 10, 0), (0, 10, 7), (0, 0, 7)], float) - eye
    cam = np.stack([corners @ u, corners @ v, -(corners @ n)], axis=1)
    sx = w / 2 + (w / 2) * cam[:, 0] / cam[:, 2] / (t * w / h)
    sy = h / 2 - (h / 2) * cam[:, 1] / cam[:, 2] / t
    gy, gx = np.mgrid[0:h, 0:w] + 0.5
    inside = np.ones(gx.shape, bool)
    for k in range(4):
        x0, y0, x1, y1 = sx[k], sy[k], sx[(k + 1) % 4], sy[(k + 1) % 4]
        inside &= (x1 - x0) * (gy - y0) - (y1 - y0) * (gx - x0) <= 0
    expected = inside.mean()
    assert 0.15 < expected < 0.9
    assert seen == pytest.approx(expected, abs=0.01)


# ---- camera options that must not do nothing ------------------------------------------------

@pytest.mark.parametrize("args,needle", [
    (["--target", "7,5,3"], "--target belongs to the camera form and needs --eye"),
    (["--fov", "30"], "--fov belongs to the camera form and needs --eye"),
    (["--up", "0,1,0", "--fov", "30"], "--up, --fov belong to the camera form"),
    (["--fov-axis", "horizontal"], "--fov-axis belongs to the camera form"),
    (["--view", "orthox", "--eye", "30,20,10"], "--view cannot be combined with --eye"),
])
def test_camera_options_without_a_camera_are_usage_errors(capfdbinary, tmp_path, args, needle):
    out = tmp_path / "x.png"
    code, _, err = run(capfdbinary, "house", *args, "-o", out)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


@pytest.mark.parametrize("text,needle", [
    ("fvo = 30\neye = [30, 20, 10]\n", "unknown key 'fvo'"),
    ("eye = [30, 20, 10]\nvrp = [0, 0, 0]\n", "'eye' (the camera form) cannot be combined "
                                              "with vrp"),
    ("vpn = [1, 1, 1]\nprp = [0, 0, 5]\nfov = 20\n", "fov belong to the camera form"),
    ("vpn = [1, 1]\nprp = [0, 0, 5]\n", "Invalid value for 'vpn': '1,1' has 2 numbers"),
])
def test_a_view_file_with_a_wrong_key_or_a_conflict_is_a_usage_error(capfdbinary, tmp_path,
                                                                      text, needle):
    vf = tmp_path / "v.toml"
    vf.write_text(text)
    code, _, err = run(capfdbinary, "house", "--view-file", vf, "-o", tmp_path / "x.png")
    assert code == 2 and needle in err and str(vf) in err, err


def test_a_view_file_and_a_view_name_are_not_both_taken(capfdbinary, tmp_path):
    vf = tmp_path / "v.toml"
    vf.write_text("base = 'cabinet'\n")
    code, _, err = run(capfdbinary, "house", "--view", "orthox", "--view-file", vf,
                       "-o", tmp_path / "x.png")
    assert code == 2 and "--view cannot be combined with --view-file" in err


def test_a_view_file_camera_frames_like_the_command_line_camera(capfdbinary, tmp_path):
    vf = tmp_path / "v.json"
    vf.write_text('{"eye": [30, 20, 10], "target": [7, 5, 3], "fov": 25}')
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert run(capfdbinary, "house", "--view-file", vf, "--size", "90x60", "-o", a)[0] == 0
    assert run(capfdbinary, "house", "--eye", "30,20,10", "--target", "7,5,3", "--fov", "25",
               "--size", "90x60", "-o", b)[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_a_top_down_camera_takes_plus_y_as_up_and_says_so():
    pts = [(-0.5, 3.0, 0.0), (0.5, -3.0, 0.0)]  # a marker north (+y) and one south
    verts, faces = [], []
    for x, y, z in pts:
        b = len(verts)
        verts += [(x - 0.2, y - 0.2, z), (x + 0.2, y - 0.2, z), (x + 0.2, y + 0.2, z),
                  (x - 0.2, y + 0.2, z)]
        faces.append((b, b + 1, b + 2, b + 3))
    scene = scene_from(np.array(verts), faces, [(1, 0, 0), (0, 0, 1)])
    with pytest.warns(RenderWarning, match=r"\+y is up in the picture instead"):
        p = vrender.render(scene, eye=(0, 0, 30), target=(0, 0, 0), size=(200, 200))
    north, south = centroid(p.face_id, 0), centroid(p.face_id, 1)
    assert north[1] < south[1]          # north is up in the picture
    assert north[0] < south[0]          # and west (-x) is to the left
    with pytest.raises(RenderError, match="--up 0,0,1 is parallel"):
        vrender.render(scene, eye=(0, 0, 30), target=(0, 0, 0), up=(0, 0, 1))


def test_an_eye_inside_a_closed_mesh_warns_about_culling(capfdbinary, tmp_path):
    v, f = box((0, 0, 0), (4, 4, 4))
    cube = tmp_path / "cube.obj"
    cube.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in v)
                    + "".join("f " + " ".join(str(i + 1) for i in q) + "\n" for q in f))
    # the cube is written +z up, as the eye is given
    code, _, err = run(capfdbinary, cube, "--eye", "2,2,2", "--target", "0,2,2", "--fov", "60",
                       "--up-axis", "+z", "-o", tmp_path / "in.png")
    assert code == 0
    assert "render: warning:" in err and "--no-cull" in err
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = vrender.render(vrender.load(cube), eye=(2, 2, 2), target=(0, 2, 2), fov=60,
                           cull=False, size=(40, 40), up_axis="+z")
    assert (p.face_id >= 0).all()


# ---- inputs are never overwritten -----------------------------------------------------------

def test_an_output_that_is_the_scene_file_is_refused(capfdbinary, tmp_path, models):
    glb = tmp_path / "d2.glb"
    glb.write_bytes((models / "khronos-box" / "Box.glb").read_bytes())
    before = glb.read_bytes()
    code, _, err = run(capfdbinary, glb, "-o", glb, "--format", "png")
    assert code == 2 and "is the scene file" in err and "refusing to overwrite" in err
    (tmp_path / "link.png").symlink_to(glb)
    os.link(glb, tmp_path / "hard.png")
    for other in ("link.png", "hard.png"):
        code, _, err = run(capfdbinary, glb, "-o", tmp_path / other)
        assert code == 2 and "is the scene file" in err, err
    assert glb.read_bytes() == before


def test_an_output_that_is_a_material_library_texture_or_view_file_is_refused(
        capfdbinary, tmp_path):
    from PIL import Image

    Image.new("RGB", (4, 4), (200, 10, 10)).save(tmp_path / "t.png")
    (tmp_path / "m.mtl").write_text("newmtl m\nKd 1 1 1\nmap_Kd t.png\n")
    obj = tmp_path / "q.obj"
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                   "vt 0 1\nusemtl m\nf 1/1 2/2 3/3 4/4\n")
    view = tmp_path / "v.toml"
    view.write_text("base = 'orthoz'\n")
    saved = {p: p.read_bytes() for p in (tmp_path / "t.png", tmp_path / "m.mtl", view)}
    for target, extra, needle in ((tmp_path / "t.png", [], "a file the scene reads"),
                                  (tmp_path / "m.mtl", ["--format", "png"],
                                   "a file the scene reads"),
                                  (view, ["--format", "png", "--view-file", view],
                                   "the view file")):
        code, _, err = run(capfdbinary, obj, *extra, "-o", target)
        assert code == 2 and needle in err, err
    assert {p: p.read_bytes() for p in saved} == saved
    # a different file of the same name elsewhere is fine
    code, _, err = run(capfdbinary, obj, "-o", tmp_path / "out.png")
    assert code == 0, err


def test_api_options_are_checked_the_same_way():
    with pytest.raises(OptionError, match="--target belongs to the camera form"):
        vrender.options(target=(1, 2, 3))
