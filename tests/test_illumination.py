"""Illumination and shading (§10.4, §10.6, §10.7.1): measured pixels against the formulas."""
from __future__ import annotations

import math

import numpy as np
import pytest

from vrender.renderer.pipeline import RenderOptions, render
from vrender.renderer.model.scene import Light, Material, make_scene
from vrender.renderer.stages.view import ViewModel

from scenes_for_tests import box, scene_from

N = 200  # image side: pixel (i, j) sees world (-1 + (i + .5) / 100, 1 - (j + .5) / 100)
TOP = ViewModel(name="top", vrp=(0, 0, 0), vpn=(0, 0, 1), vuv=(0, 1, 0), prp=(0, 0, 1),
                window=(-1, -1, 1, 1), projection="parallel")
WHITE_MATTE = Material(name="white", diffuse=(1.0, 1.0, 1.0), ambient_intensity=0.0)


def pixel(x, y):
    """The (row, column) of the pixel whose centre sees world (x, y) in the TOP view."""
    return int(round((1 - y) * N / 2 - 0.5)), int(round((x + 1) * N / 2 - 0.5))


def top(scene, **options):
    options.setdefault("size", (N, N))
    return render(scene, RenderOptions(view=TOP, frame="window", **options)).rgba


def plane(size=1.0, n=1, material=WHITE_MATTE, lights=(), normals=False, **kw):
    """A square of 2 size x 2 size in z = 0 facing +z, n x n quads."""
    k = np.linspace(-size, size, n + 1)
    gx, gy = np.meshgrid(k, k, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    faces = [(i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1,
              i * (n + 1) + j + 1) for i in range(n) for j in range(n)]
    start = np.arange(0, 4 * len(faces) + 1, 4)
    extra = {"vertex_normals": np.tile([0.0, 0.0, 1.0], (len(pts), 1))} if normals else {}
    return make_scene("plane", pts, start, np.concatenate(faces), None, (material,),
                      lights=tuple(lights), closed=False, **extra, **kw)


def triangle(colours):
    """Script 10.6.1's triangle, coloured per vertex, seen from +z."""
    pts = np.array([(0, 0, 0), (1, 0, 0), (math.cos(math.pi / 3), math.sin(math.pi / 3), 0)])
    return make_scene("triangle", pts, [0, 3], [0, 1, 2],
                      vertex_colors=np.column_stack([colours, np.ones(3)]).astype(np.float32))


@pytest.mark.parametrize("colours, expected", [
    (((1, 0, 0), (0, 1, 0), (0, 0, 1)), 1 / 3),   # RGB_triangle
    (((0, 1, 1), (1, 0, 1), (1, 1, 0)), 2 / 3),   # CMY_triangle
])
def test_gouraud_centroid_of_the_colour_triangles_example_10_6_1(colours, expected):
    """Without lights the colours are shown as given and interpolated: the centroid is a
    grey of 1/3 (RGB) or 2/3 (CMY), not white or black."""
    scene = triangle(np.asarray(colours, float))
    view = ViewModel(name="top", vrp=(0.5, math.sqrt(3) / 6, 0), vpn=(0, 0, 1),
                     vuv=(0, 1, 0), prp=(0, 0, 1), window=(-0.6, -0.6, 0.6, 0.6))
    rgba = render(scene, RenderOptions(view=view, frame="window", size=(121, 121),
                                       shading="gouraud", headlight=False)).rgba
    centre = rgba[60, 60, :3].astype(float) / 255
    assert np.allclose(centre, expected, atol=1.5 / 255)


@pytest.mark.parametrize("degrees", [0, 30, 45, 60, 75])
def test_lambert_intensity_follows_the_cosine_law(degrees):
    """Eq. 10.5: a plane turned by theta from a directional light shows cos(theta)."""
    t = math.radians(degrees)
    light = Light(kind="directional", direction=(0.0, 0.0, -1.0))
    scene = plane(0.5, lights=[light])
    rot = np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])
    scene = scene.replace(positions=scene.positions @ rot.T)
    rgba = top(scene, shading="flat", edges=False)
    assert rgba[100, 100, 0] == round(255 * math.cos(t))


