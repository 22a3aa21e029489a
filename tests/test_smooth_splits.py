"""Polygons that clipping or a backend cuts shade as the whole polygon would (SPEC §6):
Gouraud's pieces interpolate the original vertices' lit colours and never light a cut
vertex on their own; Phong's interpolate the original normals; a cell of more than three
corners is cut as the fan the rasteriser draws it by. So BSP and depth-sort give the
z-buffer's smooth pictures, up to the ties tests/ties.py classifies."""
from __future__ import annotations

import numpy as np
import pytest

import ties
from scenes_for_tests import uv_sphere
from vrender.renderer.model.batch import from_scene
from vrender.renderer.jobs.compare import compare_pictures
from vrender.renderer.hsr.bsp import BSPTree
from vrender.renderer.load import load_scene
from vrender.renderer.options import render_options
from vrender.renderer.pipeline import render
from vrender.renderer.model.scene import Material, make_scene
from vrender.scenes import build

MODELS = {"Suzanne": "khronos-suzanne/Suzanne.gltf", "Duck": "khronos-duck/Duck.glb",
          "spider": "assimp-spider/spider.obj"}


def assert_the_zbuffer_s_picture(scene, **options):
    """Each object-space backend's picture against the z-buffer's as ``render diff`` compares
    them (the goldens' tolerance), the pixels where another face is seen excluded when
    ties.py classifies them as ties (and none may be wrong). Returns the BSP splits."""
    z = render(scene, render_options(hsr="zbuffer", **options))
    splits = 0
    for hsr in ("bsp", "depthsort"):
        picture = render(scene, render_options(hsr=hsr, **options))
        other = picture.face_id != z.face_id
        if other.any():
            found = ties.differences(scene, render_options(hsr=hsr, **options), picture)
            assert found["wrong"] == 0, (hsr, options, found)
            assert found["pixels"] <= 40, (hsr, options, found)
        shown = picture.rgba.copy()
        shown[other] = z.rgba[other]
        c = compare_pictures(z.rgba, shown)
        # within the goldens' tolerance; and no wrong side or colour anywhere: a texture's
        # level of detail, chosen per raster triangle, may move a few pixels by a few levels
        assert c.equal and c.worst <= 8, (hsr, options, c.summary())
        if hsr == "bsp":
            splits = picture.stats["bsp"]["splits"]
    return splits


@pytest.mark.parametrize("model", sorted(MODELS))
def test_bsp_and_depth_sort_shade_as_the_zbuffer_does(models, model):
    """Suzanne with --shading gouraud --hsr bsp was 1.8 % bad with highlight wedges where
    triangles were split (largest difference 64 in isometric), the Duck and the spider
    0.7-0.8 %; now no pixel differs by more than the channel tolerance."""
    scene = load_scene(str(models / MODELS[model]))
    splits = 0
    for view in ("isometric", "twopoints"):
        for shading in ("gouraud", "phong"):
            splits += assert_the_zbuffer_s_picture(scene, view=view, shading=shading,
                                                   size=(400, 300))
    assert splits > 0  # the trees did cut polygons


def test_the_pieces_of_quads_shade_as_the_quads():
    """The torus's quads, cut by the BSP planes: pieces fanned on their own would bend the
    Gouraud colours and the Phong normals along other diagonals (with the cut vertices lit
    again as well, Gouraud was 1.2 % bad, up to 45 levels)."""
    torus = build("torus")
    for shading in ("gouraud", "phong"):
        assert assert_the_zbuffer_s_picture(torus, view="isometric", shading=shading,
                                            size=(400, 300)) > 0


def test_clipped_pieces_shade_as_the_whole_polygon():
    """A shiny sphere of quads under a point light, cut by the front plane: where both
    pictures show the same face, the clipped one has the unclipped one's colours (755
    pixels were off by up to 15 levels in Gouraud, for every backend)."""
    v, faces = uv_sphere(8, 16)
    start = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
    shiny = Material(name="shiny", diffuse=(0.6, 0.2, 0.2), specular=(1, 1, 1),
                     shininess=0.3)
    ball = make_scene("ball", v, start, np.concatenate(faces), None, (shiny,),
                      vertex_normals=v / np.linalg.norm(v, axis=1, keepdims=True))
    for shading in ("gouraud", "phong"):
        for hsr in ("zbuffer", "bsp", "depthsort"):
            o = dict(view="isometric", shading=shading, size=(400, 300), frame="window",
                     window=(-1.5, -1.5, 1.5, 1.5), hsr=hsr,
                     lights=("point location=2,1,3",))
            whole = render(ball, render_options(**o))
            cut = render(ball, render_options(clip="front", front=0.5, **o))
            assert cut.stats["clip"]["clipped"] > 20
            same = (whole.face_id == cut.face_id) & (whole.face_id >= 0)
            assert same.sum() > 5000
            delta = np.abs(whole.rgba.astype(int) - cut.rgba.astype(int)).max(axis=2)
            assert delta[same].max() <= 1, (shading, hsr)


def test_the_tree_carries_values_to_its_vertices_as_its_splits_made_them():
    """``BSPTree.carry`` of the batch's positions and attributes gives the tree's own
    positions and attributes: every vertex a split or a seam made is accounted for."""
    rng = np.random.default_rng(3)
    n = 300
    corners = (rng.uniform(-1, 1, (n, 1, 3)) + 0.5 * rng.normal(size=(n, 3, 3))).reshape(-1, 3)
    soup = make_scene("soup", corners, np.arange(0, 3 * n + 1, 3), np.arange(3 * n))
    attr = rng.normal(size=(soup.n_vertices, 2))
    tree = BSPTree.build(from_scene(soup, attr, ("p", "q")), seed=1)
    assert tree.stats["splits"] > 100 and tree.stats["t_junctions"] > 0
    np.testing.assert_allclose(tree.carry(attr), tree.polys.attr, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tree.carry(soup.positions), tree.polys.xyzw[:, :3], rtol=0,
                               atol=1e-12)
