"""The three hidden-surface backends agree through the whole pipeline (SPEC §5): on the house
in all fifteen views and on third-party models, depth-sort and BSP pictures equal the
z-buffer picture except on silhouette-edge pixels; the exact visible fragments cover what the
z-buffer covers and never overlap."""
import numpy as np
import pytest
import pyclipper

from vrender.renderer.load import load_scene
from vrender.renderer.pipeline import RenderOptions, fragments, render
from vrender.renderer.stages.view import STANDARD_VIEWS

SIZE = (160, 120)


def edge_pixels(face_id: np.ndarray) -> np.ndarray:
    """Pixels with a 4-neighbour showing another face (or the background)."""
    edge = np.zeros(face_id.shape, bool)
    edge[1:] |= face_id[1:] != face_id[:-1]
    edge[:-1] |= face_id[:-1] != face_id[1:]
    edge[:, 1:] |= face_id[:, 1:] != face_id[:, :-1]
    edge[:, :-1] |= face_id[:, :-1] != face_id[:, 1:]
    return edge


def disagreement(a, b) -> float:
    """Share of the non-edge pixels (edges of either picture) where the visible face differs."""
    core = ~(edge_pixels(a.face_id) | edge_pixels(b.face_id))
    assert (a.face_id >= 0).mean() > 0.05, "nearly nothing drawn"
    assert len(np.unique(a.face_id)) > 5, "too few faces to compare"
    return float(((a.face_id != b.face_id) & core).sum() / max(core.sum(), 1))


@pytest.fixture(scope="module")
def house():
    return load_scene("house")


@pytest.mark.parametrize("view", list(STANDARD_VIEWS))
@pytest.mark.parametrize("hsr", ["depthsort", "bsp"])
def test_object_space_backends_match_the_z_buffer_on_the_house(house, view, hsr):
    z = render(house, RenderOptions(view=view, size=SIZE))
    other = render(house, RenderOptions(view=view, size=SIZE, hsr=hsr))
    assert disagreement(z, other) == 0.0


MODELS = ["khronos-duck/Duck.glb", "utah-teapot/teapot.obj"]


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("view", ["isometric", "threepoints", "cabinet"])
@pytest.mark.parametrize("hsr", ["depthsort", "bsp"])
def test_object_space_backends_match_the_z_buffer_on_models(models, model, view, hsr):
    scene = load_scene(str(models / model))
    opts = dict(view=view, size=(200, 150), cull=False)
    z = render(scene, RenderOptions(**opts))
    other = render(scene, RenderOptions(hsr=hsr, **opts))
    assert disagreement(z, other) < 0.002


def rings_area(frags, i):
    return abs(sum(pyclipper.Area(np.round(r * 2 ** 16).astype(np.int64).tolist())
                   for r in frags.rings(i))) / 2 ** 32


@pytest.mark.parametrize("view", ["isometric", "twopoints", "centralCavalier", "orthoy"])
@pytest.mark.parametrize("hsr", ["bsp", "depthsort"])
def test_fragments_cover_what_the_z_buffer_covers_without_overlap(house, view, hsr):
    opts = RenderOptions(view=view, size=SIZE, hsr=hsr)
    frags = fragments(house, opts)
    z = render(house, RenderOptions(view=view, size=SIZE))
    covered = (z.face_id >= 0).sum()
    edges = (edge_pixels(z.face_id >= 0) & (z.face_id >= 0)).sum()
    area = float(np.sum(frags.areas()))
    # the exact area and the pixel count differ by at most the pixels along the boundary
    assert abs(area - covered) <= edges + 1
    # fragments never overlap: the union's area is the sum of the areas
    pc = pyclipper.Pyclipper()
    for i in range(frags.n_fragments):
        for ring in frags.rings(i):
            pc.AddPath(np.round(ring * 2 ** 10).astype(np.int64).tolist(), pyclipper.PT_SUBJECT,
                       True)
    union = pc.Execute(pyclipper.CT_UNION, pyclipper.PFT_EVENODD, pyclipper.PFT_EVENODD)
    union_area = sum(pyclipper.Area(p) for p in union) / 2 ** 20
    assert union_area == pytest.approx(area, rel=1e-4, abs=1.0)


def test_fragments_are_the_visible_faces(house):
    opts = RenderOptions(view="isometric", size=SIZE, hsr="bsp")
    frags = fragments(house, opts)
    z = render(house, RenderOptions(view="isometric", size=SIZE))
    # a pixel centre well inside a fragment shows that fragment's face in the z-buffer
    core = ~edge_pixels(z.face_id)
    ys, xs = np.nonzero(core & (z.face_id >= 0))
    pts = np.c_[xs + 0.5, ys + 0.5]
    checked = 0
    for i in range(frags.n_fragments):
        outer = frags.rings(i)[0]
        inside = pyclipper_inside(pts, frags.rings(i))
        if inside.any():
            assert np.all(z.face_id[ys[inside], xs[inside]] == frags.face[i])
            checked += inside.sum()
    assert checked > 0.9 * len(pts)
    assert outer.shape[1] == 2


def pyclipper_inside(pts, rings):
    """Even-odd point-in-rings test (the SVG fill rule of the fragments)."""
    inside = np.zeros(len(pts), bool)
    for ring in rings:
        x, y = ring[:, 0], ring[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        for k in range(len(ring)):
            crosses = (y[k] > pts[:, 1]) != (yn[k] > pts[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = x[k] + (pts[:, 1] - y[k]) * (xn[k] - x[k]) / (yn[k] - y[k])
            inside ^= crosses & (pts[:, 0] < xc)
    return inside


def test_one_bsp_tree_serves_every_view_of_a_scene(monkeypatch):
    from vrender.renderer.hsr import bsp

    scene = load_scene("house")
    builds = []
    original = bsp.BSPTree.build.__func__

    def counting(cls, *a, **k):
        builds.append(1)
        return original(cls, *a, **k)

    monkeypatch.setattr(bsp.BSPTree, "build", classmethod(counting))
    for view in ("isometric", "twopoints", "cabinet", "orthoz"):
        r = render(scene, RenderOptions(view=view, size=(64, 48), hsr="bsp"))
        assert r.stats["bsp"]["nodes"] > 0
    assert len(builds) == 1
