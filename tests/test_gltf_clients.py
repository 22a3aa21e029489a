"""glTF scenes through the vector and 3D outputs, read by programs we did not write: the
Khronos boards' VRML97 and X3D load without a complaint in tovrmlx3d and Coin3D's strict
reader (PixelTextures of baked factors, unlit materials as emissive colours, solid for
single-sided materials), and an SVG of the unlit board drawn by resvg shows the encoded
factors our PNG shows."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import client_tools as ct
from vrender.renderer.export.output import write_atomic
from vrender.renderer.load import load_scene
from vrender.renderer.options import RenderOptions
from vrender.renderer.pipeline import export, render

pytestmark = pytest.mark.client

FRONT = dict(up_axis="+z", vpn=(0.0, 0.0, 1.0), vuv=(0.0, 1.0, 0.0), projection="parallel",
             size=(320, 240))
BOARDS = ["khronos-unlit-test/UnlitTest.glb", "khronos-vertex-color-test/VertexColorTest.glb",
          "khronos-texture-settings-test/TextureSettingsTest.glb",
          "khronos-multi-uv-test/MultiUVTest.glb"]


def scene_of(own_models, board):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_scene(str(own_models / board))


def write(scene, path, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the nearest-value notes are tested elsewhere
        data, _ = export(scene, RenderOptions(**{**FRONT, **options}))
    write_atomic(path, data)  # a 3D file's textures beside it
    return path


@pytest.mark.parametrize("board", BOARDS)
def test_a_boards_vrml_and_x3d_load_without_a_complaint(own_models, tmp_path, board):
    scene = scene_of(own_models, board)
    wrl = write(scene, tmp_path / "board.wrl", format="vrml")
    assert ct.tovrmlx3d(wrl) == []
    problems, triangles = ct.coin(wrl)
    assert problems == [] and triangles == scene.n_triangles()
    assert ct.tovrmlx3d(write(scene, tmp_path / "board.x3d", format="x3d")) == []


def test_the_unlit_boards_svg_drawn_by_resvg_is_our_picture(own_models, tmp_path):
    scene = scene_of(own_models, "khronos-unlit-test/UnlitTest.glb")
    svg = write(scene, tmp_path / "unlit.svg", format="svg", hsr="bsp", shading="flat")
    ct.resvg(svg, tmp_path / "unlit.png")
    drawn = ct.load_rgb(tmp_path / "unlit.png")
    ours = render(scene, RenderOptions(**FRONT, shading="flat")).rgba[..., :3]
    assert ct.mismatch(drawn, ours.astype(drawn.dtype)) < ct.INTERIOR_TOLERANCE
    # and both hold the encoded factors
    for colour in ((255, 128, 0), (0, 128, 255)):
        assert (np.abs(drawn.astype(int) - colour).max(axis=2) <= 1).sum() > 2000