def test_point_light_attenuation_follows_vrml():
    """att = 1 / max(a0 + a1 d + a2 d^2, 1), times N.L, at measured pixels (Phong shading
    lights each pixel); nothing beyond the radius."""
    att = (1.0, 0.6, 0.8)
    light = Light(kind="point", location=(0.0, 0.0, 0.5), attenuation=att, radius=1.2)
    rgba = top(plane(lights=[light], normals=True), shading="phong")
    for x, y in [(0.0, 0.0), (0.3, 0.1), (-0.5, 0.4), (0.7, -0.6), (0.95, 0.95)]:
        r, c = pixel(x, y)
        px, py = -1 + (c + 0.5) / 100, 1 - (r + 0.5) / 100
        d = math.sqrt(px * px + py * py + 0.25)
        expected = 0.0 if d > 1.2 else (0.5 / d) / max(att[0] + att[1] * d + att[2] * d * d, 1)
        assert abs(int(rgba[r, c, 0]) - 255 * expected) <= 1.0, (x, y)


def test_spot_light_cut_off_and_beam_follow_vrml():
    """Full inside beamWidth, the ramp (angle - cutOff) / (beamWidth - cutOff) between,
    dark outside cutOffAngle."""
    beam, cut = math.radians(20), math.radians(40)
    light = Light(kind="spot", location=(0.0, 0.0, 1.0), direction=(0.0, 0.0, -1.0),
                  beam_width=beam, cut_off_angle=cut)
    rgba = top(plane(lights=[light], normals=True), shading="phong")
    for x in (0.0, 0.2, 0.45, 0.6, 0.75, 0.9):
        r, c = pixel(x, 0.0)
        px, py = -1 + (c + 0.5) / 100, 1 - (r + 0.5) / 100
        d = math.sqrt(px * px + py * py + 1)
        angle = math.acos(1 / d)
        spot = 1.0 if angle <= beam else (0.0 if angle >= cut else (angle - cut) / (beam - cut))
        assert abs(int(rgba[r, c, 0]) - 255 * spot / d) <= 1.0, x


def test_lights_add_up_and_colour_the_surface():
    """Eq. 10.11: two coloured directional lights sum (red + green = yellow), clamped."""
    red = Light(kind="directional", color=(1, 0, 0), direction=(0, 0, -1))
    green = Light(kind="directional", color=(0, 1, 0), direction=(0, 0, -1), intensity=0.5)
    rgba = top(plane(lights=[red, green]), edges=False)
    assert tuple(rgba[100, 100, :3]) == (255, 128, 0)


def test_light_off_and_ambient_intensity():
    """on = FALSE lights nothing; ambientIntensity lights the far side of a surface."""
    off = Light(kind="directional", direction=(0, 0, -1), on=False)
    amb = Light(kind="directional", direction=(0, 0, 1), ambient_intensity=1.0)
    grey = Material(diffuse=(1, 1, 1), ambient_intensity=0.4)
    rgba = top(plane(material=grey, lights=[off, amb]), edges=False)
    # the light shines on the back of the plane: only its ambient term reaches the front
    assert rgba[100, 100, 0] == round(255 * 0.4)


def emissive_specular_scene(spec_lights, shininess=0.5):
    mat = Material(diffuse=(0, 0, 0), ambient_intensity=0.0, specular=(1, 1, 1),
                   shininess=shininess)
    return plane(material=mat, lights=spec_lights, normals=True)


@pytest.mark.parametrize("form", ["halfway", "reflection"])
def test_specular_forms(form):
    """(N.H)^n (VRML) or (R.V)^n (eq. 10.10), n = 128 shininess, seen from straight above
    under a light from 30 degrees."""
    t = math.radians(30)
    light = Light(kind="directional", direction=(-math.sin(t), 0, -math.cos(t)))
    rgba = top(emissive_specular_scene([light], shininess=0.05), shading="phong",
               specular=form)
    n = 128 * 0.05
    cos = math.cos(t / 2) if form == "halfway" else math.cos(t)
    assert abs(int(rgba[100, 100, 0]) - 255 * cos ** n) <= 1


def test_phong_shows_a_highlight_inside_a_large_triangle_where_gouraud_cannot():
    """A point light over the middle of one large triangle: its vertices see no highlight,
    so Gouraud interpolates none; Phong lights the middle pixel itself."""
    pts = np.array([(-1, -1, 0), (1, -1, 0), (0, 1.2, 0)], float)
    light = Light(kind="point", location=(0.0, -0.2, 0.3))
    mat = Material(diffuse=(0.2, 0.2, 0.2), ambient_intensity=0.0, specular=(1, 1, 1),
                   shininess=0.4)
    scene = make_scene("tri", pts, [0, 3], [0, 1, 2], None, (mat,), lights=(light,),
                       vertex_normals=np.tile([0.0, 0.0, 1.0], (3, 1)))
    r, c = pixel(0.0, -0.2)
    g = top(scene, shading="gouraud")[r, c, 0]
    p = top(scene, shading="phong")[r, c, 0]
    assert p == 255 and g < 100


