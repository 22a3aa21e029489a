"""Our vector and 3D files read by programs we did not write (SPEC §7).

Every built-in scene is written as SVG, PDF, SWF, VRML97 and X3D, and each file is opened by
real clients (tests/client_tools.py): its picture must match our PNG of the same view on all
but edge pixels (SVG drawn by resvg and by librsvg, PDF by poppler, SWF by Ruffle), or have
the same silhouette (VRML and X3D from their viewpoint in view3dscene: intersection over
union at least 0.9, also for the parallel and oblique views), and no client may report an
error or a warning.

A vector fill is one colour: smooth shading is drawn with each face's flat colour and a
texture with its material's diffuse colour, the documented approximations of
renderer/export/vector.py (each warns). So a vector picture is compared with the PNG in flat
shading, and the vector pictures of textured scenes by their silhouettes (intersection over
union at least 0.95 against the PNG's: the quads are small, so their one-pixel rims weigh). The renders and the client runs are made once per module and shared by
the tests, one Chromium session for all the movies.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import client_tools as ct
import vrender
from scene_features import feature_scene
from vrender.cli.main import main
from vrender.renderer.stages.view import standard_view
from vrender.scenes import build, builtin_names

pytestmark = pytest.mark.client

SIZE = (400, 300)
#: a background no built-in scene uses, so that silhouettes separate from it in any light
MAGENTA = (1.0, 0.0, 1.0)
#: every built-in scene in the default view, and the house in a perspective and an oblique one
CASES = [(name, "isometric") for name in builtin_names()] + [
    ("house", "threepoints"), ("house", "cabinet"), ("house", "centralCavalier")]
#: scenes whose vector pictures approximate textures by a colour: compared by silhouette
TEXTURED = {name for name in builtin_names()
            if any(m.texture is not None for m in build(name).materials)}
#: Figure 10.55 (Script 10.8.7): the house in three views as translucent cyan with 5 px lines
FIGURE_10_55 = ["--vector", "painter", "--fill", "0,1,1,0.5", "--line-color", "black",
                "--line-width", "5"]


def ids(case):
    return f"{case[0]}-{case[1]}"


def render(*args):
    code = main([str(a) for a in args] + ["--quiet"])
    assert code == 0, f"render {' '.join(map(str, args))} exited {code}"


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    """Every file of this module: pictures, vector files, 3D files, and the movies."""
    d = tmp_path_factory.mktemp("clients")
    size = f"{SIZE[0]}x{SIZE[1]}"
    for scene, view in CASES:
        stem = d / f"{scene}-{view}"
        # each format with its default backend: z-buffer for the picture, depth-sort for
        # the vector files
        for ext in ("png", "svg", "pdf", "swf"):
            render(scene, "--view", view, "--size", size, "-o", f"{stem}.{ext}")
        # what a vector picture draws: flat colours
        render(scene, "--view", view, "--size", size, "--shading", "flat", "-o",
               f"{stem}-flat.png")
        render(scene, "--view", view, "--hsr", "bsp", "--size", size, "-o",
               f"{stem}-bsp.svg")
        for ext in ("wrl", "x3d", "x3dv"):
            render(scene, "--view", view, "--size", size, "--background", "magenta",
                   "-o", f"{stem}.{ext}")
        # a perspective has no parallel camera to add: --vrml-ortho, which would do nothing
        # there, is refused, and its file is the plain one
        ortho = [] if standard_view(view).is_perspective else ["--vrml-ortho"]
        render(scene, "--view", view, "--size", size, "--background", "magenta",
               *ortho, "-o", f"{stem}-ortho.wrl")
        render(scene, "--view", view, "--hsr", "bsp", "--size", size,
               "--background", "magenta", "-o", f"{stem}-magenta.png")
    for n, view in enumerate(("threepoints", "isometric", "cabinet"), start=1):
        render("house", "--view", view, "--hsr", "bsp", "--size", size, *FIGURE_10_55,
               "-o", d / f"house{n}.swf")
        render("house", "--view", view, "--hsr", "bsp", "--size", size, *FIGURE_10_55,
               "-o", d / f"house{n}.svg")
    render("house", "--view", "isometric,cabinet,threepoints", "--frame-rate", "2",
           "--size", size, "-o", d / "three-views.swf")
    features = feature_scene(d / "checker.png")
    for ext in ("wrl", "x3d", "x3dv"):
        vrender.export(features, d / f"features.{ext}", view="dimetric", size=SIZE)
    return d


@pytest.fixture(scope="module")
def ruffle(out) -> dict:
    movies = sorted(out.glob("*.swf"))
    return ct.ruffle(movies, out)


@pytest.fixture(scope="module")
def browsed(out) -> dict:
    """view3dscene's screenshot and complaints for every 3D file (two at a time)."""
    files = sorted(p for ext in ("wrl", "x3d", "x3dv") for p in out.glob(f"*.{ext}"))
    with ThreadPoolExecutor(max_workers=2) as pool:
        shots = {f.name: pool.submit(ct.view3dscene, f, f.with_suffix(f.suffix + ".png"),
                                     SIZE) for f in files}
    return {name: future.result() for name, future in shots.items()}


