"""No option does nothing (SPEC §3, §8): every pair of options where one makes the other do
nothing is a usage error, found before a scene is read; a batch manifest leaves such an
option out only of the jobs of a product axis where it does nothing.

The options table, option by option: each render option is either the *target* of a pair
below (the option the others leave without effect), or it acts whatever else is given,
and ``ACTS`` says why. A new option must be put in one of the two."""
import json

import numpy as np
import pytest
from PIL import Image

from vrender.cli.main import main
from vrender.renderer import inert
from vrender.renderer.errors import InertOption, OptionError
from vrender.renderer.options import OPTIONS, RENDER, RenderOptions

CAMERA = ("--eye", "30,20,10", "--target", "7,5,3")
#: (flags, what the one line says), the pairs: the first option named does nothing
PAIRS = [
    # refused since this issue
    (("--transparent", "--background", "red"), "--background would do nothing"),
    (("--transparent", "--background", "#ff000080"), "--background would do nothing"),
    (("--frame", "window", "--margin", "0.1"), "--margin surrounds a fitted picture"),
    (CAMERA + ("--margin", "0.1"), "a camera frames by its field of view"),
    (("--hsr-budget", "2"), "the z-buffer has none"),
    (("--hsr", "zbuffer", "--hsr-budget", "2"), "the z-buffer has none"),
    (("--seed", "3"), "with --hsr zbuffer there is no tree"),
    (("--hsr", "depthsort", "--seed", "3"), "with --hsr depthsort there is no tree"),
    (("--seed", "3", "--format", "svg"), "with --hsr depthsort there is no tree"),
    (("--hsr", "bsp", "--depth-bits", "24"), "--depth-bits sets the z-buffer's depth"),
    (("--hsr", "depthsort", "--depth-bits", "32"), "--depth-bits sets the z-buffer's depth"),
    (CAMERA + ("--fov", "30", "--frame", "fit"), "a fitted picture does not use"),
    (CAMERA + ("--fov-axis", "horizontal", "--frame", "fit"), "a fitted picture does not use"),
    (("--view", "onepoint", "--window", "-2,-2,2,2"), "--window of a perspective"),
    (("--vpn", "1,1,1", "--prp", "0,0,5", "--vrp", "7,5,3"), "--vrp of a parallel projection"),
    (("--view", "isometric", "--vrp", "7,5,3"), "--vrp of a parallel projection"),
    (("--front", "2"), "clips only with --clip front or both"),
    (("--clip", "back", "--front", "2"), "clips only with --clip front or both"),
    (("--back", "-3"), "clips only with --clip back or both"),
    (("--clip", "front", "--back", "-3"), "clips only with --clip back or both"),
    (("--front", "2", "--format", "vrml"), "cannot be expressed in a VRML file"),
    (("--no-edges", "--line-color", "red"), "--no-edges draws no outlines"),
    (("--no-edges", "--line-width", "2"), "--no-edges draws no outlines"),
    (("--no-edges", "--line-color", "red", "--format", "svg"), "--no-edges draws no"),
    (("--shading", "gouraud", "--line-color", "red"), "outlines are off by default"),
    (("--shading", "phong", "--line-width", "3"), "outlines are off by default"),
    (("--shading", "flat", "--no-edges", "--crease", "30"), "--crease makes smooth normals"),
    (("--no-edges", "--format", "vrml"), "no edge lines unless --edges asks for them"),
    (("--no-edges", "--format", "x3d"), "An X3D file has no edge lines unless --edges"),
    (("--specular", "reflection", "--format", "vrml"), "--specular cannot apply"),
    (("--vrml-ortho", "--view", "twopoints", "--format", "vrml"), "is a perspective"),
    (CAMERA + ("--vrml-ortho", "--format", "vrml"), "is a perspective"),
    (("--fill", "red", "--shading", "phong", "--format", "svg"), "so --shading"),
    (("--fill", "red", "--light", "point location=1,2,3", "--format", "svg"), "so --light "),
    (("--fill", "red", "--light-file", "{lights}", "--format", "pdf"), "so --light-file"),
    (("--fill", "red", "--headlight", "--format", "swf"), "so --headlight/--no-headlight"),
    (("--fill", "red", "--no-headlight", "--format", "svg"), "so --headlight/--no-headlight"),
    (("--fill", "red", "--specular", "reflection", "--format", "svg"), "so --specular"),
    (("--fill", "red", "--texture", "{texture}", "--format", "svg"), "so --texture"),
    # refused before: kept here so that the table is whole
    (("--view", "isometric", "--eye", "1,2,3"), "--view cannot be combined with --eye"),
    (("--view", "isometric", "--view-file", "{view}"), "--view cannot be combined with"),
    (("--target", "1,2,3"), "belongs to the camera form and needs --eye"),
    (("--up", "0,1,0"), "belongs to the camera form and needs --eye"),
    (("--eye", "1,2,3", "--vrp", "0,0,0"), "--eye cannot be combined with"),
    (("--onto", "1,0,0,0", "--view", "isometric"), "--onto builds its own view model"),
    (("--explode-parts", "cells"), "--explode-parts says what --explode moves"),
    (("--frame-rate", "5"), "--frame-rate needs an animation format"),
    (("--vector", "painter"), "cannot apply to a PNG picture"),
    (("--fill", "red"), "cannot apply to a PNG picture"),
    (("--vrml-ortho",), "cannot apply to a PNG picture"),
    (("--no-swf-compress", "--format", "svg"), "apply to SWF files only"),
    (("--vrml-ortho", "--format", "x3d"), "always holds the exact OrthoViewpoint"),
    (("--ssaa", "2", "--format", "svg"), "--ssaa cannot apply"),
    (("--hsr", "zbuffer", "--format", "svg"), "--hsr zbuffer draws pixels"),
    (("--depth-bits", "24", "--format", "svg"), "--depth-bits cannot apply"),
    (("--hsr", "bsp", "--format", "vrml"), "holds the scene itself"),
    (("--seed", "2", "--format", "vrml"), "holds the scene itself"),
    (("--line-color", "red", "--format", "vrml"), "so --line-color would do nothing: add"),
    (("--clip", "front", "--format", "vrml"), "--clip cannot be expressed"),
    (("--transparent", "--format", "jpeg"), "cannot hold a transparent background"),
    (("--fill", "0,0,1,0.5", "--vector", "fragments", "--format", "svg"), "needs --vector painter"),
    # the drawing's lines
    (("--hidden-line-color", "red"), "--hidden-line-color colours the hidden lines"),
    (("--lines-only", "--no-edges"), "would draw nothing"),
    (("--lines-only", "--fill", "red", "--format", "svg"), "--lines-only draws no fills"),
    (("--hidden-lines", "dashed", "--format", "vrml"), "holds the scene itself"),
    (("--lines-only", "--vector", "painter", "--format", "svg"), "--vector painter strokes"),
]

