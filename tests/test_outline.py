"""Outlines (--edges): creases, boundaries and silhouettes from the visibility buffer, for
every backend."""
from __future__ import annotations

import numpy as np
import pytest

from vrender.renderer.load import load_scene
from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import make_scene
from vrender.scenes import build

from scenes_for_tests import (box, icosphere, scene_from, tessellated_box, uv_sphere,
                              write_binary_ply)

BLACK = (0, 0, 0)


def lines(rgba, colour=(255, 0, 255)):
    return (rgba[..., :3] == colour).all(axis=2)


def test_the_default_house_shows_every_wall_edge():
    """render house: flat shading draws the outlines by default; each wall corner, window
    and door boundary of the isometric view lies on a line."""
    house = build("house")
    r = render(house, RenderOptions(size=(400, 300), line_color="magenta"))
    off = render(house, RenderOptions(size=(400, 300), edges=False))
    on = lines(r.rgba)
    assert on.sum() > 1500 and not lines(off.rgba).any()
    # every pixel where the picture passes to another face that is not in the same plane
    # (a wall corner, a window or door jamb, the ground behind a wall) is within a pixel
    # of a line
    fid = off.face_id
    normal = np.vstack([house.unit_normals(), [0, 0, 0]])[fid]  # background: no normal
    change = np.zeros_like(on)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(None, -1), slice(1, None)
        a, b = tuple(a), tuple(b)
        bent = np.abs((normal[a] * normal[b]).sum(axis=2)) < 0.999
        change[a] |= (fid[a] != fid[b]) & bent & (fid[a] >= 0)
    near = on.copy()
    near[1:] |= on[:-1]; near[:-1] |= on[1:]; near[:, 1:] |= on[:, :-1]; near[:, :-1] |= on[:, 1:]
    assert change.sum() > 1000
    assert near[change].mean() > 0.98


def test_coplanar_neighbours_are_not_outlined():
    """The ground's 140 squares are one plane: no line between them."""
    house = build("house")
    r = render(house, RenderOptions(view="orthoz", size=(280, 200), line_color="magenta"))
    ground = house.part_start[house.part_names.index("ground")]
    inner = r.face_id >= ground
    inner[:3] = inner[-3:] = False
    inner[:, :3] = inner[:, -3:] = False
    on = lines(r.rgba)
    # the walls are seen edge-on from above: only they and the outer border carry lines
    assert on[inner].mean() < 0.02


@pytest.mark.parametrize("hsr", ["zbuffer", "bsp", "depthsort"])
def test_every_backend_draws_the_same_outlines(hsr):
    v, f = box()
    cube = scene_from(v, f)
    ref = render(cube, RenderOptions(view="isometric", size=(160, 160), edges=True,
                                     line_color="magenta")).rgba
    got = render(cube, RenderOptions(view="isometric", size=(160, 160), edges=True,
                                     hsr=hsr, line_color="magenta")).rgba
    assert (lines(ref) != lines(got)).mean() < 0.002


def test_silhouettes_of_a_smooth_sphere_without_its_inner_edges():
    v, f = uv_sphere(24, 48)
    r = render(scene_from(v, f), RenderOptions(view="isometric", size=(200, 200), crease=45,
                                               edges=True, line_color="magenta"))
    on = lines(r.rgba)
    covered = r.face_id >= 0
    rim = covered & ~(np.roll(covered, 2, 0) & np.roll(covered, -2, 0)
                      & np.roll(covered, 2, 1) & np.roll(covered, -2, 1))
    assert on[rim].mean() > 0.4 and on[covered & ~rim].mean() < 0.005


def test_line_width_and_antialiasing():
    v, f = box()
    cube = scene_from(v, f)
    thin = render(cube, RenderOptions(view="isometric", size=(160, 160), edges=True,
                                      line_color="magenta"))
    thick = render(cube, RenderOptions(view="isometric", size=(160, 160), edges=True,
                                       line_width=3, line_color="magenta"))
    assert 2.2 < lines(thick.rgba).sum() / lines(thin.rgba).sum() < 3.8
    smooth = render(cube, RenderOptions(view="isometric", size=(160, 160), edges=True,
                                        ssaa=4, line_color="black")).rgba
    # antialiased: lines come with partial coverage, grey levels between black and the face
    assert len(np.unique(smooth[..., 0])) > 20


def test_no_edges_for_smooth_shading_by_default():
    r = render(build("spheres"), RenderOptions(size=(160, 120), line_color="magenta"))
    assert not lines(r.rgba).any()


# ---- legible outlines whatever the triangle density ----------------------------------------

