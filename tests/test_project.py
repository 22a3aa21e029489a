"""The perspective divide to NPC and the workstation transformation to the device
(renderer/stages/project.py, §10.3.2, SPEC §4).

NPC is clip space divided by w, with w kept in the last column for perspective-correct
interpolation; the device (DC3) is NPC's (x, y) in pixels, rows going down, NPC z as depth.
A fitted picture keeps its aspect ratio and is centred with the margin around it (PLaSM's
way); the view model's window goes onto the largest centred rectangle of its aspect (PHIGS).
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from vrender.renderer.model.batch import Polys
from vrender.renderer.stages import project

SETTINGS = settings(max_examples=80, deadline=None)


def batch(xyzw: np.ndarray, space: str) -> Polys:
    n = len(xyzw)
    return Polys(xyzw=xyzw, attr=np.zeros((n, 0)), start=np.array([0], np.int64),
                 vert=np.zeros(0, np.int64), face=np.zeros(0, np.int64), space=space)


clip_points = st.integers(1, 20).flatmap(lambda n: st.tuples(
    arrays(np.float64, (n, 3), elements=st.floats(-1e6, 1e6)),
    arrays(np.float64, (n,), elements=st.floats(1e-6, 1e6))))


@SETTINGS
@given(clip_points, st.booleans())
def test_the_divide_gives_x_y_z_over_w_and_keeps_w(points, in_place):
    xyz, w = points
    xyzw = np.c_[xyz, w]
    before = xyzw.copy()
    npc = project.to_npc(batch(xyzw, "clip"), in_place=in_place)
    assert npc.space == "npc"
    assert np.allclose(npc.xyzw[:, :3], before[:, :3] / before[:, 3:], rtol=1e-15, atol=0)
    assert np.array_equal(npc.xyzw[:, 3], before[:, 3])
    if in_place:
        assert npc.xyzw is xyzw  # the clip-space array itself, no new (V, 4) array
    else:
        assert np.array_equal(xyzw, before)  # the caller's batch is left as it was


def test_with_unit_w_in_place_the_divide_is_left_out():
    xyzw = np.array([[0.25, -0.5, 0.75, 1.0], [1.0, 1.0, 0.0, 1.0]])
    npc = project.to_npc(batch(xyzw, "clip"), in_place=True, unit_w=True)
    assert npc.space == "npc" and npc.xyzw is xyzw
    assert np.array_equal(npc.xyzw, [[0.25, -0.5, 0.75, 1.0], [1.0, 1.0, 0.0, 1.0]])


@pytest.mark.parametrize("space", ["world", "npc", "device"])
def test_only_clip_space_is_divided_and_only_npc_goes_to_the_device(space):
    with pytest.raises(AssertionError):
        project.to_npc(batch(np.ones((1, 4)), space))
    if space != "npc":
        with pytest.raises(AssertionError):
            project.to_device(batch(np.ones((1, 4)), space),
                              project.window_workstation(8, 8, 1.0))


sizes = st.integers(1, 2000)


@SETTINGS
@given(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
       st.tuples(st.floats(1e-3, 1e3), st.floats(1e-3, 1e3)), sizes, sizes,
       st.floats(0.0, 0.4))
def test_a_fitted_picture_fills_the_image_within_its_margin_centred_with_its_aspect(
        lo, span, width, height, margin):
    lo = np.array(lo)
    hi = lo + np.array(span)
    ws = project.fit_workstation(np.array([lo, hi]), width, height, margin)
    assert (ws.width, ws.height) == (width, height)
    assert ws.scale_x == ws.scale_y > 0  # one scale: the aspect ratio is kept
    corners = ws.apply(np.array([lo, hi]))
    # x grows to the right, y up (rows go down)
    assert corners[1, 0] > corners[0, 0] and corners[1, 1] < corners[0, 1]
    left, right = corners[0, 0], corners[1, 0]
    top, bottom = corners[1, 1], corners[0, 1]
    tol = 1e-9 * max(width, height)
    # centred
    assert (left + right) / 2 == pytest.approx(width / 2, abs=tol)
    assert (top + bottom) / 2 == pytest.approx(height / 2, abs=tol)
    # within the margin, and touching it on one side at least
    avail_w, avail_h = width * (1 - 2 * margin), height * (1 - 2 * margin)
    assert right - left <= avail_w + tol and bottom - top <= avail_h + tol
    assert (right - left == pytest.approx(avail_w, abs=tol)
            or bottom - top == pytest.approx(avail_h, abs=tol))


def test_a_fitted_picture_of_nothing_or_of_a_point_is_still_a_workstation():
    empty = project.fit_workstation(np.array([[np.inf] * 2, [-np.inf] * 2]), 40, 30, 0.05)
    assert empty == project.window_workstation(40, 30, 1.0)
    point = project.fit_workstation(np.array([[0.5, 0.5], [0.5, 0.5]]), 40, 30, 0.05)
    assert np.allclose(point.apply(np.array([0.5, 0.5])), [20.0, 15.0])
    assert np.isfinite([point.scale_x, point.scale_y]).all()


@SETTINGS
@given(sizes, sizes, st.floats(0.05, 20.0))
def test_the_window_goes_onto_the_largest_centred_rectangle_of_its_aspect(width, height,
                                                                          aspect):
    ws = project.window_workstation(width, height, aspect)
    # NPC's square [-1, 1]^2 onto a rectangle of the window's aspect
    (x0, y1), (x1, y0) = ws.apply(np.array([[-1.0, -1.0], [1.0, 1.0]]))
    w, h = x1 - x0, y1 - y0
    assert w / h == pytest.approx(aspect, rel=1e-12)
    assert (x0 + x1) / 2 == pytest.approx(width / 2) and (y0 + y1) / 2 == pytest.approx(
        height / 2)
    assert w <= width * (1 + 1e-12) and h <= height * (1 + 1e-12)
    assert w == pytest.approx(width, rel=1e-12) or h == pytest.approx(height, rel=1e-12)


@SETTINGS
@given(arrays(np.float64, st.tuples(st.integers(1, 10), st.just(4)),
              elements=st.floats(-10, 10)), sizes, sizes, st.floats(0.2, 5.0))
def test_the_device_is_npc_xy_in_pixels_with_npc_depth_and_clip_w_kept(xyzw, width, height,
                                                                       aspect):
    ws = project.window_workstation(width, height, aspect)
    npc = batch(xyzw.copy(), "npc")
    dev = project.to_device(npc, ws)
    assert dev.space == "device"
    assert np.allclose(dev.xyzw[:, 0], ws.offset_x + ws.scale_x * xyzw[:, 0])
    assert np.allclose(dev.xyzw[:, 1], ws.offset_y - ws.scale_y * xyzw[:, 1])
    assert np.array_equal(dev.xyzw[:, 2:], xyzw[:, 2:])
    assert np.array_equal(npc.xyzw, xyzw)  # the NPC batch is not changed


def test_npc_corners_go_to_the_image_corners_for_a_window_of_the_image_aspect():
    ws = project.window_workstation(320, 240, 320 / 240)
    got = ws.apply(np.array([[-1.0, 1.0], [1.0, -1.0], [0.0, 0.0]]))
    # top left (x = -1, y = +1) is pixel (0, 0); bottom right is (width, height)
    assert np.allclose(got, [[0, 0], [320, 240], [160, 120]])

