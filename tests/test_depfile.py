"""Make depfiles (--depfile, the manifest's depfile key): gcc -MD's format, every file a
render read, written after its output and never on failure, and a real GNU make that rebuilds
exactly the pictures whose inputs changed."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from vrender.renderer.export.depfile import escape, rule

RENDER = [sys.executable, "-m", "vrender.cli.main"]
MAKE = shutil.which("make")

QUAD = """mtllib {name}.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl skin
f 1/1 2/2 3/3 4/4
"""


def render(*args, cwd=None):
    return subprocess.run(RENDER + [str(a) for a in args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def textured(folder: Path, name: str, texture: str, colour) -> None:
    """An OBJ quad, its .mtl and its texture (``texture`` may hold spaces)."""
    (folder / f"{name}.obj").write_text(QUAD.format(name=name))
    (folder / f"{name}.mtl").write_text(f"newmtl skin\nKd 1 1 1\nmap_Kd {texture}\n")
    Image.new("RGB", (4, 4), colour).save(folder / texture)


def parse(depfile: Path) -> tuple[list, list]:
    """Targets and prerequisites of a one-rule depfile, unescaped as make reads them."""
    text = depfile.read_text().replace("\\\n", " ").rstrip("\n")
    targets, _, deps = text.partition(":")
    def words(s):
        out, cur, i = [], "", 0
        while i < len(s):
            if s[i] == "\\" and i + 1 < len(s) and s[i + 1] in " #":
                cur += s[i + 1]
                i += 2
                continue
            if s[i].isspace():
                if cur:
                    out.append(cur)
                cur = ""
            else:
                cur += s[i]
            i += 1
        return out + ([cur] if cur else [])
    return words(targets), words(deps)


def test_names_are_escaped_as_gcc_escapes_them_for_make():
    assert escape("plain.png") == "plain.png"
    assert escape("tex one.png") == "tex\\ one.png"
    assert escape("a\tb") == "a\\\tb"
    assert escape("odd#name") == "odd\\#name"
    assert escape("cost$") == "cost$$"
    # a backslash before a blank is doubled, one elsewhere is left alone
    assert escape("dir\\ x") == "dir\\\\\\ x"
    assert escape("dir\\x") == "dir\\x"
    with pytest.raises(Exception, match="line break"):
        escape("a\nb")
    text = rule(["out.png"], [f"input{i:02d}.obj" for i in range(12)])
    assert text.startswith("out.png: input00.obj") and text.endswith("input11.obj\n")
    assert all(len(line) <= 80 for line in text.splitlines())
    assert " \\\n " in text


def test_a_render_lists_the_obj_its_mtl_and_textures(tmp_path):
    textured(tmp_path, "quad", "tex one.png", "red")
    done = render("quad.obj", "-o", "quad.png", "--depfile", "quad.png.d", "--size", "32x24",
                  cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    targets, deps = parse(tmp_path / "quad.png.d")
    assert targets == ["quad.png"]
    assert deps == ["quad.obj", "quad.mtl", "tex one.png"]
    out, dep = tmp_path / "quad.png", tmp_path / "quad.png.d"
    assert dep.stat().st_mtime_ns >= out.stat().st_mtime_ns


def test_a_gltf_lists_its_buffers_and_images_and_the_view_and_light_files(tmp_path, models):
    shutil.copytree(models / "khronos-suzanne", tmp_path / "suzanne")
    (tmp_path / "view.toml").write_text('base = "cabinet"\n')
    (tmp_path / "lights.toml").write_text('[[light]]\nkind = "directional"\n'
                                          'direction = [0, 0, -1]\n')
    done = render("suzanne/Suzanne.gltf", "-o", "s.png", "--size", "32x24", "--view-file",
                  "view.toml", "--light-file", "lights.toml", "--depfile", "s.d", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    targets, deps = parse(tmp_path / "s.d")
    assert targets == ["s.png"]
    assert deps == ["suzanne/Suzanne.gltf", "suzanne/Suzanne.bin",
                    "suzanne/Suzanne_BaseColor.png", "suzanne/Suzanne_MetallicRoughness.png",
                    "view.toml", "lights.toml"]


def test_a_failed_render_writes_neither_output_nor_depfile(tmp_path):
    (tmp_path / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    done = render("broken.obj", "-o", "b.png", "--depfile", "b.d", cwd=tmp_path)
    assert done.returncode == 1 and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "b.png").exists() and not (tmp_path / "b.d").exists()
    done = render("house", "-o", "-", "--format", "png", "--depfile", "x.d", cwd=tmp_path)
    assert done.returncode == 2 and "--depfile" in done.stderr


def test_an_orbit_names_every_frame_or_the_movie(tmp_path):
    textured(tmp_path, "quad", "t.png", "blue")
    done = render("orbit", "quad.obj", "--frames", "3", "--size", "32x24", "-o",
                  "frames/{frame:02d}.png", "--depfile", "frames.d", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert parse(tmp_path / "frames.d") == (
        ["frames/00.png", "frames/01.png", "frames/02.png"], ["quad.obj", "quad.mtl", "t.png"])
    done = render("orbit", "quad.obj", "--frames", "3", "--size", "32x24", "-o", "q.gif",
                  "--depfile", "q.d", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert parse(tmp_path / "q.d") == (["q.gif"], ["quad.obj", "quad.mtl", "t.png"])


def test_a_manifest_writes_one_depfile_beside_each_output(tmp_path):
    textured(tmp_path, "quad", "tex one.png", "green")
    (tmp_path / "m.toml").write_text('scenes = ["quad.obj", "house"]\nsize = "32x24"\n'
                                     'output = "out/{scene}.png"\ndepfile = "{output}.d"\n')
    done = render("batch", "m.toml", "-j", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    targets, deps = parse(tmp_path / "out" / "quad.png.d")
    assert targets == ["out/quad.png"]
    assert deps == ["quad.obj", "quad.mtl", "tex one.png"]
    assert parse(tmp_path / "out" / "house.png.d") == (["out/house.png"], [])
    # a job that is up to date gets back a depfile that went missing, without a render
    (tmp_path / "out" / "quad.png.d").unlink()
    again = render("batch", "m.toml", "-j", "1", cwd=tmp_path)
    assert "0 done, 2 skipped" in again.stderr
    assert parse(tmp_path / "out" / "quad.png.d")[1] == deps


@pytest.mark.skipif(MAKE is None, reason="GNU make is part of the build machine")
def test_gnu_make_rebuilds_exactly_the_pictures_whose_texture_changed(tmp_path):
    textured(tmp_path, "a", "tex one.png", "red")
    textured(tmp_path, "b", "tex2.png", "blue")
    render_cmd = " ".join(RENDER)
    (tmp_path / "Makefile").write_text(f"""\