def rim_of(covered):
    """The covered pixels with an uncovered 4-neighbour (or on the picture's border)."""
    inner = covered.copy()
    inner[1:] &= covered[:-1]; inner[:-1] &= covered[1:]
    inner[:, 1:] &= covered[:, :-1]; inner[:, :-1] &= covered[:, 1:]
    return covered & ~inner


def near(on, steps=1):
    """``on`` grown by ``steps`` pixels (4-neighbourhood)."""
    out = on.copy()
    for _ in range(steps):
        grown = out.copy()
        grown[1:] |= out[:-1]; grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]; grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


@pytest.fixture(scope="module")
def icosphere_files(tmp_path_factory):
    """Icospheres of 327,680 and 1,310,720 triangles as binary PLY without normals, as a
    scan or a subdivided mesh is exported: flat shading, outlines on, by default."""
    folder = tmp_path_factory.mktemp("icospheres")
    files = {}
    for levels in (7, 8):
        v, f = icosphere(levels)
        files[len(f)] = folder / f"icosphere-{len(f)}.ply"
        write_binary_ply(files[len(f)], v, f)
    return files


@pytest.mark.parametrize("triangles", [327_680, 1_310_720])
def test_a_dense_sphere_is_drawn_by_its_silhouette_not_its_tessellation(icosphere_files,
                                                                        triangles):
    """The default picture of a smooth dense mesh: at most 5 % of its pixels in lines (38 %
    before, for 1.3M triangles: moire and a solid black rim), and the silhouette drawn."""
    scene = load_scene(str(icosphere_files[triangles]))
    assert scene.n_faces == triangles and scene.vertex_normals is None
    r = render(scene, RenderOptions(line_color="magenta"))
    assert r.stats["shading"] == "flat"
    model = r.face_id >= 0
    on = lines(r.rgba)
    assert on[model].mean() <= 0.05
    assert on[rim_of(model)].mean() > 0.95


def test_the_bunny_is_drawn_without_hatching(models):
    """The Stanford bunny's default picture (flat, outlines on): at most 5 % of its pixels
    in lines; at the goldens' 320x240, where a pixel holds two triangles, its silhouette is
    a larger share of a smaller picture (3 %), and the lines inside it stay under 5 %."""
    bunny = load_scene(str(models / "stanford-bunny/stanford-bunny.obj"))
    r = render(bunny, RenderOptions(line_color="magenta"))
    model = r.face_id >= 0
    on = lines(r.rgba)
    assert on[model].mean() <= 0.05
    assert on[rim_of(model)].mean() > 0.8
    r = render(bunny, RenderOptions(view="trimetric", size=(320, 240), line_color="magenta"))
    model = r.face_id >= 0
    on, rim = lines(r.rgba), rim_of(model)
    assert on[model & ~rim].mean() <= 0.05
    assert on[rim].mean() > 0.8


def test_a_dense_mesh_keeps_its_creases_and_its_occluding_contours():
    """Legible is not empty: a cube of 120,000 triangles shows its edges (a crease at the
    pixel scale between faces that share no vertex), and a dense sphere in front of another
    shows where it hides it (a gap at the pixel scale), with no line inside either."""
    v, f = tessellated_box(100)
    cube = make_scene("cube", v, None, f.reshape(-1))
    r = render(cube, RenderOptions(size=(400, 300), line_color="magenta"))
    on, fid = lines(r.rgba), r.face_id
    side = np.where(fid >= 0, fid // (2 * 100 * 100), -1)  # which of the six sides
    change = np.zeros_like(on)
    change[:, :-1] |= (side[:, :-1] != side[:, 1:]) & (side[:, :-1] >= 0)
    change[:-1] |= (side[:-1] != side[1:]) & (side[:-1] >= 0)
    assert change.sum() > 300 and near(on)[change].mean() > 0.98
    assert on[(side >= 0) & ~near(change | rim_of(side >= 0), 2)].mean() < 0.002

    v, f = icosphere(6)
    both = make_scene("two spheres", np.vstack([v, v * 0.8 + (0.9, 0.9, 0.9)]), None,
                      np.concatenate([f, f + len(v)]).reshape(-1))
    r = render(both, RenderOptions(size=(400, 300), line_color="magenta"))
    on, fid = lines(r.rgba), r.face_id
    sphere = np.where(fid >= 0, fid // len(f), -1)
    meet = np.zeros_like(on)
    seen = sphere >= 0
    meet[:, :-1] |= (sphere[:, :-1] != sphere[:, 1:]) & seen[:, :-1] & seen[:, 1:]
    meet[:-1] |= (sphere[:-1] != sphere[1:]) & seen[:-1] & seen[1:]
    assert meet.sum() > 100 and near(on)[meet].mean() > 0.98
    inside = seen & ~near(rim_of(seen) | meet, 2)
    assert on[inside].mean() < 0.002