#: the options that act whatever else is given, and why (the rest are targets of PAIRS)
ACTS = {
    "hidden_lines": "draws the hidden lines (with a 3D output or the painter: refused above)",
    "format": "chooses the output's format",
    "view": "the view model (with --eye, --view-file or --onto: refused above)",
    "view_file": "the view model (with --view or --eye: refused above)",
    "vpn": "the direction of the view plane's normal",
    "vuv": "the picture's up",
    "prp": "the centre or the direction of projection",
    "projection": "parallel or perspective",
    "eye": "the camera's place",
    "target": "the camera's direction (without --eye: refused above)",
    "up": "the camera's roll (without --eye: refused above)",
    "hsr": "the backend (zbuffer with a vector output: refused above)",
    "cull": "culls back faces, or draws them",
    "clip": "clips at the front and back planes (in a 3D file: refused above)",
    "size": "the picture's size (also the viewpoint's aspect in a 3D file)",
    "frame": "fit or window",
    "transparent": "the background's alpha (in a format without alpha: refused above)",
    "ssaa": "supersamples (in a vector or 3D file: refused above)",
    "threads": "how many threads the kernels use (never what they draw)",
    "up_axis": "turns the scene",
    "explode": "moves the parts (explode_parts without it: refused above)",
    "explode_parts": "says what --explode moves",
    "only": "selects parts or cells (matching nothing is an error)",
    "exclude": "leaves parts or cells out (matching nothing is an error)",
    "onto": "its own view model (with the view options: refused above)",
    "section": "cuts the scene (leaving nothing is an error)",
    "vector": "fragments or painter (in a raster output: refused above)",
    "fill": "one colour for every polygon (in a raster output: refused above)",
    "frame_rate": "the movie's pace (in a one-picture format: refused above)",
    "swf_compress": "CWS or FWS (in another format: refused above)",
    "embed_textures": "PixelTextures or a texture folder (in another format: refused above)",
    # the targets of PAIRS act in every other case: listed by inert.RULES
}
#: targets of the rules, found from PAIRS' first flags, and of the checks made before
TARGETS = {r.target for r in inert.RULES}


