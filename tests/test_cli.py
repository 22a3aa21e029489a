"""The command-line contract (SPEC §8): exit codes, messages, outputs."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vrender.cli.main import main
from vrender.renderer.stages.view import STANDARD_VIEWS

ROOT = Path(__file__).resolve().parents[1]
RENDER = Path(sys.executable).with_name("render")


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out, err.decode(errors="replace")


def write_cube_obj(path):
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
                    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 3 4 8 7\nf 2 3 7 6\nf 1 5 8 4\n")
    return path


def test_help_lists_the_options_and_the_subcommands(capfdbinary):
    code, out, _ = run(capfdbinary, "--help")
    text = out.decode()
    assert code == 0
    for word in ("--view", "--hsr", "-o", "--size", "views", "info"):
        assert word in text


@pytest.mark.parametrize("sub", ["views", "info"])
def test_every_subcommand_has_help(capfdbinary, sub):
    code, out, _ = run(capfdbinary, sub, "--help")
    assert code == 0 and b"Usage" in out


def test_version(capfdbinary):
    code, out, _ = run(capfdbinary, "--version")
    assert code == 0 and out.decode().startswith("render, version")


def test_views_lists_all_fifteen_with_kind(capfdbinary):
    code, out, _ = run(capfdbinary, "views")
    text = out.decode()
    assert code == 0
    for name, vm in STANDARD_VIEWS.items():
        line = next(li for li in text.splitlines() if li.startswith(name + " "))
        assert vm.kind.split()[0] in line
    code, out, _ = run(capfdbinary, "views", "--json")
    assert len(json.loads(out)) == 15


def test_info_reports_counts_and_closedness(capfdbinary, tmp_path):
    code, out, _ = run(capfdbinary, "info", write_cube_obj(tmp_path / "cube.obj"), "--json")
    info = json.loads(out)
    assert code == 0
    assert info["faces"] == 6 and info["closed"] in (True, "yes")


def test_renders_a_png_of_the_requested_size(capfdbinary, tmp_path):
    out = tmp_path / "house.png"
    code, _, err = run(capfdbinary, "house", "-o", out, "--size", "120x90")
    assert code == 0, err
    assert Image.open(out).size == (120, 90)


def test_stdout_output_with_format(capfdbinary):
    code, out, _ = run(capfdbinary, "house", "--size", "32x24", "--format", "png", "-o", "-")
    assert code == 0 and out[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("ext,magic", [(".jpg", b"\xff\xd8"), (".webp", b"RIFF"),
                                       (".tiff", b"II"), (".bmp", b"BM")])
def test_other_pillow_formats_by_extension(capfdbinary, tmp_path, ext, magic):
    out = tmp_path / f"h{ext}"
    code, _, err = run(capfdbinary, "house", "--size", "40x30", "-o", out)
    assert code == 0, err
    assert out.read_bytes()[:len(magic)] == magic


def test_transparent_background(capfdbinary, tmp_path):
    out = tmp_path / "t.png"
    code, _, _ = run(capfdbinary, "house", "--size", "40x30", "--transparent", "-o", out)
    img = np.asarray(Image.open(out))
    assert code == 0 and img.shape[2] == 4 and img[0, 0, 3] == 0


def test_background_colour_models(capfdbinary, tmp_path):
    for spec, rgb in (("#ff8000", (255, 128, 0)), ("cmy(0,1,1)", (255, 0, 0)),
                      ("hsv(240,1,1)", (0, 0, 255)), ("0,1,0", (0, 255, 0))):
        out = tmp_path / "bg.png"
        code, _, err = run(capfdbinary, "house", "--size", "20x20", "--background", spec,
                           "-o", out)
        assert code == 0, err
        assert tuple(np.asarray(Image.open(out))[0, 0, :3]) == rgb


def test_identical_commands_give_identical_bytes(capfdbinary, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for p in (a, b):
        run(capfdbinary, "house", "--view", "dimetric", "--size", "100x80", "-o", p)
    assert a.read_bytes() == b.read_bytes()


def test_custom_view_options_and_view_files(capfdbinary, tmp_path):
    opts = ["--vpn", "1,1,1", "--vuv", "0,0,1", "--prp", "0,0,25", "--projection", "parallel"]
    a = tmp_path / "opts.png"
    assert run(capfdbinary, "house", "--size", "80x60", "-o", a, *opts)[0] == 0
    iso = tmp_path / "iso.png"
    run(capfdbinary, "house", "--size", "80x60", "-o", iso, "--view", "isometric")
    assert a.read_bytes() == iso.read_bytes()  # (1,1,1) is the isometric direction
    toml = tmp_path / "v.toml"
    toml.write_text('vpn = [1, 1, 1]\nvuv = [0, 0, 1]\nprp = [0, 0, 25]\n')
    jsn = tmp_path / "v.json"
    jsn.write_text(json.dumps({"eye": [30, 20, 10], "target": [7, 5, 3], "fov": 50}))
    for vf in (toml, jsn):
        out = tmp_path / (vf.stem + vf.suffix + ".png")
        code, _, err = run(capfdbinary, "house", "--size", "80x60", "-o", out, "--view-file", vf)
        assert code == 0, err
    assert (tmp_path / "v.toml.png").read_bytes() == iso.read_bytes()
    code, _, err = run(capfdbinary, "house", "--size", "80x60", "-o", tmp_path / "e.png",
                       "--eye", "30,20,10", "--target", "7,5,3")
    assert code == 0, err


@pytest.mark.parametrize("args,code,needle", [
    (["house", "--view", "nope"], 2, "--view"),
    (["house", "--hsr", "nope"], 2, "--hsr"),
    (["house", "--size", "0x-3"], 2, "--size"),
    (["house", "--size", "big"], 2, "--size"),
    (["house", "--vpn", "1,2"], 2, "--vpn"),
    (["house", "--background", "nocolour"], 2, "--background"),
    (["house", "--bogus"], 2, "--bogus"),
    (["house", "--size", "100000x100000"], 1, "GiB"),
    (["no-such-scene.obj"], 1, "no-such-scene.obj"),
    (["house", "--vpn", "0,0,1", "--vuv", "0,0,1"], 1, "vuv"),
])
def test_mistakes_give_one_line_and_the_right_exit_code(capfdbinary, tmp_path, args, code,
                                                        needle):
    out = tmp_path / "x.png"
    got, _, err = run(capfdbinary, *args, "-o", out)
    assert got == code, err
    assert needle in err
    assert "Traceback" not in err
    assert not out.exists()


def test_unknown_output_extension_is_a_usage_error(capfdbinary, tmp_path):
    code, _, err = run(capfdbinary, "house", "-o", tmp_path / "x.xyz")
    assert code == 2 and "--format" in err


def test_a_failed_render_leaves_the_existing_output_alone(capfdbinary, tmp_path):
    out = tmp_path / "keep.png"
    out.write_bytes(b"precious")
    bad = tmp_path / "bad.obj"
    bad.write_text("f 1 2 3\n")
    code, _, _ = run(capfdbinary, bad, "-o", out)
    assert code == 1 and out.read_bytes() == b"precious"
    assert sorted(os.listdir(tmp_path)) == ["bad.obj", "keep.png"]


def test_stats_report_stages_and_counts(capfdbinary, tmp_path):
    code, _, err = run(capfdbinary, "house", "--size", "60x40", "-o", tmp_path / "s.png",
                       "--stats")
    assert code == 0
    for word in ("raster", "clip", "cull", "triangles in"):
        assert word in err


def test_the_installed_command_works_from_any_folder(tmp_path):
    """A real process: the entry point, exit status 0, and the file written."""
    out = tmp_path / "h.png"
    p = subprocess.run([str(RENDER), "house", "-o", "h.png", "--size", "64x48"],
                       cwd=tmp_path, capture_output=True, timeout=300)
    assert p.returncode == 0, p.stderr.decode()
    assert out.exists()
    p = subprocess.run([str(RENDER), "house", "--view", "nope", "-o", "x.png"],
                       cwd=tmp_path, capture_output=True, timeout=300)
    assert p.returncode == 2 and b"Traceback" not in p.stderr
