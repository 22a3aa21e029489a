"""VRML and X3D textures as image files beside the scene file (SPEC §7): each image once with
its own bytes, the folder written whole or not at all, never over a folder this renderer did
not write, listed in a batch's state; view3dscene shows the milk truck textured. And the
edge lines of --edges, which every client reads and view3dscene draws."""
from __future__ import annotations

import json
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import client_tools as ct
import vrender
from vrender.renderer.errors import RenderError
from vrender.renderer.export import output
from vrender.renderer.jobs.state import STATE_NAME

HERE = Path(__file__).resolve().parent
TRUCK = HERE / "models" / "khronos-cesium-milk-truck" / "CesiumMilkTruck.glb"
RENDER = [sys.executable, "-m", "vrender.cli.main"]


def glb_images(path: Path) -> list:
    """The encoded bytes of every image of a .glb (its buffer views)."""
    data = path.read_bytes()
    length = struct.unpack("<I", data[12:16])[0]
    doc = json.loads(data[20:20 + length])
    binary = data[20 + length + 8:]
    views = doc["bufferViews"]
    return [binary[views[i["bufferView"]].get("byteOffset", 0):][:views[i["bufferView"]]
                                                                  ["byteLength"]]
            for i in doc["images"]]


@pytest.fixture(scope="module")
def truck(tmp_path_factory):
    d = tmp_path_factory.mktemp("truck")
    scene = vrender.load(TRUCK)
    for ext in ("wrl", "x3d"):
        vrender.export(scene, d / f"truck.{ext}", size=(400, 300))
    vrender.export(scene, d / "truck.png", size=(400, 300))
    return d


def test_the_truck_and_its_texture_files_are_at_most_1_5_times_the_glb(truck):
    (jpeg,) = glb_images(TRUCK)
    files = sorted(p.name for p in (truck / "truck_textures").iterdir())
    assert files == [output.FOLDER_LIST, "truck.jpg"]
    # the one image, once, with the bytes the .glb holds: a JPEG stays a JPEG
    assert (truck / "truck_textures" / "truck.jpg").read_bytes() == jpeg
    for ext in ("wrl", "x3d"):
        text = (truck / f"truck.{ext}").read_text()
        total = (truck / f"truck.{ext}").stat().st_size + len(jpeg)
        assert total <= 1.5 * TRUCK.stat().st_size, (ext, total)
        # two materials read the image: one ImageTexture, DEF'd, then USE'd
        assert text.count("truck_textures/truck.jpg") == 1
        assert "USE truck_texture" in text or 'USE="truck_texture"' in text
        assert "PixelTexture" not in text


@pytest.mark.parametrize("ext", ["wrl", "x3d"])
def test_view3dscene_shows_the_truck_textured(truck, ext):
    shot = truck / f"truck.{ext}.png"
    assert ct.view3dscene(truck / f"truck.{ext}", shot) == []
    # the logo's blue and green are only in the texture: an untextured truck is white,
    # grey and dark green (none of it counts here); view3dscene's viewpoint frames the truck
    # a little smaller than our fitted picture (the logo covers 3.1 % of its screenshot,
    # 5.1 % of our PNG)
    def logo(img):
        r, g, b = (img[..., k].astype(int) for k in range(3))
        return ((b - r > 60) | (g - r > 40) & (g - b > 20)).mean()
    ours, theirs = logo(ct.load_rgb(truck / "truck.png")), logo(ct.load_rgb(shot))
    assert ours > 0.03 and theirs > 0.4 * ours, (ours, theirs)


def features(tmp_path):
    from scene_features import feature_scene

    return feature_scene(tmp_path / "checker.png")


def test_a_folder_this_renderer_did_not_write_is_never_replaced(tmp_path):
    scene = features(tmp_path)
    mine = tmp_path / "boxes_textures"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    with pytest.raises(RenderError, match="did not write it; refusing to overwrite"):
        vrender.export(scene, tmp_path / "boxes.wrl")
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    assert not (tmp_path / "boxes.wrl").exists()
    # a folder it wrote, in which a file was changed or added since, is not its own either
    shutil.rmtree(mine)
    vrender.export(scene, tmp_path / "boxes.wrl")
    (mine / "checker.png").write_bytes(b"edited")
    with pytest.raises(RenderError, match="holds checker.png, which this renderer did not"):
        vrender.export(scene, tmp_path / "boxes.wrl")
    assert (mine / "checker.png").read_bytes() == b"edited"
    (mine / "checker.png").unlink()
    (mine / "extra.png").write_bytes(b"x")
    with pytest.raises(RenderError, match="holds extra.png"):
        vrender.export(scene, tmp_path / "boxes.wrl")


