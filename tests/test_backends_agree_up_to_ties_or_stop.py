"""The object-space backends draw what the z-buffer draws, or refuse with a reason.

A picture a backend writes is the z-buffer's on every pixel except ties the raster's own
rounding decides (tests/ties.py); a scene it cannot order within its limits stops with the
one-line work-limit error, and the same scene goes through, right, once ``--hsr-budget``
allows the work. Never an exit 0 with a different picture.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import naive
import ties
from vrender.renderer.errors import WorkLimitError
from vrender.renderer.pipeline import RenderOptions, fragments, render
from vrender.renderer.model.scene import make_scene

RENDER = Path(sys.executable).with_name("render")
VIEWS = ("isometric", "twopoints", "cabinet")
SIZE = (400, 400)


def intersecting_soup(n: int, seed: int):
    """n random triangles that cut each other: centres uniform in [-1, 1]^3, corners at a
    normal offset of a scale uniform in 0.2-0.8."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform(-1.0, 1.0, (n, 1, 3))
    scale = rng.uniform(0.2, 0.8, (n, 1, 1))
    corners = (centre + scale * rng.normal(size=(n, 3, 3))).reshape(-1, 3)
    return make_scene(f"soup-{n}-{seed}", corners, np.arange(0, 3 * n + 1, 3),
                      np.arange(3 * n))


def agrees_with_the_zbuffer(scene, options: RenderOptions, picture) -> bool:
    """The picture is the z-buffer's on every pixel but ties (tests/ties.py)."""
    found = ties.differences(scene, options, picture)
    return found["wrong"] == 0


def options(view: str, hsr: str, budget: float = 1.0) -> RenderOptions:
    return RenderOptions(size=SIZE, view=view, hsr=hsr, cull=False, hsr_budget=budget)