@pytest.fixture
def files(tmp_path):
    lights = tmp_path / "lights.toml"
    lights.write_text('[[light]]\nkind = "point"\nlocation = [1, 2, 3]\n')
    view = tmp_path / "view.toml"
    view.write_text('vpn = [1, 1, 1]\nprp = [0, 0, 1]\n')
    texture = tmp_path / "t.png"
    Image.new("RGB", (4, 4), "red").save(texture)
    return {"lights": str(lights), "view": str(view), "texture": str(texture)}


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out.decode(errors="replace"), err.decode(errors="replace")


def test_every_render_option_is_a_target_of_a_pair_or_acts_always():
    names = {o.name for o in OPTIONS if o.scope == RENDER}
    assert set(ACTS) <= names and TARGETS <= names
    # the view model's septuple fields act (vpn, vuv, prp, projection) or are targets
    # (vrp, window, front, back); lights, shading... are targets of the --fill pairs
    assert names == set(ACTS) | TARGETS, sorted(names - set(ACTS) - TARGETS)


@pytest.mark.parametrize("flags, says", PAIRS, ids=lambda v: " ".join(v)
                         if isinstance(v, tuple) else None)
def test_an_option_the_others_make_do_nothing_is_a_usage_error(capfdbinary, tmp_path,
                                                               monkeypatch, files, flags,
                                                               says):
    from vrender.renderer import load

    def no_loading(spec):
        raise AssertionError("the scene was read")

    monkeypatch.setattr(load, "load_scene", no_loading)
    flags = [f.format(**files) for f in flags]
    out = tmp_path / "out.png"
    code, _, err = run(capfdbinary, "house", *flags, "-o", out)
    assert code == 2, err
    assert says in err, err
    assert len(err.strip().splitlines()) == 1 and err.startswith("render: usage error:")
    assert not out.exists()


def test_the_api_refuses_the_same_pairs_with_the_option_named():
    with pytest.raises(InertOption) as caught:
        RenderOptions(transparent=True, background="red")
    assert caught.value.option == "background"
    with pytest.raises(InertOption) as caught:
        RenderOptions(seed=4, hsr="zbuffer")
    assert caught.value.option == "seed"
    assert isinstance(caught.value, OptionError)
    # the same options each alone, or where they act, are fine
    RenderOptions(background="transparent")
    RenderOptions(transparent=True)
    RenderOptions(background="red")
    RenderOptions(seed=4, hsr="bsp")
    RenderOptions(margin=0.1)
    RenderOptions(frame="window", vrp="7,5,3", vpn="1,1,1", prp="0,0,5")
    RenderOptions(clip="front", front=2.0)
    RenderOptions(view="onepoint", window="-2,-2,2,2", frame="window")
    RenderOptions(eye="30,20,10", fov=30)
    RenderOptions(shading="gouraud", edges=True, line_color="red")
    RenderOptions(format="svg", line_color="red")   # a line option draws vector outlines
    RenderOptions(format="svg", fill="red", line_width=2)


def test_a_transparent_background_made_either_way_survives_a_copy():
    """The derived 'transparent' of a transparent background is not the flag asked for."""
    o = RenderOptions(background="transparent")
    assert o.transparent and o.replace(size="20x10").transparent
    assert RenderOptions(transparent=True).replace(size="20x10").background[3] == 0.0
    with pytest.raises(InertOption):
        RenderOptions(transparent=True).replace(background="red")


