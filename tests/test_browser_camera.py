"""A view model as a 3D browser's camera (renderer/stages/camera.py): the Transform and viewpoint a
VRML97 / X3D file carries show every vertex where the picture of the same view puts it.

The browser's side is written here from the VRML97 specification, independently of
camera.py: a Transform maps P to T C R SR S SR^-1 C^-1 P (§6.52), a Viewpoint is a pinhole at
``position`` looking down the -z axis of ``orientation`` with ``fieldOfView`` the angle of
the image's smaller side (§6.53), an OrthoViewpoint maps its window (minX, minY, maxX, maxY)
onto the image (X3D §23.4.5).
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import naive
from scenes_for_tests import box, scene_from
from vrender.renderer import pipeline
from vrender.renderer.stages.camera import axis_angle, camera, polar
from vrender.renderer.options import render_options
from vrender.renderer.stages.view import ViewModel

SETTINGS = settings(max_examples=naive.examples(40), deadline=None)


def rotation(aa) -> np.ndarray:
    """Rodrigues: the rotation of an SFRotation (axis, angle)."""
    axis = np.asarray(aa[:3], float)
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(aa[3]) * k + (1 - math.cos(aa[3])) * k @ k


def browser_transform(t, points):
    """VRML97 Transform: P' = T C R SR S SR^-1 C^-1 P (no translation here)."""
    sr = rotation(t.scale_orientation)
    m = rotation(t.rotation) @ sr @ np.diag(t.scale) @ sr.T
    return (points - t.center) @ m.T + t.center


def browser_image(cam, points, size, ortho: bool):
    """Pixel positions (x right, y down) of world points seen from the file's viewpoint."""
    w, h = size
    if cam.transform is not None:
        points = browser_transform(cam.transform, points)
    q = rotation(cam.orientation)
    if ortho:
        c = (points - cam.ortho_position) @ q
        x0, y0, x1, y1 = cam.ortho
        return np.column_stack([(c[:, 0] - x0) / (x1 - x0) * w, (y1 - c[:, 1]) / (y1 - y0) * h])
    c = (points - cam.position) @ q
    f = (min(w, h) / 2) / math.tan(cam.field_of_view / 2)
    return np.column_stack([w / 2 + f * c[:, 0] / -c[:, 2], h / 2 - f * c[:, 1] / -c[:, 2]])


def picture_positions(scene, options):
    """Device positions of the scene's vertices in the picture of ``options``."""
    work = pipeline.prepare(scene, options)
    work = pipeline.run(work, pipeline.stages(work, pipeline.Need.WORLD))
    clip = np.column_stack([scene.positions, np.ones(scene.n_vertices)]) \
        @ work.viewing.clip_from_world.T
    npc = clip[:, :2] / clip[:, 3:]
    return work.workstation.apply(npc), work


unit = st.floats(-1.0, 1.0, allow_nan=False)
vectors = arrays(np.float64, 3, elements=unit).filter(lambda v: np.linalg.norm(v) > 0.2)


@st.composite
def views(draw, perspective: bool):
    vpn = draw(vectors)
    vuv = draw(vectors.filter(lambda u: np.linalg.norm(np.cross(u, vpn)) >
                              0.2 * np.linalg.norm(u) * np.linalg.norm(vpn)))
    umin, vmin = draw(st.floats(-2, -0.2)), draw(st.floats(-2, -0.2))
    umax, vmax = draw(st.floats(0.2, 2)), draw(st.floats(0.2, 2))
    vrp = tuple(draw(arrays(np.float64, 3, elements=st.floats(-0.5, 0.5))))
    if perspective:
        # the eye well outside the unit box around the origin
        prp = (draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.floats(4, 12)))
        kind = "perspective"
    else:
        # oblique: the direction of projection at most 60 degrees off the view plane normal
        prp = (draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.floats(1, 3)))
        kind = "parallel"
    return ViewModel(name="random", vrp=vrp, vpn=tuple(vpn), vuv=tuple(vuv), prp=prp,
                     window=(umin, vmin, umax, vmax), projection=kind)