PICS := a.png b.png
all: $(PICS)
%.png: %.obj
\t{render_cmd} $< -o $@ --depfile $@.d --size 32x24 -q
-include $(PICS:=.d)
""")

    def make():
        done = subprocess.run([MAKE, "-j2"], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout

    def stamps():
        return {p: (tmp_path / p).stat().st_mtime_ns for p in ("a.png", "b.png")}

    make()
    assert "Nothing to be done" in make()
    # everything made a minute ago, then the texture with a space in its name touched now:
    # only a.png reads it
    past = os.stat(tmp_path / "a.png").st_mtime - 60
    for p in tmp_path.iterdir():
        os.utime(p, (past - (10 if p.suffix in (".obj", ".mtl", ".png") and
                             not (tmp_path / (p.name + ".d")).exists() else 0),) * 2)
    first = stamps()
    (tmp_path / "tex one.png").touch()
    out = make()
    now = stamps()
    assert now["a.png"] != first["a.png"] and now["b.png"] == first["b.png"], out
    assert out.count("--depfile") == 1 and "a.obj" in out
    # and the material library of b
    (tmp_path / "b.mtl").touch()
    out = make()
    after = stamps()
    assert after["b.png"] != now["b.png"] and after["a.png"] == now["a.png"], out
    assert out.count("--depfile") == 1 and "b.obj" in out
