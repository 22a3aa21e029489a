"""The worked files of the README: examples/Makefile run by GNU make, examples/ci.sh run by
the shell, as a user's project would run them."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import junitparser
import pytest
import xmlschema
from PIL import Image

import vrender

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCHEMA = Path(__file__).parent / "schemas" / "junit-10.xsd"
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


def textured(folder: Path, name: str, texture: str, colour) -> None:
    (folder / f"{name}.obj").write_text(QUAD.format(name=name))
    (folder / f"{name}.mtl").write_text(f"newmtl skin\nKd 1 1 1\nmap_Kd {texture}\n")
    Image.new("RGB", (4, 4), colour).save(folder / texture)


@pytest.mark.skipif(MAKE is None, reason="GNU make is part of the build machine")
def test_the_worked_makefile_makes_every_picture_and_remakes_only_what_changed(tmp_path,
                                                                                 models):
    shutil.copy(EXAMPLES / "Makefile", tmp_path / "Makefile")
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    textured(scenes, "wood", "wood grain.png", "brown")
    textured(scenes, "stone", "stone.png", "gray")
    shutil.copy(models / "khronos-box" / "Box.glb", scenes / "box.glb")
    render = f"{sys.executable} -m vrender.cli.main"

    def make(*args):
        done = subprocess.run([MAKE, "-j2", f"RENDER={render}", "SIZE=64x48", *args],
                              cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout

    make()
    made = sorted(p.name for p in (tmp_path / "pictures").glob("*.*g"))
    assert made == ["box.png", "box.svg", "stone.png", "stone.svg", "wood.png", "wood.svg"]
    assert "Nothing to be done" in make()
    # everything a minute old, then one texture touched: its two pictures are remade
    pictures = tmp_path / "pictures"
    for p in list(scenes.iterdir()) + list(pictures.iterdir()):
        age = 120 if p.parent == scenes else 60
        t = p.stat().st_mtime - age
        os.utime(p, (t, t))
    before = {p.name: p.stat().st_mtime_ns for p in pictures.glob("*.*g")}
    (scenes / "wood grain.png").touch()
    out = make()
    after = {p.name: p.stat().st_mtime_ns for p in pictures.glob("*.*g")}
    remade = sorted(n for n in after if after[n] != before[n])
    assert remade == ["wood.png", "wood.svg"], out


def cache_copy(dest: Path) -> Path:
    """The kernels' folder (the package's own) copied, as a CI job restores it."""
    from vrender.renderer.runtime import cache

    source = Path(cache.PACKAGE_FOLDER)
    if source.is_dir():
        shutil.copytree(source, dest)
    dest.mkdir(exist_ok=True)
    return dest


def test_the_ci_script_checks_the_goldens_and_leaves_both_reports(tmp_path):
    project = tmp_path / "project"
    project.mkdir()
    (project / "renders.toml").write_text('scenes = ["house", "jewel"]\nsize = "64x48"\n'
                                          'output = "out/{scene}.png"\n')
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
               VRENDER_KERNEL_CACHE=str(cache_copy(tmp_path / "restored-cache")))
    update = subprocess.run(["render", "batch", "renders.toml", "--check", "golden", "--update",
                             "-q"], cwd=project, env=env, capture_output=True, text=True,
                            timeout=600)
    assert update.returncode == 0, update.stderr

    def ci():
        return subprocess.run(["sh", str(EXAMPLES / "ci.sh")], cwd=project, env=env,
                              capture_output=True, text=True, timeout=900)

    done = ci()
    assert done.returncode == 0, done.stdout + done.stderr
    junit, report = project / "build" / "junit.xml", project / "build" / "golden-report.html"
    xmlschema.XMLSchema(str(SCHEMA)).validate(str(junit))
    assert report.is_file() and "0 of 2 outputs differ" in report.read_text()
    # a picture that changed: exit 1, and both reports are there to be kept
    shutil.copy(project / "golden" / "house.png", project / "golden" / "jewel.png")
    junit.unlink()
    done = ci()
    assert done.returncode == 1
    suite = junitparser.JUnitXml.fromfile(str(junit))
    suite = suite if isinstance(suite, junitparser.TestSuite) else next(iter(suite))
    assert (suite.tests, suite.failures, suite.errors) == (2, 1, 0)
    assert "1 of 2 outputs differ" in report.read_text()
    assert "ci: JUnit report build/junit.xml" in done.stdout
    # the kernels came from (and went to) the cache folder the job keeps
    assert any(Path(env["VRENDER_KERNEL_CACHE"]).rglob("*.nbc"))
