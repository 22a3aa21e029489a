"""Animations (SPEC §8 `orbit`): the eye turned about the up axis, the projection kind kept,
one BSP tree for every frame (§10.3.3, scene coherence), GIF and APNG read back by programs
we did not write."""
from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from vrender.cli.main import main
from vrender.renderer import pipeline
from vrender.renderer.jobs import animation
from vrender.renderer.load import load_scene
from vrender.renderer.options import render_options
from vrender.renderer.stages.view import STANDARD_VIEWS

HOUSE = load_scene("house")


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out.decode(), err.decode()


def centre_and_radius(scene):
    box = np.asarray(scene.bounds(), float)
    return box.mean(axis=0), float(np.linalg.norm(box[1] - box[0])) / 2


@settings(max_examples=40)
@given(view=st.sampled_from(sorted(STANDARD_VIEWS)), frames=st.integers(1, 9),
       turns=st.floats(-2, 2), elevation=st.one_of(st.none(), st.floats(-60, 60)))
def test_an_orbit_turns_the_camera_rigidly_about_the_up_axis(view, frames, turns, elevation):
    base = render_options(view=view, size="64x48")
    try:
        orbit = animation.orbit_frames(HOUSE, base, frames, turns, elevation)
    except Exception as e:  # an oblique eye cannot rise past its own angle: said so
        assert "cannot rise so far" in str(e)
        return
    centre, radius = centre_and_radius(HOUSE)
    up = np.asarray(base.view_model.vuv) / np.linalg.norm(base.view_model.vuv)
    first = orbit[0].view_model
    want = animation.eye_elevation(base.view_model) if elevation is None else elevation
    for k, f in enumerate(orbit):
        vm = f.view_model
        assert vm.projection == base.view_model.projection  # the kind is kept
        assert vm.prp == first.prp and vm.window == first.window  # one window for all
        assert animation.eye_elevation(vm) == pytest.approx(want, abs=1e-9)
        # the direction of projection turned by 360 * turns * k / frames about up
        d0, d = first.dop_world(), vm.dop_world()
        turn = animation.rotation(up, 2 * math.pi * turns * k / frames)
        assert np.allclose(turn @ d0, d, atol=1e-9)
        assert np.linalg.norm(np.asarray(vm.vrp) - centre) == pytest.approx(
            np.linalg.norm(np.asarray(first.vrp) - centre), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("view", ["isometric", "cabinet", "twopoints"])
def test_the_steady_window_holds_the_whole_scene_in_every_frame(view):
    base = render_options(view=view, size="80x60", margin=0.0)
    for f in animation.orbit_frames(HOUSE, base, 8, elevation=25):
        rgba = pipeline.render(HOUSE, f).rgba
        drawn = np.any(rgba[..., :3] != 255, axis=2)
        assert drawn.any()
        # nothing touches the border: the window is wider than the scene's image
        assert not (drawn[0].any() or drawn[-1].any() or drawn[:, 0].any()
                    or drawn[:, -1].any())


def test_the_orbit_builds_the_bsp_tree_once_for_all_frames(capfdbinary, tmp_path):
    scene = load_scene("house")
    options = render_options(view="isometric", size="48x36", hsr="bsp", format="apng")
    before = dict(pipeline.STAGE_RUNS)
    pipeline.export_frames(scene, animation.orbit_frames(scene, options, 7))
    runs = {k: v - before.get(k, 0) for k, v in pipeline.STAGE_RUNS.items()}
    assert runs["bsp build"] == 1 and runs["bsp"] == 7
    code, _, err = run(capfdbinary, "orbit", "house", "--frames", "5", "--hsr", "bsp",
                       "--size", "48x36", "-o", tmp_path / "o.gif", "--stats")
    assert code == 0
    assert "frames 5; stage runs" in err and "bsp build 1, bsp 5" in err


def test_frames_equal_single_renders_of_their_views(capfdbinary, tmp_path):
    code, _, _ = run(capfdbinary, "orbit", "house", "--frames", "4", "--size", "48x36",
                     "--hsr", "bsp", "-o", tmp_path / "f" / "{frame:02d}.png")
    assert code == 0
    options = render_options(view="isometric", size="48x36", hsr="bsp")
    frames = animation.orbit_frames(HOUSE, options, 4)
    for k, f in enumerate(frames):
        data, _ = pipeline.export(load_scene("house"), f)
        assert (tmp_path / "f" / f"{k:02d}.png").read_bytes() == data
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == \
        ["00.png", "01.png", "02.png", "03.png"]


def test_views_make_one_frame_each(capfdbinary, tmp_path):
    views = ["isometric", "cabinet", "orthox"]
    out = tmp_path / "v.apng"
    code, _, _ = run(capfdbinary, "orbit", "house", "--views", ",".join(views),
                     "--size", "48x36", "-o", out)
    assert code == 0
    with Image.open(out) as im:
        assert im.n_frames == 3
        for k, view in enumerate(views):
            im.seek(k)
            single = pipeline.render(HOUSE, render_options(view=view, size="48x36")).rgba
            assert np.array_equal(np.asarray(im.convert("RGB")), single[..., :3])


def test_the_same_orbit_gives_the_same_bytes(capfdbinary, tmp_path):
    for name in ("a.gif", "b.gif", "a.apng", "b.apng"):
        assert run(capfdbinary, "orbit", "house", "--frames", "6", "--shading", "gouraud",
                   "--size", "48x36", "-o", tmp_path / name)[0] == 0
    assert (tmp_path / "a.gif").read_bytes() == (tmp_path / "b.gif").read_bytes()
    assert (tmp_path / "a.apng").read_bytes() == (tmp_path / "b.apng").read_bytes()


def test_one_picture_formats_and_mixed_options_are_usage_errors(capfdbinary, tmp_path):
    code, _, err = run(capfdbinary, "orbit", "house", "-o", tmp_path / "x.png")
    assert code == 2 and "PNG holds one picture" in err
    code, _, err = run(capfdbinary, "orbit", "house", "--views", "isometric",
                       "--frames", "3", "-o", tmp_path / "x.gif")
    assert code == 2 and "--views makes one frame per view" in err
    code, _, err = run(capfdbinary, "house", "--frame-rate", "5", "-o", tmp_path / "x.png")
    assert code == 2 and "--frame-rate needs an animation format" in err
    code, _, err = run(capfdbinary, "orbit", "house", "--elevation", "95",
                       "-o", tmp_path / "x.gif")
    assert code == 2 and "--elevation 95 is not between -90 and 90" in err
    assert not list(tmp_path.iterdir())


needs = pytest.mark.client


@needs
def test_gifsicle_reads_the_frames_and_their_delay(capfdbinary, tmp_path):
    gifsicle = shutil.which("gifsicle")
    assert gifsicle, "gifsicle is installed by .ci/run"
    out = tmp_path / "o.gif"
    assert run(capfdbinary, "orbit", "house", "--frames", "5", "--frame-rate", "4",
               "--size", "48x36", "-o", out)[0] == 0
    info = subprocess.run([gifsicle, "--info", out], capture_output=True, text=True,
                          check=True).stdout
    assert "5 images" in info and "loop forever" in info
    assert info.count("delay 0.25s") == 5
    # each frame, composed by gifsicle, is the frame rendered alone (flat: < 256 colours)
    subprocess.run([gifsicle, "--unoptimize", "--explode", out, "-o", tmp_path / "x"],
                   check=True)
    frames = animation.orbit_frames(HOUSE, render_options(size="48x36"), 5)
    for k, f in enumerate(frames):
        with Image.open(tmp_path / f"x.{k:03d}") as im:
            got = np.asarray(im.convert("RGB"))
        assert np.array_equal(got, pipeline.render(HOUSE, f).rgba[..., :3])


@needs
def test_apngdis_reads_the_frames_back(capfdbinary, tmp_path):
    apngdis = shutil.which("apngdis")
    assert apngdis, "apngdis is installed by .ci/run"
    out = tmp_path / "o.apng"
    assert run(capfdbinary, "orbit", "house", "--frames", "4", "--shading", "gouraud",
               "--transparent", "--size", "48x36", "--frame-rate", "10", "-o", out)[0] == 0
    done = subprocess.run([apngdis, out.name, "frame"], cwd=tmp_path, capture_output=True,
                          text=True)
    assert done.returncode == 0 and "all done" in done.stdout, done.stdout + done.stderr
    frames = animation.orbit_frames(
        HOUSE, render_options(size="48x36", shading="gouraud", transparent=True), 4)
    for k, f in enumerate(frames):
        with Image.open(tmp_path / f"frame{k + 1}.png") as im:
            got = np.asarray(im.convert("RGBA"))
        assert np.array_equal(got, pipeline.render(HOUSE, f).rgba)
        # apngdis writes each frame's delay as num/den seconds
        assert (tmp_path / f"frame{k + 1}.txt").read_text().strip() == "delay=1/10"


# ---- y-up models: the orbit frames the scene as it is drawn (issue: after the turn) ------

Y_UP_MODELS = [("models", "stanford-bunny/stanford-bunny.obj"),
               ("own_models", "khronos-cesium-milk-truck/CesiumMilkTruck.glb"),
               ("models", "assimp-spider/spider.obj")]


@pytest.mark.parametrize("where, model", Y_UP_MODELS, ids=lambda v: v.split("/")[-1])
def test_orbits_of_y_up_models_keep_every_frame_inside_the_image(request, where, model):
    """The steady window comes from the scene the frames draw, after the up-axis turn: the
    projected centre of its bounding box is the middle of every frame, and nothing of the
    model touches the border (before, the window came from the bounds as read, and frame 0
    of the bunny was cut off at the top)."""
    from vrender.renderer.model import operations
    from vrender.renderer.stages.view import resolve

    scene = load_scene(str(request.getfixturevalue(where) / model))
    assert scene.up_axis == "+y"
    base = render_options(size="96x72")
    drawn_scene = operations.apply(scene, base)
    lo, hi = drawn_scene.bounds()
    centre = np.append((lo + hi) / 2.0, 1.0)
    for k, f in enumerate(animation.orbit_frames(scene, base, 6)):
        viewing = resolve(f.view_model, drawn_scene.bounds())
        clip = viewing.clip_from_world @ centre
        # NPC (0, 0) is the middle of the image when the window is mapped literally; the
        # window is sized on samples of the bounding sphere, hence a tolerance (in NPC,
        # 1e-3 is a 50th of a pixel here)
        assert f.framing.value == "window"
        np.testing.assert_allclose(clip[:2] / clip[3], [0.0, 0.0], atol=1e-3)
        rgba = pipeline.render(scene, f).rgba
        drawn = np.any(rgba[..., :3] != 255, axis=2)
        assert drawn.sum() > 200, k
        assert not (drawn[0].any() or drawn[-1].any() or drawn[:, 0].any()
                    or drawn[:, -1].any()), f"frame {k} of {model} touches the border"
        rows, cols = np.nonzero(drawn)
        # the drawing itself is about the middle too (a model's image is not symmetric
        # about its box's centre, but nowhere near the 21-22 % off it drifted by)
        assert abs((rows.min() + rows.max()) / 2 - 35.5) < 0.15 * 72
        assert abs((cols.min() + cols.max()) / 2 - 47.5) < 0.15 * 96


def test_the_orbit_command_frames_the_bunny_whole(capfdbinary, tmp_path, models):
    code, _, err = run(capfdbinary, "orbit", models / "stanford-bunny/stanford-bunny.obj",
                       "--frames", "3", "--size", "96x72",
                       "-o", tmp_path / "f" / "{frame:02d}.png")
    assert code == 0, err
    for k in range(3):
        with Image.open(tmp_path / "f" / f"{k:02d}.png") as im:
            drawn = np.any(np.asarray(im.convert("RGB")) != 255, axis=2)
        assert not (drawn[0].any() or drawn[-1].any() or drawn[:, 0].any()
                    or drawn[:, -1].any())
