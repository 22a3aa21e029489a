"""The vector drawings' lines, rasterised by third-party clients (resvg, librsvg, poppler), lie
where the PNG draws its outlines: each line pixel of either within 2 pixels of one of the
other's, for at least 9 in 10 of them, in three views of the house, the jewel and the
teapot."""
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import client_tools as ct
from vrender.cli.main import main

MODELS = Path(__file__).resolve().parents[2] / "shared" / "models"  # as conftest.py
SCENES = {"house": ["house"], "jewel": ["jewel"],
          "teapot": [str(MODELS / "utah-teapot" / "teapot.obj"), "--edges"]}
VIEWS = ["isometric", "cabinet", "dimetric"]
SIZE = "400x300"
#: a pixel is a line pixel when its channels are this far from the white background (of 765)
INK = 120


def _line_pixels(png: Path) -> np.ndarray:
    img = np.asarray(Image.open(png).convert("RGBA"), np.float64)
    # over white, as the drawings' background is
    rgb = img[..., :3] * img[..., 3:] / 255 + 255 * (1 - img[..., 3:] / 255)
    return (765 - rgb.sum(axis=2)) > INK


def _near(a: np.ndarray, b: np.ndarray, r: int = 2) -> float:
    """The fraction of a's pixels within r pixels (a disc) of one of b's."""
    grown = np.zeros_like(b)
    h, w = b.shape
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            if dx * dx + dy * dy > r * r:
                continue
            grown[max(dy, 0):h + min(dy, 0), max(dx, 0):w + min(dx, 0)] |= \
                b[max(-dy, 0):h + min(-dy, 0), max(-dx, 0):w + min(-dx, 0)]
    return float((a & grown).sum() / max(a.sum(), 1))


def _render(path: Path, scene: list, *args):
    assert main([*scene, *args, "--size", SIZE, "-q", "-o", str(path)]) in (0, None)


@pytest.mark.parametrize("view", VIEWS)
@pytest.mark.parametrize("name", list(SCENES))
def test_vector_lines_are_where_the_picture_draws_its_outlines(tmp_path, name, view):
    scene = SCENES[name]
    if name == "teapot" and not Path(scene[0]).exists():
        pytest.fail(f"the model {scene[0]} is missing")
    _render(tmp_path / "p.png", scene, "--view", view, "--lines-only")
    reference = _line_pixels(tmp_path / "p.png")
    assert reference.sum() > 500
    _render(tmp_path / "d.svg", scene, "--view", view, "--lines-only")
    _render(tmp_path / "d.pdf", scene, "--view", view, "--lines-only")
    drawn = {}
    ct.resvg(tmp_path / "d.svg", tmp_path / "resvg.png")
    ct.rsvg(tmp_path / "d.svg", tmp_path / "rsvg.png")
    ct.pdftoppm(tmp_path / "d.pdf", tmp_path / "poppler.png")
    for client in ("resvg", "rsvg", "poppler"):
        drawn[client] = _line_pixels(tmp_path / f"{client}.png")
    for client, lines in drawn.items():
        assert lines.shape == reference.shape
        found, kept = _near(reference, lines), _near(lines, reference)
        assert found >= 0.9 and kept >= 0.9, (client, found, kept)