def test_flat_shading_of_colours_per_vertex_is_the_lit_mean(models):
    """--shading flat on BoxVertexColors: each face shows the mean of its vertices'
    colours, lit, instead of a uniform grey."""
    from vrender.renderer.load import load_scene

    scene = load_scene(str(models / "khronos-box-vertex-colors" / "BoxVertexColors.glb"))
    r = render(scene, RenderOptions(view="isometric", size=(160, 120), shading="flat",
                                    headlight=False, edges=False))
    seen = np.unique(r.face_id[r.face_id >= 0])
    colours = {tuple(r.rgba[r.face_id == f][0, :3]) for f in seen}
    assert len(colours) >= 3
    f = int(seen[0])
    corners = scene.vertex_colors[scene.poly_vert[scene.poly_start[f]:scene.poly_start[f + 1]]]
    # glTF: COLOR_0 times the base colour (here its metal's diffuse share), in linear light
    from vrender.renderer.kernels.srgb import encode

    mean = corners[:, :3].mean(axis=0) * scene.materials[0].diffuse
    expected = np.round(encode(mean) * 255)
    assert np.abs(r.rgba[r.face_id == f][0, :3] - expected).max() <= 1


def test_without_any_light_colours_show_as_given():
    """§10.7.3: no light (and no headlight) -> the diffuse colour itself, not black."""
    rgba = top(plane(material=Material(diffuse=(0.2, 0.4, 0.6))), headlight=False,
               edges=False)
    assert tuple(rgba[100, 100, :3]) == (51, 102, 153)


def test_the_headlight_is_on_only_without_other_lights():
    light = Light(kind="directional", direction=(0, 0, -1), color=(1, 0, 0))
    lit = top(plane(lights=[light]), edges=False)
    assert tuple(lit[100, 100, :3]) == (255, 0, 0)
    both = top(plane(lights=[light]), headlight=True, edges=False)
    assert both[100, 100, 1] > 0


def test_two_sided_surfaces_are_lit_on_the_side_seen():
    """An open surface seen from behind is lit with its normal turned to the viewer."""
    light = Light(kind="directional", direction=(0, 0, -1))
    scene = plane(lights=[light])
    flipped = scene.replace(poly_vert=scene.poly_vert[::-1].copy())  # facing -z now
    assert top(flipped, edges=False)[100, 100, 0] == 255


def test_gouraud_matches_phong_where_lighting_is_linear():
    """A directional light on a flat plane: every pixel is lit the same both ways."""
    light = Light(kind="directional", direction=(0.3, 0.2, -1.0))
    scene = plane(n=4, lights=[light], normals=True)
    g = top(scene, shading="gouraud")
    p = top(scene, shading="phong")
    assert np.abs(g.astype(int) - p.astype(int)).max() <= 1


def test_crease_angle_option_smooths_a_sphere_and_keeps_a_box_sharp():
    from scenes_for_tests import uv_sphere

    v, f = uv_sphere(12, 24)
    sphere = scene_from(v, f)
    faceted = render(sphere, RenderOptions(size=(120, 120), shading="gouraud", crease=0,
                                           view="isometric", edges=False))
    smooth = render(sphere, RenderOptions(size=(120, 120), crease=60, view="isometric"))
    # the largest face seen: one colour when faceted, a gradient when smoothed
    ids, counts = np.unique(faceted.face_id[faceted.face_id >= 0], return_counts=True)
    inside = faceted.face_id == ids[np.argmax(counts)]
    assert len(np.unique(faceted.rgba[inside][:, 0])) == 1
    assert len(np.unique(smooth.rgba[inside][:, 0])) > 5
    v, f = box()
    cube = scene_from(v, f)
    sharp = render(cube, RenderOptions(size=(120, 120), crease=60, view="isometric",
                                       edges=False))
    flat = render(cube, RenderOptions(size=(120, 120), shading="flat", view="isometric",
                                      edges=False))
    assert np.array_equal(sharp.rgba, flat.rgba)