SOUPS = settings(max_examples=naive.examples(6), deadline=None,
                 suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.slow
@pytest.mark.parametrize("hsr", ["depthsort", "bsp"])
@SOUPS
@given(n=st.sampled_from([100, 400, 1000]), seed=st.integers(0, 2 ** 16),
       view=st.sampled_from(VIEWS))
def test_an_intersecting_soup_agrees_with_the_zbuffer_or_stops_at_its_limit(hsr, n, seed,
                                                                           view):
    scene = intersecting_soup(n, seed)
    try:
        picture = render(scene, options(view, hsr))
    except WorkLimitError as e:
        assert "--hsr-budget" in str(e) and "--hsr zbuffer" in str(e)
        return
    if hsr == "depthsort":
        assert picture.stats["depthsort"]["unresolved"] == 0
    assert agrees_with_the_zbuffer(scene, options(view, hsr), picture)


@pytest.mark.slow
def test_the_soup_that_stops_depth_sort_goes_through_right_with_more_budget():
    """400 triangles need about 9,000 splits, three times the default limit of 8 n + 64."""
    scene = intersecting_soup(400, 1)
    with pytest.raises(WorkLimitError, match=r"limit of 3,264 splits on 400 polygons"):
        render(scene, options("isometric", "depthsort"))
    picture = render(scene, options("isometric", "depthsort", budget=4))
    stats = picture.stats["depthsort"]
    assert stats["splits"] > 3264 and stats["unresolved"] == 0
    assert agrees_with_the_zbuffer(scene, options("isometric", "depthsort", 4), picture)


@pytest.mark.slow
@pytest.mark.parametrize("view, seed", [("isometric", 1), ("twopoints", 2), ("cabinet", 3)])
def test_the_1000_triangle_soup_goes_through_depth_sort_right_with_budget_16(view, seed):
    """1,000 triangles need 90,000-106,000 splits, 11-13 times the default limit of 8 n + 64:
    the default limits refuse them, --hsr-budget 16 lets them through."""
    scene = intersecting_soup(1000, seed)
    with pytest.raises(WorkLimitError, match=r"limit of 8,064 splits on 1,000 polygons"):
        render(scene, options(view, "depthsort"))
    picture = render(scene, options(view, "depthsort", budget=16))
    stats = picture.stats["depthsort"]
    assert stats["splits"] > 8 * 8064 and stats["unresolved"] == 0
    assert agrees_with_the_zbuffer(scene, options(view, "depthsort", 16), picture)


def fragment_faces(frags, points: np.ndarray):
    """The face of the visible fragment containing each point (even-odd, -1 for none), and
    each point's distance to the nearest fragment boundary (inf when none is near)."""
    face = np.full(len(points), -1, np.int64)
    dist = np.full(len(points), np.inf)
    for i in range(frags.n_fragments):
        rings = frags.rings(i)
        lo = np.min([r.min(axis=0) for r in rings], axis=0) - 1.0
        hi = np.max([r.max(axis=0) for r in rings], axis=0) + 1.0
        box = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
        p = points[box]
        odd = np.zeros(len(box), bool)
        for ring in rings:
            for (x0, y0), (x1, y1) in zip(ring, np.roll(ring, -1, axis=0)):
                crosses = (y0 > p[:, 1]) != (y1 > p[:, 1])
                with np.errstate(divide="ignore", invalid="ignore"):
                    x_at = x0 + (p[:, 1] - y0) * (x1 - x0) / (y1 - y0)
                odd ^= crosses & (p[:, 0] < x_at)
                ex, ey = x1 - x0, y1 - y0
                t = np.clip(((p[:, 0] - x0) * ex + (p[:, 1] - y0) * ey)
                            / max(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
                d = np.hypot(p[:, 0] - x0 - t * ex, p[:, 1] - y0 - t * ey)
                dist[box] = np.minimum(dist[box], d)
        face[box[odd]] = frags.face[i]
    return face, dist


@pytest.mark.slow
@pytest.mark.parametrize("n, seed", [(100, 3), (400, 5)])
@pytest.mark.parametrize("view", VIEWS)
def test_the_visible_fragments_of_an_intersecting_soup_are_the_zbuffer_faces(n, seed, view):
    """Every pixel centre farther from a fragment's boundary than snapping moves a vertex
    lies in a fragment of the face the z-buffer shows there (in none on the background)."""
    scene = intersecting_soup(n, seed)
    assert_fragments_show_the_zbuffer_faces(
        scene, RenderOptions(size=(200, 200), view=view, hsr="bsp", cull=False))


def assert_fragments_show_the_zbuffer_faces(scene, o):
    """Every pixel centre clear of a fragment boundary (more than snapping moves a vertex)
    lies in a fragment of the face the z-buffer shows there, or in none on the background."""
    frags = fragments(scene, o)
    z = render(scene, RenderOptions(**{**o.__dict__, "hsr": "zbuffer", "hsr_budget": None,
                                       "explicit": o.explicit - {"hsr_budget"}}))
    ys, xs = np.indices(z.face_id.shape).reshape(2, -1)
    face, dist = fragment_faces(frags, np.column_stack([xs + 0.5, ys + 0.5]))
    clear = dist > ties.SNAP
    assert clear.mean() > 0.9
    assert np.array_equal(face[clear], z.face_id[ys[clear], xs[clear]])


@pytest.mark.slow
@pytest.mark.parametrize("view", VIEWS)
def test_the_visible_fragments_of_the_1000_triangle_soup_are_refused_then_right_with_budget_2(
        view):
    """At the default limits the fragments stop at their pair limit with the one-line
    advice; with --hsr-budget 2 every clear pixel centre is in a fragment of the z-buffer's
    face (93k BSP pieces, 8M overlapping pairs: 12-14 s each)."""
    scene = intersecting_soup(1000, 7)
    o = RenderOptions(size=(200, 200), view=view, hsr="bsp", cull=False)
    with pytest.raises(WorkLimitError, match="overlapping pairs .* --hsr-budget"):
        fragments(scene, o)
    assert_fragments_show_the_zbuffer_faces(
        scene, RenderOptions(**{**o.__dict__, "hsr_budget": 2.0}))


def test_a_stopped_depth_sort_writes_nothing_and_says_why_in_one_line(tmp_path):
    scene = intersecting_soup(400, 1)
    obj = tmp_path / "soup.obj"
    with open(obj, "w") as fh:
        np.savetxt(fh, scene.positions, fmt="v %.17g %.17g %.17g")
        np.savetxt(fh, scene.poly_vert.reshape(-1, 3) + 1, fmt="f %d %d %d")
    out = tmp_path / "out.png"
    out.write_bytes(b"an earlier picture")
    proc = subprocess.run([str(RENDER), obj, "--up-axis", "+z", "--hsr", "depthsort",
                           "--no-cull", "--size", "400x400", "-o", out],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "limit of 3,264 splits" in lines[0], proc.stderr
    assert "--hsr-budget" in lines[0] and "Traceback" not in proc.stderr
    assert out.read_bytes() == b"an earlier picture"


# ---- every shared model: the object-space pictures are the z-buffer's, up to ties ---------

MODELS = ["assimp-concave-polygon/concave_polygon.obj", "assimp-spider/spider.obj",
          "khronos-box/Box.glb", "khronos-box-textured/BoxTextured.glb",
          "khronos-box-vertex-colors/BoxVertexColors.glb", "khronos-duck/Duck.glb",
          "khronos-negative-scale-test/NegativeScaleTest.glb",
          "khronos-suzanne/Suzanne.gltf", "spot/spot_quadrangulated.obj",
          "spot/spot_triangulated.obj", "stanford-bunny/stanford-bunny.obj",
          "utah-teapot/teapot.obj"]


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_bsp_and_depth_sort_draw_every_model_as_the_zbuffer_does_up_to_ties(models, model):
    from vrender.renderer.load import load_scene

    scene = load_scene(str(models / model))
    refused = set()
    for view in VIEWS:
        for hsr in ("bsp", "depthsort"):
            try:
                found = ties.differences(scene, RenderOptions(size=SIZE, view=view, hsr=hsr))
            except WorkLimitError as e:
                assert "--hsr zbuffer" in str(e) and "--hsr-budget" in str(e)
                refused.add((view, hsr))
                continue
            assert found["wrong"] == 0, (view, hsr, found)
            # ties are rare: a pixel centre within 1/360 px of an edge, or depths that close
            assert found["pixels"] <= 40, (view, hsr, found)
    assert refused == REFUSED.get(model, set())


#: the models whose sorts the default limits stop, by view and backend: none (the 7,724
#: polygons of NegativeScaleTest, stacks of overlapping sheets, seen from twopoints, take
#: depth-sort 7e7 of the 3.2e8 steps allowed, and come out as the z-buffer draws them)
REFUSED: dict[str, set] = {}