def _grown(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one pixel (its 8 neighbours)."""
    out = mask.copy()
    h, w = mask.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out[max(dy, 0):h + min(dy, 0), max(dx, 0):w + min(dx, 0)] |= \
                mask[max(-dy, 0):h + min(-dy, 0), max(-dx, 0):w + min(-dx, 0)]
    return out


def matches_the_png(drawn, out, case) -> bool:
    """The vector picture ``drawn`` agrees with our flat PNG of the case on all but edge
    pixels, or for a textured scene has its silhouette."""
    ref = ct.load_rgb(out / f"{ids(case)}-flat.png")
    if case[0] in TEXTURED:
        # the drawing's lines are strokes centred on the outline, half a line width beyond
        # the silhouette the PNG draws its outlines inside: the ring of drawn pixels within
        # one pixel outside the PNG's silhouette is left out (farther ones count against)
        mine = ct.silhouette(drawn, (1.0, 1.0, 1.0))
        theirs = ct.silhouette(ref, (1.0, 1.0, 1.0))
        beyond = mine & ~_grown(theirs)
        return ct.iou((mine & theirs) | beyond, theirs) >= 0.95
    return ct.mismatch(drawn, ref) < ct.INTERIOR_TOLERANCE


# ---- SVG and PDF ----------------------------------------------------------------------------

@pytest.mark.parametrize("case", CASES, ids=ids)
@pytest.mark.parametrize("client", ["resvg", "rsvg"])
def test_svg_drawn_by_an_independent_renderer_matches_the_png(out, case, client):
    stem = out / ids(case)
    drawn = out / f"{ids(case)}.svg.{client}.png"
    getattr(ct, client)(stem.with_suffix(".svg"), drawn)
    picture = ct.load_rgb(drawn)
    assert picture.shape[:2] == (SIZE[1], SIZE[0])
    assert matches_the_png(picture, out, case)


@pytest.mark.parametrize("case", CASES, ids=ids)
def test_svg_of_the_bsp_backend_matches_the_png(out, case):
    drawn = out / f"{ids(case)}-bsp.svg.png"
    ct.resvg(out / f"{ids(case)}-bsp.svg", drawn)
    assert matches_the_png(ct.load_rgb(drawn), out, case)


@pytest.mark.parametrize("case", CASES, ids=ids)
def test_pdf_drawn_by_poppler_matches_the_png(out, case):
    stem = out / ids(case)
    drawn = out / f"{ids(case)}.pdf.png"
    ct.pdftoppm(stem.with_suffix(".pdf"), drawn)
    picture = ct.load_rgb(drawn)
    assert picture.shape[:2] == (SIZE[1], SIZE[0])
    assert matches_the_png(picture, out, case)


# ---- SWF ------------------------------------------------------------------------------------

def test_every_movie_plays_in_ruffle_without_a_warning(ruffle):
    assert len(ruffle) == len(CASES) + 4
    for name, r in ruffle.items():
        assert r["problems"] == [], name
        assert (r["metadata"]["width"], r["metadata"]["height"]) == SIZE, name


@pytest.mark.parametrize("case", CASES, ids=ids)
def test_swf_played_by_ruffle_matches_the_png(out, ruffle, case):
    shot = ct.load_rgb(ruffle[f"{ids(case)}.swf"]["png"])
    assert matches_the_png(shot, out, case)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_figure_10_55_movies_draw_the_translucent_painter_picture_of_the_svg(out, ruffle, n):
    """Script 10.8.7's house1..3.swf in Ruffle against the same picture as SVG in resvg."""
    ct.resvg(out / f"house{n}.svg", out / f"house{n}.svg.png")
    shot = ct.load_rgb(ruffle[f"house{n}.swf"]["png"])
    assert ct.mismatch(shot, ct.load_rgb(out / f"house{n}.svg.png")) < ct.INTERIOR_TOLERANCE


def test_several_views_are_the_frames_of_one_movie(ruffle):
    meta = ruffle["three-views.swf"]["metadata"]
    assert meta["numFrames"] == 3
    assert meta["frameRate"] == 2


# ---- VRML97 and X3D -------------------------------------------------------------------------

@pytest.mark.parametrize("case", CASES, ids=ids)
def test_vrml_parses_in_tovrmlx3d_and_in_coin3d_strictly(out, case):
    scene, _ = case
    wrl = out / f"{ids(case)}.wrl"
    assert ct.tovrmlx3d(wrl) == []
    problems, triangles = ct.coin(wrl)
    assert problems == []
    assert triangles == build(scene).n_triangles()


@pytest.mark.parametrize("ext", ["wrl", "x3d", "x3dv", "ortho.wrl"])
@pytest.mark.parametrize("case", CASES, ids=ids)
def test_3d_file_seen_from_its_viewpoint_in_view3dscene_has_the_silhouette_of_the_png(
        out, browsed, case, ext):
    name = f"{ids(case)}{'-' if ext == 'ortho.wrl' else '.'}{ext}"
    assert browsed[name] == []
    shot = ct.load_rgb(out / f"{name}.png")
    ours = ct.load_rgb(out / f"{ids(case)}-magenta.png")
    assert ct.iou(ct.silhouette(shot, MAGENTA), ct.silhouette(ours, MAGENTA)) >= \
        ct.SILHOUETTE_IOU


@pytest.mark.parametrize("case", CASES, ids=ids)
def test_x3d_parses_in_tovrmlx3d(out, case):
    for ext in ("x3d", "x3dv"):
        assert ct.tovrmlx3d(out / f"{ids(case)}.{ext}") == []


def test_x3d_holds_the_orthoviewpoint_of_a_parallel_view(out):
    for ext in ("x3d", "x3dv"):
        assert "OrthoViewpoint" in (out / f"house-isometric.{ext}").read_text()
        assert "OrthoViewpoint" not in (out / f"house-threepoints.{ext}").read_text()


def test_vrml_ortho_is_refused_by_a_strict_vrml97_reader_as_its_help_says(out):
    problems, _ = ct.coin(out / "house-isometric-ortho.wrl")
    assert any("OrthoViewpoint" in p for p in problems)


@pytest.mark.parametrize("ext", ["wrl", "x3d", "x3dv"])
def test_everything_the_scene_model_holds_loads_without_a_warning(out, browsed, ext):
    """Parts, every Material field, an ImageTexture and a PixelTexture with their
    TextureTransform, colours, normals and uv per vertex, the three kinds of light."""
    path = out / f"features.{ext}"
    assert ct.tovrmlx3d(path) == []
    assert browsed[path.name] == []
    if ext == "wrl":
        problems, triangles = ct.coin(path)
        assert problems == [] and triangles == 24
