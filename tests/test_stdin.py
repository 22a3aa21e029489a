"""Scenes from a pipe: `render - --input-format FMT` reads standard input, through a real
pipe from another process, and gives the bytes the same scene gives from its file."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

RENDER = [sys.executable, "-m", "vrender.cli.main"]
SIZE = ("--size", "64x48")


def render(*args, stdin=None, cwd=None):
    return subprocess.run(RENDER + [str(a) for a in args], stdin=stdin, cwd=cwd,
                          capture_output=True, timeout=300)


def piped(path: Path, *args, cwd=None):
    """``cat path | render - ...``: the scene through a pipe from another process."""
    cat = subprocess.Popen(["cat", str(path)], stdout=subprocess.PIPE)
    try:
        return render("-", *args, stdin=cat.stdout, cwd=cwd)
    finally:
        cat.stdout.close()
        cat.wait()


@pytest.fixture(scope="module")
def boxes(tmp_path_factory):
    """A box in each mesh format (trimesh writes them)."""
    import trimesh

    folder = tmp_path_factory.mktemp("boxes")
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    for ext in ("ply", "stl", "off"):
        box.export(folder / f"box.{ext}")
    return folder


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_an_obj_gives_the_same_bytes_from_a_pipe_and_from_its_file(models, tmp_path, fmt):
    teapot = models / "utah-teapot" / "teapot.obj"
    assert render(teapot, "-o", tmp_path / f"file.{fmt}", *SIZE).returncode == 0
    done = piped(teapot, "--input-format", "obj", "-o", tmp_path / f"pipe.{fmt}", *SIZE)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / f"pipe.{fmt}").read_bytes() == (tmp_path / f"file.{fmt}").read_bytes()


@pytest.mark.parametrize("fmt", ["ply", "stl", "off"])
def test_meshes_from_a_pipe(boxes, tmp_path, fmt):
    scene = boxes / f"box.{fmt}"
    assert render(scene, "-o", tmp_path / "file.png", *SIZE).returncode == 0
    done = piped(scene, "--input-format", fmt, "-o", tmp_path / "pipe.png", *SIZE)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "pipe.png").read_bytes() == (tmp_path / "file.png").read_bytes()


def test_a_glb_from_a_pipe_to_standard_output(models, tmp_path):
    """`cat Duck.glb | render - --input-format glb --format png -o -`: both ends pipes."""
    duck = models / "khronos-duck" / "Duck.glb"
    assert render(duck, "-o", tmp_path / "file.png", *SIZE).returncode == 0
    done = piped(duck, "--input-format", "glb", "--format", "png", "-o", "-", *SIZE)
    assert done.returncode == 0, done.stderr
    assert done.stdout == (tmp_path / "file.png").read_bytes()


def test_an_obj_whose_mtl_would_have_to_be_found_is_refused_or_read_from_input_dir(models,
                                                                                   tmp_path):
    spider = models / "assimp-spider" / "spider.obj"
    done = piped(spider, "--input-format", "obj", "-o", tmp_path / "pipe.png", *SIZE)
    assert done.returncode == 1 and not (tmp_path / "pipe.png").exists()
    err = done.stderr.decode().strip()
    assert len(err.splitlines()) == 1
    assert "spider.mtl" in err and "--input-dir" in err
    assert render(spider, "-o", tmp_path / "file.png", *SIZE).returncode == 0
    done = piped(spider, "--input-format", "obj", "--input-dir", spider.parent,
                 "-o", tmp_path / "pipe.png", "--depfile", tmp_path / "pipe.d", *SIZE)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "pipe.png").read_bytes() == (tmp_path / "file.png").read_bytes()
    # the textures came from --input-dir too: the depfile names them, and no temporary file
    deps = (tmp_path / "pipe.d").read_text()
    assert "spider.mtl" in deps and "SpiderTex.jpg" in deps and "stdin" not in deps


def test_a_gltf_with_external_files_is_refused_or_read_from_input_dir(models, tmp_path):
    suzanne = models / "khronos-suzanne" / "Suzanne.gltf"
    done = piped(suzanne, "--input-format", "gltf", "-o", tmp_path / "pipe.png", *SIZE)
    assert done.returncode == 1
    err = done.stderr.decode().strip()
    assert len(err.splitlines()) == 1 and "Suzanne.bin" in err and "--input-dir" in err
    assert render(suzanne, "-o", tmp_path / "file.png", *SIZE).returncode == 0
    done = piped(suzanne, "--input-format", "gltf", "--input-dir", suzanne.parent,
                 "-o", tmp_path / "pipe.png", *SIZE)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "pipe.png").read_bytes() == (tmp_path / "file.png").read_bytes()


def test_a_broken_scene_from_a_pipe_is_one_line_naming_standard_input(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    done = piped(bad, "--input-format", "obj", "-o", tmp_path / "x.png")
    err = done.stderr.decode().strip()
    assert done.returncode == 1 and len(err.splitlines()) == 1
    assert err.startswith("render: error: -: line 2") and str(tmp_path) not in err


@pytest.mark.parametrize("args, message", [
    (["-", "-o", "x.png"], "needs --input-format"),
    (["house", "--input-format", "obj", "-o", "x.png"], "standard input (SCENE '-')"),
    (["-", "--input-format", "ply", "--input-dir", ".", "-o", "x.png"], "names none"),
    (["-", "--input-format", "dae", "-o", "x.png"], "--input-format"),
])
def test_usage_errors(tmp_path, args, message):
    done = render(*args, stdin=subprocess.DEVNULL, cwd=tmp_path)
    assert done.returncode == 2
    assert message in done.stderr.decode()


def test_the_help_says_where_the_files_of_a_piped_scene_come_from():
    text = render("--help").stdout.decode()
    assert "--input-format" in text and "--input-dir DIR" in text
    assert "the folder the relative files" in " ".join(text.lower().split())
