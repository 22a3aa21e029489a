"""Textured models in vector drawings, read by third-party clients: the SVG rasterised by
resvg, the PDF by poppler and the SWF played by Ruffle show the PNG's picture (its mean
colour over the model within 10 levels, and ``render diff`` within 24 levels on all but 2 %
of the pixels), in the default view and in a perspective one, where a face is drawn as
triangles each placed within a third of a pixel."""
import warnings
from pathlib import Path

import numpy as np
import pytest

import client_tools as ct
from vrender.cli.main import main
from vrender.renderer import pipeline
from vrender.renderer.export.vector import ApproximationWarning
from vrender.renderer.load import load_scene
from vrender.renderer.options import render_options
from vrender.renderer.tolerance import TOL

MODELS = Path(__file__).resolve().parents[2] / "shared" / "models"  # as conftest.py
TESTS = Path(__file__).resolve().parent / "models"
CASES = {
    "duck": [str(MODELS / "khronos-duck" / "Duck.glb")],
    "milk-truck": [str(TESTS / "khronos-cesium-milk-truck" / "CesiumMilkTruck.glb")],
    "spot": [str(MODELS / "spot" / "spot_triangulated.obj"),
             "--texture", str(MODELS / "spot" / "spot_texture.png")],
}
#: how far the drawings may be from the PNG: the clients' own filters and anti-aliasing
#: move texture detail and edges by a fraction of a pixel, which a sharp edge turns into
#: a large difference on one pixel
CHANNEL_TOL, MAX_BAD, MAX_RMS = 24, 0.02, 16.0
MEAN_LEVELS = 10


def _render(out: Path, case: str, *args) -> None:
    assert main([*CASES[case], *args, "-q", "-o", str(out)]) in (0, None)


def _diff(expected: Path, actual: Path) -> None:
    code = main(["diff", str(expected), str(actual), "--channel-tol", str(CHANNEL_TOL),
                 "--max-bad-fraction", str(MAX_BAD), "--max-rms", str(MAX_RMS)])
    assert code in (0, None), f"{actual.name} differs from {expected.name}"


def _mean_gap(expected: Path, actual: Path) -> float:
    ref, img = ct.load_rgb(expected), ct.load_rgb(actual)
    model = np.abs(ref - 255.0).max(axis=2) > 0
    assert model.mean() > 0.05
    return float(np.abs(ref[model].mean(axis=0) - img[model].mean(axis=0)).max())


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """Each case's PNG and its SVG, PDF and SWF as the clients draw them, in the default
    view with the default options and in two-point perspective with flat shading and no
    lines (smooth
    shading is one light per face in a drawing: that approximation is the default view's,
    this one's is the placing of the triangles)."""
    out = tmp_path_factory.mktemp("textures")
    shots, movies = {}, []
    for case in CASES:
        for view in ("default", "twopoints"):
            args = [] if view == "default" else ["--view", view, "--shading", "flat",
                                                 "--no-edges"]
            stem = out / f"{case}-{view}"
            # the picture anti-aliased as the clients draw (4 x 4 samples a pixel)
            _render(stem.with_suffix(".png"), case, *args, "--ssaa", "4")
            for ext in ("svg", "pdf", "swf"):
                _render(stem.with_suffix(f".{ext}"), case, *args)
            ct.resvg(stem.with_suffix(".svg"), out / f"{stem.name}.resvg.png")
            ct.pdftoppm(stem.with_suffix(".pdf"), out / f"{stem.name}.poppler.png")
            movies.append(stem.with_suffix(".swf"))
            shots[case, view] = stem
    played = ct.ruffle(movies, out / "ruffle")
    return shots, played


@pytest.mark.parametrize("view", ["default", "twopoints"])
@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("client", ["resvg", "poppler", "ruffle"])
def test_the_drawing_shows_the_pictures_textures(drawn, case, view, client):
    shots, played = drawn
    stem = shots[case, view]
    if client == "ruffle":
        movie = played[stem.with_suffix(".swf").name]
        assert movie["problems"] == []
        shot = Path(movie["png"])
    else:
        shot = stem.parent / f"{stem.name}.{client}.png"
    png = stem.with_suffix(".png")
    assert _mean_gap(png, shot) <= MEAN_LEVELS
    _diff(png, shot)


def test_a_textured_drawing_was_white_before_and_now_holds_its_texture(drawn):
    """The fills alone (``--vector-textures mean``) are the textures' mean colours; the
    images are what bring the PNG's detail: the drawing with them is nearer the PNG."""
    shots, _ = drawn
    stem = shots["milk-truck", "default"]
    mean_svg = stem.parent / "mean.svg"
    _render(mean_svg, "milk-truck", "--vector-textures", "mean")
    assert b"<image" not in mean_svg.read_bytes()
    assert b"<image" in stem.with_suffix(".svg").read_bytes()
    ct.resvg(mean_svg, stem.parent / "mean.resvg.png")
    ref = ct.load_rgb(stem.with_suffix(".png"))
    with_images = ct.load_rgb(stem.parent / f"{stem.name}.resvg.png")
    means_only = ct.load_rgb(stem.parent / "mean.resvg.png")
    bad = [(np.abs(img - ref).max(axis=2) > CHANNEL_TOL).mean()
           for img in (with_images, means_only)]
    assert bad[0] <= MAX_BAD < bad[1]
    assert mean_svg.stat().st_size < stem.with_suffix(".svg").stat().st_size / 3


def test_perspective_faces_are_placed_within_a_pixel():
    """In two-point perspective the truck's faces are drawn as triangles whose affine maps
    are within a third of a pixel of the texture's true place (``TOL``), and the strips of
    faces whose texture coordinates meet in a line within a pixel: no image is further
    off. In a parallel view every face is one image, exactly placed."""
    scene = load_scene(CASES["milk-truck"][0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ApproximationWarning)   # Gouraud, flattened
        flat = pipeline.vector_picture(scene, render_options(format="svg"))
        bent = pipeline.vector_picture(scene, render_options(format="svg", view="twopoints"))
    assert np.isnan(flat.textures.triangle).all()
    assert flat.textures.worst < 1e-6
    own = np.isfinite(bent.textures.triangle[:, 0, 0])
    assert own.sum() > 2 * len(np.unique(bent.textures.path[own]))   # faces cut in several
    assert bent.textures.worst <= 1.0
