"""The fifteen view models of Script 10.2.1 and the projection properties of §10.2 (SPEC §3)."""
import math

import numpy as np
import pytest

from vrender.renderer.errors import RenderError
from vrender.renderer.stages.view import (STANDARD_VIEWS, ViewModel, arc, clip_from_vrc, look_at,
                                   resolve, standard_view, view_from_mapping,
                                   vrc_from_world)

E = np.eye(3)


def project(vm, points, n_near=50.0, n_far=-50.0):
    """World points (n, 3) -> NPC (n, 3) through the view model's matrices."""
    m = clip_from_vrc(vm, n_near, n_far) @ vrc_from_world(vm)
    h = np.c_[np.atleast_2d(points), np.ones(len(np.atleast_2d(points)))] @ m.T
    return h[:, :3] / h[:, 3:]


def axis_images(vm):
    """Images in the view plane (NPC x, y) of the unit basis vectors, from the origin."""
    p = project(vm, np.vstack([np.zeros(3), E]))
    return p[1:, :2] - p[0, :2]


def angle(a, b):
    return math.degrees(math.acos(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b)))


def test_there_are_fifteen_standard_views_with_the_unit_window():
    assert len(STANDARD_VIEWS) == 15
    assert all(vm.window == (-1, -1, 1, 1) for vm in STANDARD_VIEWS.values())


@pytest.mark.parametrize("name", ["ISOMETRIC", "isometric", "IsoMetric", "CENTRALCAVALIER"])
def test_names_are_case_insensitive(name):
    assert standard_view(name).name.lower() == name.lower()


def test_view_models_are_exactly_script_10_2_1():
    iso = STANDARD_VIEWS["isometric"]
    assert iso.vpn == pytest.approx((math.sin(arc(35, 20)),) * 3)
    assert STANDARD_VIEWS["onepoint"].vrp == (0, 5, 4)
    assert STANDARD_VIEWS["onepoint"].prp == (0, 0, 35)
    assert (STANDARD_VIEWS["onepoint"].front, STANDARD_VIEWS["onepoint"].back) == (0, -1)
    assert STANDARD_VIEWS["centralCavalier"].vuv == (-1, -1, 0)
    assert STANDARD_VIEWS["centralCavalier"].prp == (0, -1, 1)
    assert STANDARD_VIEWS["cabinet"].prp == pytest.approx((-math.sqrt(2) / 4,
                                                           math.sqrt(2) / 4, 1))
    assert STANDARD_VIEWS["rightCavalier"].vuv == pytest.approx((-math.sqrt(3) / 2, -0.5, 0))
    perspectives = {n for n, vm in STANDARD_VIEWS.items() if vm.is_perspective}
    assert perspectives == {"onepoint", "twopoints", "threepoints"}


def test_uvn_is_a_right_handed_orthonormal_frame():
    for vm in STANDARD_VIEWS.values():
        r = vm.uvn()
        assert np.allclose(r @ r.T, np.eye(3))
        assert np.linalg.det(r) == pytest.approx(1.0)


def test_isometric_images_of_the_basis_are_equal_and_120_degrees_apart():
    im = axis_images(STANDARD_VIEWS["isometric"])
    lengths = np.linalg.norm(im, axis=1)
    assert lengths == pytest.approx([math.sqrt(2 / 3)] * 3, rel=1e-6)
    for i, j in ((0, 1), (1, 2), (0, 2)):
        assert angle(im[i], im[j]) == pytest.approx(120.0, abs=1e-6)


def test_isometric_unit_cube_is_a_regular_hexagon():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    p = project(STANDARD_VIEWS["isometric"], corners)[:, :2]
    centre = p.mean(axis=0)
    # (0,0,0) and (1,1,1) project onto the centre; the other six are the hexagon's corners
    rim = np.array([q for q, c in zip(p, corners) if 0 < c.sum() < 3])
    radii = np.linalg.norm(rim - centre, axis=1)
    assert radii == pytest.approx([radii[0]] * 6, rel=1e-9)
    angles = np.sort(np.degrees(np.arctan2(*(rim - centre).T[::-1])) % 360)
    assert np.diff(angles) == pytest.approx([60.0] * 5, abs=1e-6)