def test_its_own_folder_is_replaced_whole_and_nothing_is_left_over(tmp_path):
    scene = features(tmp_path)
    vrender.export(scene, tmp_path / "boxes.wrl")
    vrender.export(scene, tmp_path / "boxes.wrl", view="cabinet")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["boxes.wrl", "boxes_textures",
                                                          "checker.png"]


def test_a_failed_write_of_the_file_leaves_the_old_folder_and_file(tmp_path, monkeypatch):
    scene = features(tmp_path)
    vrender.export(scene, tmp_path / "boxes.wrl")
    before = {p.name: p.read_bytes() for p in (tmp_path / "boxes_textures").iterdir()}
    wrl = (tmp_path / "boxes.wrl").read_bytes()

    def full_disk(*args, **kw):
        raise RenderError("boxes.wrl: cannot write (No space left on device)")

    monkeypatch.setattr(output, "_write_unnamed", full_disk)
    with pytest.raises(RenderError, match="No space left"):
        vrender.export(scene, tmp_path / "boxes.wrl", view="cabinet")
    assert {p.name: p.read_bytes() for p in (tmp_path / "boxes_textures").iterdir()} == before
    assert (tmp_path / "boxes.wrl").read_bytes() == wrl
    assert sorted(p.name for p in tmp_path.iterdir()) == ["boxes.wrl", "boxes_textures",
                                                          "checker.png"]


def test_standard_output_holds_the_textures_in_the_file(tmp_path, models):
    obj = models / "assimp-spider" / "spider.obj"
    p = subprocess.run(RENDER + [str(obj), "--format", "vrml", "-o", "-"], cwd=tmp_path,
                       capture_output=True, timeout=300)
    assert p.returncode == 0, p.stderr[-500:]
    assert b"PixelTexture {" in p.stdout and b"ImageTexture" not in p.stdout
    assert list(tmp_path.iterdir()) == []


def test_a_batch_lists_the_texture_files_and_redoes_a_job_whose_textures_changed(
        tmp_path, models):
    shutil.copytree(models / "assimp-spider", tmp_path / "spider")
    (tmp_path / "manifest.toml").write_text(
        'scenes = ["spider/spider.obj"]\nviews = ["isometric"]\n'
        'output = "out/{scene}.wrl"\n')

    def batch():
        p = subprocess.run(RENDER + ["batch", "manifest.toml"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-500:]
        return p.stderr

    assert "1 done" in batch()
    state = json.loads((tmp_path / "out" / STATE_NAME).read_text())
    beside = state["outputs"]["spider.wrl"]["beside"]
    folder = tmp_path / "out" / "spider_textures"
    images = sorted(p.name for p in folder.iterdir() if p.name != output.FOLDER_LIST)
    assert images and sorted(beside) == [f"spider_textures/{n}" for n in images]
    # each is the spider's own image file, byte for byte
    for n in images:
        assert (folder / n).read_bytes() == (tmp_path / "spider" / n).read_bytes()
    assert "0 done, 1 skipped" in batch()
    (folder / images[0]).unlink()
    assert "1 done" in batch()
    assert (folder / images[0]).is_file()


def test_the_edge_lines_load_everywhere_and_view3dscene_draws_them(tmp_path):
    wrl = tmp_path / "house.wrl"
    vrender.export("house", wrl, edges=True, line_color="red", size=(400, 300))
    assert ct.tovrmlx3d(wrl) == []
    problems, _ = ct.coin(wrl)
    assert problems == []
    assert ct.view3dscene(wrl, tmp_path / "house.png") == []
    shot = ct.load_rgb(tmp_path / "house.png").astype(int)
    red = (shot[..., 0] > 180) & (shot[..., 1] < 80) & (shot[..., 2] < 80)
    assert red.sum() > 500
