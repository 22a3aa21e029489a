"""The per-vertex columns a render's shading needs (renderer/shading/attributes.py).

Flat shading needs none (a texture needs its coordinates); Gouraud and Phong need the
normals, the colours where the scene gives them per vertex, and the texture coordinates,
carried as named batch columns so that clipping and the splits interpolate them. Without
texture coordinates a textured part gets VRML97's default mapping over its bounding box
(§10.7.6: s along the longest side from 0 to 1, t along the second longest).
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrender.renderer.model.scene import Material, Texture, make_scene
from vrender.renderer.shading import attributes

from scene_features import checker
from scenes_for_tests import box


def two_boxes(materials, face_material, **extra):
    """Two boxes in two parts: (0, 0, 0)-(1, 2, 4) and (5, 0, 0)-(6, 1, 1)."""
    v0, f0 = box((0, 0, 0), (1, 2, 4))
    v1, f1 = box((5, 0, 0), (6, 1, 1))
    v = np.vstack([v0, v1])
    faces = np.vstack([f0, f1 + 8])
    return make_scene("two", v, np.arange(0, 4 * 12 + 1, 4), faces.ravel(), face_material,
                      materials, part_start=np.array([0, 6, 12]), part_names=("a", "b"),
                      **extra)


PLAIN = Material(name="plain", diffuse=(0.2, 0.4, 0.6))


@given(st.integers(1, 6))
@settings(max_examples=6, deadline=None)
def test_the_texture_coordinate_columns_are_u_v_then_numbered_pairs(n_sets):
    names = attributes.uv_columns(n_sets)
    assert names[:2] == ("u", "v") and len(names) == 2 * n_sets == len(set(names))
    assert names[2:] == tuple(f"{a}{k}" for k in range(1, n_sets) for a in "uv")


def test_flat_shading_without_a_texture_carries_no_column():
    scene = two_boxes((PLAIN,), None)
    mesh, attr, names = attributes.layout(scene, smooth=False, lit_per_vertex=False,
                                          crease=None, textured=False)
    assert names == () and attr.shape == (len(mesh.positions), 0)


@pytest.mark.parametrize("rgb_only", [True, False])
def test_smooth_shading_carries_unit_normals_and_the_vertex_colours_with_an_alpha(rgb_only):
    rng = np.random.default_rng(1)
    colours = rng.uniform(0, 1, (16, 3 if rgb_only else 4)).astype(np.float32)
    scene = two_boxes((PLAIN,), None, vertex_colors=colours)
    mesh, attr, names = attributes.layout(scene, smooth=True, lit_per_vertex=True,
                                          crease=None, textured=False)
    assert names == attributes.NORMAL_COLUMNS + attributes.COLOUR_COLUMNS
    assert attr.shape == (len(mesh.positions), 7) and attr.dtype == np.float64
    assert np.allclose(np.linalg.norm(attr[:, :3], axis=1), 1.0)
    # each vertex keeps the colour of the scene vertex it stands for; RGB gets alpha 1
    source = np.arange(16) if mesh.source is None else mesh.source
    expected = colours[source].astype(np.float64)
    if rgb_only:
        expected = np.column_stack([expected, np.ones(len(expected))])
    assert np.allclose(attr[:, 3:], expected, atol=1e-7)
    # the vertices carry the scene's polygons: every corner is at its scene vertex
    assert np.array_equal(mesh.positions[mesh.poly_vert], scene.positions[scene.poly_vert])


def test_a_layout_is_made_once_per_scene_and_options():
    scene = two_boxes((PLAIN,), None)
    first = attributes.layout(scene, True, False, None, False)
    assert attributes.layout(scene, True, False, None, False) is first
    assert attributes.layout(scene, False, False, None, False) is not first


def test_a_texture_shared_by_two_materials_is_packed_once():
    tex = Texture(image=checker(n=4))
    other = Texture(image=checker(n=8))
    mats = (Material(name="a", texture=tex), PLAIN, Material(name="b", texture=tex),
            Material(name="c", emissive_texture=other))
    scene = two_boxes(mats, np.array([0, 0, 1, 1, 2, 2, 3, 3, 1, 1, 1, 1]))
    atlas, index = attributes.scene_textures(scene)
    assert len(atlas) == 2
    assert index.tolist() == [[0, -1], [-1, -1], [0, -1], [-1, 1]]
    # faces of materials 0, 2 (base colour) and 3 (emissive) are textured, of 1 not
    assert attributes.textured_faces(scene).tolist() == [True] * 2 + [False] * 2 + \
        [True] * 4 + [False] * 4
    assert attributes.scene_textures(two_boxes((PLAIN,), None))[0] is None


def test_a_textured_part_without_coordinates_gets_the_default_mapping_of_its_box():
    """Part a (1 x 2 x 4, textured): s runs along z (the longest side) from 0 to 1, t along
    y from 0 to 2 / 4; part b, untextured, gets none."""
    mats = (Material(name="t", texture=Texture(image=checker(n=4))), PLAIN)
    scene = two_boxes(mats, np.repeat([0, 1], 6))
    uv = attributes.texture_coordinates(scene)
    p = scene.positions
    assert uv.shape == (16, 2)
    assert np.allclose(uv[:8, 0], p[:8, 2] / 4.0) and np.allclose(uv[:8, 1], p[:8, 1] / 4.0)
    assert uv[:8, 0].min() == 0.0 and uv[:8, 0].max() == 1.0
    assert np.all(uv[8:] == 0.0)
    # the coordinates travel as the u, v columns of a textured layout
    mesh, attr, names = attributes.layout(scene, smooth=False, lit_per_vertex=False,
                                          crease=None, textured=True)
    assert names == ("u", "v")
    source = np.arange(16) if mesh.source is None else mesh.source
    assert np.array_equal(attr, uv[source])


def test_the_scenes_own_coordinates_are_kept_and_widened_to_the_sets_the_textures_read():
    mats = (Material(name="t", texture=Texture(image=checker(n=4), uv_set=1)),)
    uv = np.random.default_rng(2).uniform(-1, 2, (16, 2))
    scene = two_boxes(mats, None, uv=uv)
    got = attributes.texture_coordinates(scene)
    # set 1 is read, the scene has only set 0: set 1 is zeros, never an index past the end
    assert got.shape == (16, 4)
    assert np.array_equal(got[:, :2], uv) and np.all(got[:, 2:] == 0.0)