def test_dimetric_has_two_equal_images_and_y_about_half():
    lengths = np.linalg.norm(axis_images(STANDARD_VIEWS["dimetric"]), axis=1)
    assert lengths[0] == pytest.approx(lengths[2], rel=1e-9)
    assert lengths[1] / lengths[0] == pytest.approx(0.5, abs=0.01)
    # the director angles are rounded to minutes, so (sin ax, sin ay, sin az) is a unit
    # vector only to 1e-3: the cosines give the ratios to that precision
    want = np.cos([arc(19, 32), arc(61, 50), arc(19, 32)])
    assert lengths / lengths.max() == pytest.approx(want / want.max(), rel=3e-3)


def test_trimetric_has_three_lengths_in_the_ratios_of_the_cosines():
    lengths = np.linalg.norm(axis_images(STANDARD_VIEWS["trimetric"]), axis=1)
    assert len({round(x, 3) for x in lengths}) == 3
    want = np.cos([arc(27, 30), arc(60, 30), arc(9, 50)])
    assert lengths / lengths.max() == pytest.approx(want / want.max(), rel=3e-3)


@pytest.mark.parametrize("name,delta", [("leftCavalier", 60), ("centralCavalier", 45),
                                        ("rightCavalier", 30)])
def test_military_cavalier_keeps_the_plan_and_z_has_unit_length(name, delta):
    im = axis_images(STANDARD_VIEWS[name])
    assert np.linalg.norm(im, axis=1) == pytest.approx([1, 1, 1], rel=1e-9)
    assert angle(im[0], im[1]) == pytest.approx(90.0, abs=1e-9)
    assert im[2] == pytest.approx([0, 1])  # z stays vertical
    # the image of x makes the angle delta with the (downward) vertical, Fig. 10.17
    assert angle(im[0], [0, -1]) == pytest.approx(delta, abs=1e-9)


def test_cabinet_halves_the_axis_along_vpn_at_45_degrees():
    im = axis_images(STANDARD_VIEWS["cabinet"])
    assert np.linalg.norm(im[[0, 2]], axis=1) == pytest.approx([1, 1])
    assert angle(im[0], im[2]) == pytest.approx(90.0)
    assert np.linalg.norm(im[1]) == pytest.approx(0.5)
    assert abs(math.degrees(math.atan2(im[1][1], im[1][0]))) % 90 == pytest.approx(45.0)


@pytest.mark.parametrize("name,along", [("xCavalier", 1), ("yCavalier", 0)])
def test_side_and_front_cavalier_put_z_against_an_axis(name, along):
    im = axis_images(STANDARD_VIEWS[name])
    assert np.linalg.norm(im, axis=1) == pytest.approx([1, 1, 1])
    assert im[2] == pytest.approx(-im[along])  # Fig. 10.20b: opposite orientation


@pytest.mark.parametrize("name,axis", [("orthox", 0), ("orthoy", 1), ("orthoz", 2)])
def test_orthographic_views_collapse_their_axis(name, axis):
    im = axis_images(STANDARD_VIEWS[name])
    assert np.linalg.norm(im[axis]) == pytest.approx(0.0, abs=1e-12)
    others = [k for k in range(3) if k != axis]
    assert np.linalg.norm(im[others], axis=1) == pytest.approx([1, 1])


def test_orthoz_is_mongés_plan_view_with_x_left_and_y_down():
    im = axis_images(STANDARD_VIEWS["orthoz"])
    assert im[0] == pytest.approx([-1, 0])
    assert im[1] == pytest.approx([0, -1])


def vanishing_points(vm):
    """Images of the points at infinity of the three axes; None where it is at infinity."""
    m = clip_from_vrc(vm, 30.0, -100.0) @ vrc_from_world(vm)
    out = []
    for d in E:
        h = m @ np.append(d, 0.0)
        out.append(None if abs(h[3]) < 1e-12 else h[:2] / h[3])
    return out


