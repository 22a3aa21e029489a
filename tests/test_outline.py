"""Outlines (--edges): creases, boundaries and silhouettes from the visibility buffer, for
every backend."""
from __future__ import annotations

import numpy as np
import pytest

from vrender.renderer.pipeline import RenderOptions, render
from vrender.scenes import build

from scenes_for_tests import box, scene_from, uv_sphere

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
