"""The vector picture (renderer/export/vector.py): what SVG, PDF and SWF draw, coloured by the
shading stage (§10.3.4, Script 10.3.7, Script 10.8.7)."""
import warnings

import numpy as np
import pytest

from scenes_for_tests import box, scene_from
from vrender.renderer import pipeline
from vrender.renderer.shading import shade
from vrender.renderer.errors import RenderError
from vrender.renderer.hsr.fragments import Fragments
from vrender.renderer.load import load_scene
from vrender.renderer.options import render_options
from vrender.renderer.model.scene import Material, Texture, make_scene
from vrender.renderer.export.vector import ApproximationWarning, from_fragments

SIZE = (320, 240)


def picture(scene, **options):
    return pipeline.vector_picture(scene, render_options(format="svg", size=SIZE, **options))


def work_of(scene, **options):
    o = render_options(format="svg", size=SIZE, **options)
    return pipeline.prepare(scene, o)


@pytest.fixture(scope="module")
def house():
    return load_scene("house")


def test_fragment_paths_are_the_visible_fragments_one_path_per_face_and_colour(house):
    pic = picture(house, view="isometric")
    frags = pipeline.fragments(house, render_options(format="svg", size=SIZE))
    keys = set(zip(pic.face.tolist(), map(tuple, pic.rgba8().tolist())))
    assert len(keys) == pic.n_paths
    assert set(pic.face.tolist()) == set(frags.face.tolist())
    # merging keeps the covered area (the fragments are disjoint)
    assert pic.ring_areas().sum() == pytest.approx(frags.areas().sum(), rel=1e-6)
    assert not pic.painter


def test_adjacent_fragments_of_one_face_and_colour_merge_without_their_cut():
    """Two squares side by side from one face: one path, the two rings filled together (the
    cut is not seen); with a line option too, since the lines are the drawing's edges, not
    the paths' strokes."""
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * 50 + 10
    xy = np.concatenate([sq, sq + [50, 0], sq + [0, 120]])
    frags = Fragments(xy=xy, z=np.zeros(12), attr=np.zeros((12, 0)),
                      ring_start=np.array([0, 4, 8, 12]), frag_start=np.array([0, 1, 2, 3]),
                      face=np.array([7, 7, 7]), source=np.arange(3), space="device")
    red, blue = [1.0, 0, 0, 1], [0, 0, 1.0, 1]
    for options in (render_options(format="svg"), render_options(format="svg", line_width=2)):
        pic = from_fragments(frags, np.array([red, red, blue]), 200, 200, options, {})
        assert pic.n_paths == 2 and len(pic.rings(int(np.argmax(pic.rgba[:, 0])))) == 2
        assert pic.stroke is None
        assert sorted(pic.ring_areas().tolist()) == pytest.approx([2500.0] * 3)


def test_flat_colours_are_the_shading_stages_colours_of_each_face(house):
    work = work_of(house)
    expected = shade.light_faces(pipeline.face_table(house), work.lighting)
    for vector in ("fragments", "painter"):
        pic = picture(house, vector=vector)
        assert np.allclose(pic.rgba[:, :3], expected[pic.face], atol=1e-6)
        assert np.all(pic.rgba[:, 3] == 1.0)


def test_fill_replaces_every_colour_and_keeps_its_alpha(house):
    pic = picture(house, vector="painter", fill="0,1,1,0.5")
    assert np.all(pic.rgba == [0.0, 1.0, 1.0, 0.5])


def test_painter_paths_are_the_ordered_polygons_back_to_front(house):
    pic = picture(house, vector="painter")
    work = pipeline.ordered(house, render_options(format="svg", size=SIZE, vector="painter"))
    assert pic.painter
    assert pic.face.tolist() == work.polys.face.tolist()
    # every ring turned to a positive area: the fill side is the same for all
    assert np.all(pic.ring_areas() > 0)


def test_material_transparency_is_the_fill_alpha_and_asks_for_the_painter():
    v, f = box()
    scene = scene_from(v, f, colours=[(1, 0, 0)] * 6)
    glass = scene.replace(materials=(Material(diffuse=(1, 0, 0), transparency=0.25),))
    pic = picture(glass)
    assert pic.painter
    assert np.allclose(pic.rgba[:, 3], 0.75)
    with pytest.raises(RenderError, match="translucent materials need --vector painter"):
        picture(glass, vector="fragments")


def test_fragments_draw_the_edges_as_the_picture_does_and_the_painter_strokes(house):
    # flat shading: the visible edges by default, in the line options' style
    (lines,) = picture(house).lines
    assert lines.rgba == (0.0, 0.0, 0.0, 1.0) and lines.width == 1.0 and lines.n_lines > 20
    assert picture(house, edges=False).lines == ()
    (red,) = picture(house, line_color="red", line_width=3).lines
    assert red.rgba == (1.0, 0.0, 0.0, 1.0) and red.width == 3.0
    assert picture(house).stroke is None
    # the painter strokes every polygon when a line option is given (Script 10.8.7)
    assert picture(house, vector="painter").stroke is None
    assert picture(house, vector="painter", line_width=3).stroke == (0.0, 0.0, 0.0, 1.0)
    red = picture(house, vector="painter", line_color="red")
    assert red.stroke == (1.0, 0.0, 0.0, 1.0) and red.stroke_width == 1.0 and not red.lines


def test_gouraud_is_one_colour_per_path_the_mean_of_its_vertices_and_says_so():
    v, f = box()
    colours = np.zeros((8, 4), np.float32)
    colours[:, 3] = 1
    colours[:4, 0] = 1.0     # the bottom four vertices red, the top four black
    scene = scene_from(v, f, vertex_colors=colours)
    with pytest.warns(ApproximationWarning, match="Gouraud"):
        pic = picture(scene, view="orthox", vector="painter", cull=False)
    work = work_of(scene, view="orthox", vector="painter", cull=False)
    assert work.shading.value == "gouraud"
    # the side faces have two red vertices of four: half the lit red of their bottom edge
    sides = [i for i in range(pic.n_paths) if pic.face[i] in (2, 3, 4, 5)]
    assert sides and all(pic.rgba[i, 1] == 0 and 0 < pic.rgba[i, 0] < 1 for i in sides)


def test_a_see_through_texture_is_drawn_in_its_mean_colour_and_says_so():
    v, f = box()
    tex = Texture(image=np.zeros((2, 2, 4), np.uint8))
    scene = scene_from(v, f).replace(materials=(Material(diffuse=(0.2, 0.4, 0.6), texture=tex),))
    with pytest.warns(ApproximationWarning, match="textures"):
        picture(scene)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        picture(scene, vector="painter", fill="red")   # one fill: nothing approximated


def test_picture_is_the_size_asked_for(house):
    pic = picture(house)
    assert (pic.width, pic.height) == SIZE
    assert pic.xy[:, 0].min() >= 0 and pic.xy[:, 0].max() <= SIZE[0]
    assert pic.xy[:, 1].min() >= 0 and pic.xy[:, 1].max() <= SIZE[1]


def test_a_scene_built_from_arrays_draws_the_same_as_the_built_in(house):
    again = make_scene("house", house.positions, house.poly_start, house.poly_vert,
                       house.face_material, house.materials)
    a, b = picture(house), picture(again)
    assert np.array_equal(a.xy, b.xy) and np.array_equal(a.rgba, b.rgba)