sizes = st.tuples(st.integers(40, 400), st.integers(40, 400))
frames = st.sampled_from(["fit", "window"])


def box_scene():
    v, f = box((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    return scene_from(v, f)


@SETTINGS
@given(vm=views(perspective=True), size=sizes, frame=frames)
def test_perspective_viewpoint_shows_every_vertex_where_the_picture_has_it(vm, size, frame):
    scene = box_scene()
    options = render_options(view=vm, size=size, frame=frame, format="vrml")
    expected, work = picture_positions(scene, options)
    cam = camera(pipeline.world_view(scene, options))
    got = browser_image(cam, scene.positions, size, ortho=False)
    assert np.allclose(got, expected, atol=1e-6 * max(size))


@SETTINGS
@given(vm=views(perspective=False), size=sizes, frame=frames)
def test_orthoviewpoint_shows_every_vertex_where_the_picture_has_it(vm, size, frame):
    """Oblique and orthogonal parallel views alike: the shear is in the Transform."""
    scene = box_scene()
    options = render_options(view=vm, size=size, frame=frame, format="x3d")
    expected, _ = picture_positions(scene, options)
    cam = camera(pipeline.world_view(scene, options))
    got = browser_image(cam, scene.positions, size, ortho=True)
    assert np.allclose(got, expected, atol=1e-6 * max(size))


@SETTINGS
@given(vm=views(perspective=False), size=sizes)
def test_distant_viewpoint_of_a_parallel_view_is_off_by_the_scene_depth_over_its_distance(
        vm, size):
    """VRML97's approximation: exact at the scene's middle depth, scaled by at most
    depth / distance elsewhere."""
    scene = box_scene()
    options = render_options(view=vm, size=size, format="vrml")
    expected, _ = picture_positions(scene, options)
    cam = camera(pipeline.world_view(scene, options))
    got = browser_image(cam, scene.positions, size, ortho=False)
    # the camera is at least this far from the middle plane (the OrthoViewpoint, in front of
    # the scene, is nearer), and no vertex is more than half the box's diagonal off it
    far = np.linalg.norm(cam.position - cam.ortho_position)
    depth = math.sqrt(3) / 2
    offset = np.abs(expected - np.array(size) / 2).max()
    assert np.abs(got - expected).max() <= offset * depth / (far - depth) + 1e-6 * max(size)


@SETTINGS
@given(m=arrays(np.float64, (3, 3), elements=st.floats(-3, 3)).filter(
    lambda m: np.linalg.det(m) > 0.05), center=arrays(np.float64, 3, elements=unit))
def test_transform_fields_express_any_linear_map_of_positive_determinant(m, center):
    t = polar(m, center)
    pts = np.random.default_rng(0).normal(size=(5, 3))
    assert np.allclose(browser_transform(t, pts), (pts - center) @ m.T + center, atol=1e-9)


@SETTINGS
@given(aa=st.tuples(unit, unit, unit, st.floats(0, math.pi)).filter(
    lambda a: np.linalg.norm(a[:3]) > 0.1))
def test_axis_angle_gives_back_the_rotation(aa):
    r = rotation(aa)
    assert np.allclose(rotation(axis_angle(r)), r, atol=1e-9)


def test_a_centred_orthogonal_view_needs_no_transform():
    """An isometric picture with a square window is a plain camera: nothing baked."""
    scene = box_scene()
    cam = camera(pipeline.world_view(scene, render_options(view="isometric", format="vrml")))
    assert cam.transform is None
    cam = camera(pipeline.world_view(scene, render_options(view="cabinet", format="vrml")))
    assert cam.transform is not None


@pytest.mark.parametrize("view", ["isometric", "cabinet", "threepoints"])
def test_standard_views_of_the_house(view):
    from vrender.renderer.load import load_scene

    scene = load_scene("house")
    options = render_options(view=view, format="x3d", size=(320, 200))
    expected, _ = picture_positions(scene, options)
    cam = camera(pipeline.world_view(scene, options))
    got = browser_image(cam, scene.positions, (320, 200), ortho=cam.ortho is not None)
    assert np.allclose(got, expected, atol=1e-6)
