"""A face of the scene as its source gives it (an OBJ face, a glTF triangle, a built-in's
MKPOL cell): flat shading lights it once, at its area centroid, whatever convex cells a
loader cut it into and whatever pieces a backend cuts those into (SPEC §6); `render info`
counts it (renderer/model/source_faces.py, Scene.face_polygon)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import naive
from vrender.cli.main import main
from vrender.renderer import pipeline
from vrender.renderer.model import operations, source_faces
from vrender.renderer.errors import SceneError
from vrender.renderer.load import load_scene
from vrender.renderer.load.polygons import make_cells
from vrender.renderer.options import render_options
from vrender.renderer.pipeline import render, vector_picture
from vrender.renderer.model.scene import make_scene

#: one planar L-shaped face, concave: the loader cuts it into four triangles
L_FACE = ("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n"
          "f 1 2 3 4 5 6\n")
LIGHTS = {"point": "point location=3,-3,4",
          "spot": "spot location=1,1,3 direction=0,0,-1 cutOffAngle=60deg beamWidth=10deg"}
README_LIGHTS = ("point location=7,5,12 color=red",
                 "spot location=7,5,20 direction=0,0,-1 cutOffAngle=30deg")


@pytest.fixture(scope="module")
def l_face(tmp_path_factory):
    path = tmp_path_factory.mktemp("l") / "l.obj"
    path.write_text(L_FACE)
    return load_scene(str(path))


def tones(rgba, where) -> int:
    return len(np.unique(rgba[where][:, :3], axis=0))


def test_the_l_face_is_one_face_of_four_cells(l_face):
    assert l_face.n_faces == 4 and l_face.n_polygons() == 1
    assert list(l_face.face_polygon) == [0, 0, 0, 0]


@pytest.mark.parametrize("light", sorted(LIGHTS))
@pytest.mark.parametrize("hsr", ["zbuffer", "depthsort", "bsp"])
def test_a_flat_face_is_one_tone_under_a_point_or_spot_light(l_face, hsr, light):
    """Four tones before, one per triangle of its triangulation; the outlines do not draw
    the triangulation either."""
    o = dict(hsr=hsr, lights=(LIGHTS[light],), size=(400, 300), up_axis="+z")
    r = render(l_face, render_options(edges=False, **o))
    assert r.stats["shading"] == "flat"
    covered = r.face_id >= 0
    assert covered.sum() > 20000 and tones(r.rgba, covered) == 1
    drawn = render(l_face, render_options(line_color="magenta", **o))
    line = (drawn.rgba[..., :3] == (255, 0, 255)).all(axis=2)
    inner = covered.copy()
    for axis in (0, 1):
        for shift in (1, -1):
            inner &= np.roll(covered, shift, axis)
    assert line.any() and not line[inner].any()


@pytest.mark.parametrize("light", sorted(LIGHTS))
@pytest.mark.parametrize("hsr", ["depthsort", "bsp"])
def test_a_flat_face_is_one_colour_in_the_vector_picture(l_face, hsr, light):
    picture = vector_picture(l_face, render_options(hsr=hsr, lights=(LIGHTS[light],),
                                                    format="svg", up_axis="+z"))
    assert picture.n_paths >= 1 and len(np.unique(picture.rgba8(), axis=0)) == 1


@pytest.mark.parametrize("hsr", ["zbuffer", "depthsort", "bsp"])
def test_the_house_shows_one_tone_per_face_under_the_readme_lights(hsr):
    """Every MKPOL cell of the house (its plain back wall is one) one tone in every view of
    three kinds, under the README's red point light and spot light, each and together.
    (Held on main too: each cell was already lit once; its centre is now the area
    centroid, the same point for its rectangles.)"""
    house = load_scene("house")
    for view in ("isometric", "twopoints", "cabinet"):
        for lights in (README_LIGHTS, README_LIGHTS[:1], README_LIGHTS[1:]):
            r = render(house, render_options(hsr=hsr, view=view, lights=lights, edges=False,
                                             size=(400, 300)))
            fid = r.face_id
            for f in np.unique(fid[fid >= 0]):
                assert tones(r.rgba, fid == f) == 1, (view, lights, int(f))


def test_the_cells_are_lit_at_the_face_area_centroid_with_its_normal(l_face):
    """The L's area centroid (5/6, 5/6, 0), not any triangle's centre nor the mean of its
    six corners (2/3, 1)."""
    np.testing.assert_allclose(source_faces.lit_points(l_face), [[5 / 6, 5 / 6, 0]] * 4,
                               atol=1e-15)
    np.testing.assert_array_equal(source_faces.lit_normals(l_face), [[0, 0, 1]] * 4)
    table = pipeline.face_table(l_face)
    assert (table.normal == table.normal[0]).all()


def star_polygon(draw):
    """A star-shaped simple polygon of 4-12 corners about the origin (concave in general)
    in a random plane: (n, 3) points."""
    n = draw(st.integers(4, 12))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    angle = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    radius = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    flat = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), np.zeros(n)])
    a, b = draw(st.floats(0, math.pi)), draw(st.floats(0, 2 * math.pi))
    tilt = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    turn = np.array([[math.cos(b), -math.sin(b), 0], [math.sin(b), math.cos(b), 0], [0, 0, 1]])
    shift = np.array(draw(st.lists(st.floats(-100, 100), min_size=3, max_size=3)))
    return flat, flat @ tilt.T @ turn.T + shift, tilt, turn, shift


@settings(max_examples=naive.examples(60), deadline=None)
@given(st.data())
def test_the_area_centroid_of_a_face_cut_into_triangles_is_the_polygon_s(data):
    """The kernel's centroid and normal of an ear-clipped polygon against the shoelace
    formulas of the polygon itself, in its own plane."""
    flat, points, tilt, turn, shift = star_polygon(data.draw)
    n = len(points)
    start, vert, owner, _ = make_cells(points, np.array([0, n]), np.arange(n))
    scene = make_scene("star", points, start, vert, face_polygon=owner)
    x, y = flat[:, 0], flat[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cross.sum() / 2
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * area)
    cy = ((y + np.roll(y, -1)) * cross).sum() / (6 * area)
    expected = np.array([cx, cy, 0.0]) @ tilt.T @ turn.T + shift
    got = source_faces.lit_points(scene)
    np.testing.assert_allclose(got, np.tile(expected, (scene.n_faces, 1)), atol=1e-9)
    normal = np.array([0.0, 0.0, 1.0]) @ tilt.T @ turn.T
    np.testing.assert_allclose(source_faces.lit_normals(scene),
                               np.tile(normal, (scene.n_faces, 1)), atol=1e-12)


def test_the_map_is_kept_through_the_scene_operations(l_face, tmp_path):
    """Turned, selected, exploded and cut, the cells still know their face: the section
    x <= 1.5 cuts the L into more cells, all of it still one face and one tone."""
    turned = operations.apply(l_face, render_options(up_axis="+y"))
    assert turned.n_polygons() == 1 and turned.n_faces == 4
    cut = operations.apply(l_face, render_options(up_axis="+z", section=(1, 0, 0, -1.5)))
    assert cut.n_polygons() == 1 and list(cut.face_polygon) == [0] * cut.n_faces
    r = render(l_face, render_options(up_axis="+z", section=(1, 0, 0, -1.5), edges=False,
                                      lights=(LIGHTS["point"],)))
    assert tones(r.rgba, r.face_id >= 0) == 1
    # --explode-parts polygons moves a face whole, not its triangles apart
    apart = operations.apply(l_face, render_options(up_axis="+z", explode=(2, 2, 2),
                                                    explode_parts="polygons"))
    shift = apart.positions[apart.poly_vert] - l_face.positions[l_face.poly_vert]
    assert np.allclose(shift, shift[0]) and np.abs(shift[0]).max() > 0.5
    two = tmp_path / "two.obj"
    two.write_text(L_FACE + "o square\nv 5 0 0\nv 6 0 0\nv 6 1 0\nv 5 1 0\nf 7 8 9 10\n")
    scene = load_scene(str(two))
    assert scene.n_polygons() == 2 and list(scene.face_polygon) == [0, 0, 0, 0, 1]
    only = operations.apply(scene, render_options(up_axis="+z", only=("square",)))
    assert only.n_faces == 1 and only.face_polygon is None


def test_make_scene_checks_the_map_and_keeps_it_for_the_cells_it_keeps():
    points = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]], float)
    start = np.array([0, 3, 6, 9])
    vert = np.array([0, 1, 2, 0, 2, 3, 1, 4, 1])  # the last cell is degenerate
    with pytest.raises(SceneError, match="number the runs"):
        make_scene("bad", points, start, vert, face_polygon=[0, 2, 2])
    with pytest.raises(SceneError, match="shape"):
        make_scene("bad", points, start, vert, face_polygon=[0, 0])
    with pytest.warns(UserWarning, match="degenerate"):
        scene = make_scene("square", points, start, vert, face_polygon=[0, 0, 1])
    assert scene.n_faces == 2 and list(scene.face_polygon) == [0, 0]
    # a map that makes every cell its own face is not kept
    assert make_scene("cells", points, start[:3], vert[:6],
                      face_polygon=[0, 1]).face_polygon is None


def info_of(capfdbinary, *args):
    code = main(["info", *map(str, args)])
    out, _ = capfdbinary.readouterr()
    assert code == 0
    return out.decode()


def test_render_info_counts_the_faces_of_the_file_as_written(capfdbinary, models):
    """spot's 2,928 quads stay 2,928 quads (2,926 of them are twisted and cut into two
    triangles each); the concave 66-gon stays one face of 64 triangles."""
    spot = models / "spot/spot_quadrangulated.obj"
    info = json.loads(info_of(capfdbinary, spot, "--json"))
    assert info["faces"] == 2928 and info["polygons"] == {"4": 2928}
    assert info["cells"] == 5854 and info["cell_polygons"] == {"3": 5852, "4": 2}
    assert info["faces_cut"] == 2926 and info["parts"][0]["faces"] == 2928
    assert info["materials"][0]["faces"] == 2928
    text = info_of(capfdbinary, spot)
    assert "faces      2,928 (2,928 quads)" in text
    assert "cells      5,854 convex (5,852 triangles, 2 quads)" in text
    concave = models / "assimp-concave-polygon/concave_polygon.obj"
    info = json.loads(info_of(capfdbinary, concave, "--json"))
    assert info["faces"] == 1 and info["polygons"] == {"66": 1} and info["cells"] == 64
    assert "faces      1 (1 66-gon)" in info_of(capfdbinary, concave)
    # a scene whose faces are its cells says nothing more
    house = info_of(capfdbinary, "house")
    assert "faces      161 (158 quads, 1 5-gon, 2 6-gons)" in house and "cells" not in house