def test_the_command_lines_lights_go_into_a_vrml_file(capfdbinary, tmp_path):
    """Not a pair: a 3D file carries the lights --light adds, so NavigationInfo's
    headlight goes off as in the picture."""
    out = tmp_path / "lit.wrl"
    code, _, err = run(capfdbinary, "house", "--light", "point location=7,5,12 color=red",
                       "-o", out)
    assert code == 0, err
    text = out.read_text()
    assert "PointLight" in text and "color 1 0 0" in text and "location 7 5 12" in text
    assert "headlight FALSE" in text


def test_an_orbit_keeps_the_margin_of_its_steady_window(capfdbinary, tmp_path):
    """The margin acts in an orbit, whose frames share a window that holds the scene's
    bounding sphere: not refused there, and it shows."""
    sizes = []
    for margin in ("0", "0.3"):
        out = tmp_path / f"o{margin}.gif"
        code, _, err = run(capfdbinary, "orbit", "house", "--frames", "2", "--margin", margin,
                           "--size", "80x60", "-o", out)
        assert code == 0, err
        with Image.open(out) as im:
            drawn = np.any(np.asarray(im.convert("RGB")) != 255, axis=2)
        sizes.append(drawn.sum())
    assert sizes[1] < 0.6 * sizes[0]
    code, _, err = run(capfdbinary, "orbit", "house", *CAMERA, "--frames", "2",
                       "--margin", "0.2", "--size", "80x60", "-o", tmp_path / "c.gif")
    assert code == 0, err
    code, _, err = run(capfdbinary, "orbit", "house", "--frames", "2", "--frame", "window",
                       "--margin", "0.2", "--size", "80x60", "-o", tmp_path / "w.gif")
    assert code == 2 and "--margin surrounds a fitted picture" in err


def _manifest(tmp_path, text):
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


def test_a_manifest_key_that_acts_in_some_jobs_of_an_axis_is_kept_for_those(capfdbinary,
                                                                           tmp_path):
    from vrender.renderer.jobs.manifest import read_manifest

    m = _manifest(tmp_path, 'scenes = ["house"]\nhsr = ["zbuffer", "bsp"]\nseed = 7\n'
                            'size = "40x30"\noutput = "out/{hsr}-{seed}.png"\n')
    jobs = read_manifest(m)
    by_hsr = {j.options.backend.value: j for j in jobs}
    assert by_hsr["bsp"].options.seed == 7 and by_hsr["bsp"].options.given("seed")
    assert not by_hsr["zbuffer"].options.given("seed") and by_hsr["zbuffer"].dropped
    assert sorted(j.output.name for j in jobs) == ["bsp-7.png", "zbuffer-7.png"]
    code, _, err = run(capfdbinary, "batch", m, "-j", "1")
    assert code == 0, err
    assert (tmp_path / "out" / "zbuffer-7.png").exists()


@pytest.mark.parametrize("text, says", [
    ('hsr = "zbuffer"\nseed = 7\n', "there is no tree"),
    ('hsr = ["zbuffer", "depthsort"]\nseed = [1, 2]\n', "there is no tree"),
    ('transparent = true\nbackground = ["red", "blue"]\n', "--background would do nothing"),
])
def test_a_manifest_key_that_does_nothing_in_every_job_is_refused(capfdbinary, tmp_path,
                                                                  text, says):
    m = _manifest(tmp_path, 'scenes = ["house"]\nsize = "40x30"\n' + text +
                  'output = "out/{hsr}-{background}-{seed}.png"\n')
    code, _, err = run(capfdbinary, "batch", m)
    assert code == 2 and says in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_job_table_inherits_a_key_that_acts_elsewhere(tmp_path):
    """The top level's seed acts in its bsp jobs; a [[jobs]] set of z-buffer jobs that
    inherits it is not refused for that."""
    from vrender.renderer.jobs.manifest import read_manifest

    m = _manifest(tmp_path, 'scenes = ["house"]\nhsr = "bsp"\nseed = 3\nsize = "40x30"\n'
                            'output = "out/{scene}-{hsr}.png"\n'
                            '[[jobs]]\nscenes = ["jewel"]\nhsr = "zbuffer"\n'
                            'output = "out/{scene}-{hsr}.png"\n')
    jobs = read_manifest(m)
    assert [j.options.backend.value for j in jobs] == ["bsp", "zbuffer"]
    assert json.dumps(sorted(jobs[1].dropped)) == '["seed"]'