def test_a_scene_of_only_translucent_faces_is_blended_over_the_background():
    """No opaque triangle at all: the z-buffer's picture is the peeled faces over white."""
    light = Light(kind="directional", direction=(0, 0, -1), ambient_intensity=0.0)
    red = Material(name="red", diffuse=(1, 0, 0), ambient_intensity=0.0, transparency=0.5)
    pts = np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    scene = make_scene("glass", pts, [0, 4], [0, 1, 2, 3], [0], (red,), lights=(light,),
                       closed=False)
    for hsr in ("zbuffer", "bsp", "depthsort"):
        rgba = top(scene, hsr=hsr, edges=False)
        assert np.abs(rgba[100, 100, :3].astype(int) - (255, 128, 128)).max() <= 1, hsr


def test_transparency_blends_the_same_with_every_backend():
    """A half-transparent red square over an opaque blue one: the mix, whether painted back
    to front (depth-sort, BSP) or peeled from the z-buffer."""
    light = Light(kind="directional", direction=(0, 0, -1), ambient_intensity=0.0)
    red = Material(name="red", diffuse=(1, 0, 0), ambient_intensity=0.0, transparency=0.5)
    blue = Material(name="blue", diffuse=(0, 0, 1), ambient_intensity=0.0)
    pts = np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0),
                    (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5), (0.5, 0.5, 0.5), (-0.5, 0.5, 0.5)])
    scene = make_scene("two", pts, [0, 4, 8], [0, 1, 2, 3, 4, 5, 6, 7], [1, 0], (red, blue),
                       lights=(light,), closed=False)
    pictures = {hsr: top(scene, hsr=hsr, edges=False) for hsr in ("zbuffer", "bsp",
                                                                   "depthsort")}
    for hsr, rgba in pictures.items():
        assert np.abs(rgba[100, 100, :3].astype(int) - (128, 0, 128)).max() <= 1, hsr
        assert tuple(rgba[10, 10, :3]) == (0, 0, 255), hsr
    assert np.array_equal(pictures["zbuffer"], pictures["bsp"])


@pytest.mark.parametrize("name, options", [
    ("spheres", {}), ("torus", {}), ("lights", {}), ("spots", {}),
    ("house", {"shading": "gouraud", "view": "cabinet"}),
    ("../shared/models/utah-teapot/teapot.obj", {"shading": "gouraud", "cull": False}),
])
def test_gouraud_straight_to_8_bits_is_the_float_picture_rounded(monkeypatch, name, options):
    """One sample per pixel without outlines skips the float picture: the same bytes."""
    import vrender
    from vrender.renderer.shading import shade

    scene = vrender.load(name)
    fast = np.asarray(vrender.render(scene, size=(240, 180), **options))
    calls = []

    def through_floats(*args):
        calls.append(1)
        *args, encode = args
        return shade.to_rgba8(shade.resolve_gouraud(*args), 1, encode)

    monkeypatch.setattr(shade, "resolve_gouraud8", through_floats)
    slow = vrender.render(scene, size=(240, 180), **options)
    assert calls and slow.stats["shading"] == "gouraud"
    assert np.array_equal(fast, np.asarray(slow))


def test_lighting_many_points_turns_each_to_the_viewer_and_ignores_the_thread_count():
    """``light_points`` over many blocks of points: with ``side`` 0 each point is lit on the
    side its normal turns to the viewer (``facing``: the front), and one thread or every
    thread gives the same numbers."""
    from vrender.renderer.runtime.jit import thread_count
    from vrender.renderer.shading.illumination import light_points, material_table

    rng = np.random.default_rng(5)
    n = 50_000  # a dozen blocks
    normals = rng.normal(size=(n, 3))
    points = rng.uniform(-1, 1, (n, 3))
    mats = material_table([WHITE_MATTE], [-1])
    light = np.zeros((1, 19))
    light[0, :10] = (1, 1, 1, 1, 0, 0, 0, 0.5, 2.0, 3.0)  # a point light
    light[0, 13:15] = (np.inf, 1.0)
    eye = np.array([0.0, 0.0, 5.0, 1.0])
    args = (normals, points, np.zeros((0, 3)), np.zeros(1, np.int32), mats, light, eye)
    with thread_count(1):
        one = light_points(*args, side=0, spec_mode=0)
    every = light_points(*args, side=0, spec_mode=0)
    towards_eye = np.einsum("ij,ij->i", normals, eye[:3] - points) >= 0
    assert np.array_equal(one[2], towards_eye)
    for a, b in zip(one, every):
        assert np.array_equal(a, b)
    front = light_points(*args, side=1, spec_mode=0)[0]
    back = light_points(*args, side=-1, spec_mode=0)[0]
    assert np.array_equal(one[0], np.where(towards_eye[:, None], front, back))