@pytest.mark.parametrize("name,count", [("onepoint", 1), ("twopoints", 2), ("threepoints", 3)])
def test_perspectives_have_one_two_three_finite_vanishing_points(name, count):
    vm = STANDARD_VIEWS[name]
    vps = vanishing_points(vm)
    assert sum(vp is not None for vp in vps) == count
    # and lines along an axis really converge there, from any starting point
    rng = np.random.default_rng(1)
    for d, vp in zip(E, vps):
        for _ in range(3):
            p = rng.uniform(-5, 5, 3)
            far = project(vm, [p - 1e9 * d * np.sign(np.dot(d, vm.uvn()[2]) or 1)],
                          30.0, -1e11)[0, :2]
            if vp is None:
                near = project(vm, [p], 30.0, -1e9)[0, :2]
                step = project(vm, [p - d], 30.0, -1e9)[0, :2]
                # parallel lines stay parallel: images of unit steps keep their direction
                a, b = step - near, far - near
                assert abs(a[0] * b[1] - a[1] * b[0]) < 1e-6 * (1 + np.linalg.norm(b))
            else:
                assert far == pytest.approx(vp, rel=1e-6, abs=1e-6)


def test_perspective_depth_grows_towards_the_eye_and_maps_near_far_to_one_zero():
    vm = STANDARD_VIEWS["onepoint"]
    n_near, n_far = 20.0, -30.0
    m = clip_from_vrc(vm, n_near, n_far)
    for n, z in ((n_near, 1.0), (n_far, 0.0)):
        h = m @ np.array([0.3, -0.2, n, 1.0])
        assert h[2] / h[3] == pytest.approx(z)
    zs = [(m @ np.array([0, 0, n, 1.0])) for n in np.linspace(n_far, n_near, 9)]
    depth = [h[2] / h[3] for h in zs]
    assert np.all(np.diff(depth) > 0)


def test_points_on_the_view_plane_keep_their_window_coordinates_in_perspective():
    vm = STANDARD_VIEWS["twopoints"]
    m = clip_from_vrc(vm, 10, -10)
    h = m @ np.array([0.5, -0.25, 0.0, 1.0])
    assert h[:2] / h[3] == pytest.approx([0.5, -0.25])


def test_resolve_keeps_a_near_plane_in_front_of_the_eye():
    vm = STANDARD_VIEWS["onepoint"]  # eye at x = 35
    points = np.array([[0, 0, 0], [50, 5, 4]], float)  # one point behind the eye
    viewing = resolve(vm, points)
    assert viewing.n_near < vm.prp[2]


def test_look_at_makes_a_perspective_through_the_target():
    vm = look_at((10, 0, 0), (0, 0, 0), (0, 0, 1), 60)
    assert vm.is_perspective
    assert vm.cop_world() == pytest.approx([10, 0, 0])
    assert project(vm, [[0, 0, 0]], 5, -5)[0, :2] == pytest.approx([0, 0])


def test_custom_view_from_a_mapping_defaults_from_a_base_view():
    vm = view_from_mapping({"base": "isometric", "vpn": [1, 1, 0]})
    assert vm.vpn == (1, 1, 0)
    assert vm.prp == STANDARD_VIEWS["isometric"].prp


@pytest.mark.parametrize("bad", [dict(vpn=(0, 0, 0)), dict(vuv=(1, 1, 1), vpn=(2, 2, 2)),
                                 dict(window=(1, 1, -1, -1)),
                                 dict(projection="perspective", prp=(0, 0, -1))])
def test_impossible_view_models_are_refused(bad):
    fields = dict(name="x", vrp=(0, 0, 0), vpn=(1, 1, 1), vuv=(0, 0, 1), prp=(0, 0, 1))
    fields.update(bad)
    with pytest.raises(RenderError):
        ViewModel(**fields)
