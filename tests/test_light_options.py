"""Lights and shading from the command line, light files and the Python API."""
from __future__ import annotations

import json
import math

import pytest

from vrender.renderer.errors import OptionError, RenderError
from vrender.renderer.shading.light import headlight, parse_light, render_lights
from vrender.renderer.options import render_options
from vrender.renderer.model.scene import Light
from vrender.renderer.stages.view import standard_view


def test_a_light_from_its_words():
    light = parse_light("point location=10,15,20 color=1,0,0 attenuation=1,0.1,0 radius=50")
    assert light == Light(kind="point", location=(10, 15, 20), color=(1, 0, 0),
                          attenuation=(1, 0.1, 0), radius=50)


@pytest.mark.parametrize("text, colour", [
    ("directional color=red", (1, 0, 0)),
    ("directional color=cmy(0,1,1)", (1, 0, 0)),
    ("directional color=hsv(120,1,1)", (0, 1, 0)),
    ("directional color=#0000ff", (0, 0, 1)),
])
def test_light_colours_in_rgb_cmy_and_hsv(text, colour):
    assert parse_light(text).color == pytest.approx(colour)


def test_vrml_and_snake_case_field_names_and_degrees():
    a = parse_light("spot beamWidth=30deg cutOffAngle=0.5 ambientIntensity=0.2")
    b = parse_light("SpotLight beam_width=0.5235987755982988 cut_off_angle=0.5 "
                    "ambient_intensity=0.2")
    assert a == b and a.beam_width == pytest.approx(math.radians(30))


@pytest.mark.parametrize("text, words", [
    ("lamp", "not a light kind"),
    ("directional location=1,2,3", "has no field 'location'"),
    ("point intensity=2", "intensity = 2 is outside [0, 1]"),
    ("spot cutOffAngle=100deg", "cutOffAngle"),
    ("point color=purple-ish", "not a colour"),
    ("point location=1,2", "expected 3"),
    ("point radius", "not field=value"),
])
def test_bad_lights_are_usage_errors(text, words):
    with pytest.raises(OptionError, match="--light") as e:
        render_options(lights=[text])
    assert words in str(e.value)


def test_several_lights_and_the_headlight_rule():
    o = render_options(lights=["point location=0,0,5", "directional direction=0,0,-1"])
    assert [l.kind for l in render_lights((), o)] == ["point", "directional"]
    bare = render_options()
    assert [l.kind for l in render_lights((), bare)] == ["directional"]  # the headlight
    assert render_lights((), render_options(headlight=False)) == ()
    assert len(render_lights((Light(kind="point"),), render_options(headlight=True))) == 2


def test_the_headlight_comes_from_above_left_of_the_viewer():
    vm = standard_view("orthox")   # looking along -x, up +z, right +y
    d = headlight(vm).direction    # the direction it shines
    assert d[0] < -0.8 and d[2] < 0 and d[1] > 0


def test_light_files_toml_and_json(tmp_path):
    toml = tmp_path / "lights.toml"
    toml.write_text('[[light]]\nkind = "spot"\nlocation = [10, 15, 20]\ncolor = "red"\n'
                    'cutOffAngle = "45deg"\n\n[[light]]\nkind = "directional"\n'
                    'direction = [0, 0, -1]\nintensity = 0.5\n')
    o = render_options(light_file=str(toml))
    assert [l.kind for l in o.light_file.lights] == ["spot", "directional"]
    assert o.light_file.lights[0].cut_off_angle == pytest.approx(math.pi / 4)
    js = tmp_path / "lights.json"
    js.write_text(json.dumps({"lights": [{"kind": "point", "location": [1, 2, 3]}]}))
    assert render_options(light_file=str(js)).light_file.lights[0].location == (1, 2, 3)


def test_bad_light_files_name_the_file_and_the_light(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[light]]\nkind = "point"\nintensity = 3\n')
    with pytest.raises(RenderError, match=r"bad.toml: light 1: intensity"):
        render_options(light_file=str(bad))
    with pytest.raises(RenderError, match="cannot read light file"):
        render_options(light_file=str(tmp_path / "missing.toml"))


def test_the_command_line_takes_repeated_lights(tmp_path):
    from vrender.cli.main import main

    out = tmp_path / "spots.png"
    code = main(["house", "--size", "60x40", "-o", str(out), "--light",
                 "point location=7,5,10 color=red", "--light",
                 "spot location=7,5,20 direction=0,0,-1", "--shading", "phong"])
    assert code == 0 and out.stat().st_size > 0


def test_a_bad_light_on_the_command_line_is_one_line_and_exit_2(capsys):
    from vrender.cli.main import main

    assert main(["house", "-o", "x.png", "--light", "lamp"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a light kind" in err[0]


def test_shading_options_in_help():
    from click.testing import CliRunner

    from vrender.cli.main import cli

    text = CliRunner().invoke(cli, ["--help"]).output
    for flag in ("--light", "--light-file", "--headlight / --no-headlight", "--crease",
                 "--edges / --no-edges", "--line-color", "--line-width", "phong"):
        assert flag in text, flag
