"""The README's own examples run (issue: its duck example cut the duck's head off).

Every ``render ...`` command of the README's shell code blocks is run, in this process and
in one working folder, in the README's order: it must exit 0, and every picture it writes
(PNG and the other raster formats, every frame of a GIF or APNG, numbered frames, a batch's
outputs) must hold its object inside the frame, not touching the border. Commands that
write no picture (``render views``, ``render info``, vector and 3D files) must exit 0 and
write something.

Placeholders (``scene.obj``, ``model.glb``, ``bunny.obj``...) stand for models of
``../shared/models``: ``PLACEHOLDERS`` maps them, and any other file name a command gives is
looked for among the models by its name; a name found nowhere fails the test, naming it. A
manifest the README shows (a toml block whose first line is ``# NAME.toml``) is written
as it is, its scenes mapped the same way; a light file it only names is made here. The
golden folder a ``--check`` compares with is made from the outputs of the batch run before
it, as a project would have committed them. A line whose comment ends in ``[not run]``
(installation, a cluster, a long campaign) is left out.

Nothing here depends on how the README is worded: only on its fenced code blocks.
"""
from __future__ import annotations

import io
import os
import re
import shlex
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

from vrender.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SHARED = ROOT.parent / "shared" / "models"
OWN = ROOT / "tests" / "models"

#: the README's placeholders, as models of ../shared/models (or tests/models)
PLACEHOLDERS = {
    "scene.obj": "assimp-spider/spider.obj",
    "model.glb": "khronos-box-vertex-colors/BoxVertexColors.glb",
    "bunny.obj": "stanford-bunny/stanford-bunny.obj",
    "spot.obj": "spot/spot_quadrangulated.obj",
    "Duck.glb": "khronos-duck/Duck.glb",
}
#: the files a command reads, by extension (a scene, a texture, a view or light file)
INPUTS = (".obj", ".gltf", ".glb", ".ply", ".stl", ".off", ".toml", ".json", ".png", ".jpg")
#: the options whose value is a file a command writes
WRITES = ("-o", "--output", "--report", "--check-report", "--diff-image")
PICTURES = (".png", ".gif", ".apng", ".webp", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
LIGHTS = '[[light]]\nkind = "point"\nlocation = [7, 5, 12]\ncolor = "yellow"\n'
NOT_RUN = "[not run]"


# ---- reading the README -----------------------------------------------------------------

def code_blocks(text: str):
    """(language, lines) of each fenced code block."""
    block, language = None, ""
    for line in text.splitlines():
        fence = re.match(r"^\s*```\s*([\w+-]*)", line)
        if fence and block is None:
            block, language = [], fence.group(1).lower()
        elif fence:
            yield language, block
            block = None
        elif block is not None:
            block.append(line)


def shell_lines(lines):
    """The logical lines of a shell block: continuations joined, blank lines dropped."""
    out, pending = [], ""
    for line in lines:
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1] + " "
            continue
        out.append(pending + line)
        pending = ""
    return [ln.strip() for ln in out if ln.strip()]


def commands(text: str) -> list[list[str]]:
    """The ``render`` commands of the README's shell blocks, as argument lists."""
    return [args for args, _ in piped_commands(text)]


def piped_commands(text: str) -> list[tuple[list[str], str | None]]:
    """The ``render`` commands of the README's shell blocks, each with the file a ``cat
    FILE |`` before it pipes into it (or None)."""
    found = []
    for language, lines in code_blocks(text):
        if language not in ("sh", "bash", "shell", "console", ""):
            continue
        for line in shell_lines(lines):
            comment = line.split(" #", 1)[1] if " #" in line else ""
            if comment.strip().endswith(NOT_RUN):
                continue
            words = shlex.split(line, comments=True)
            segment, piped = [], None
            for word in words + ["&&"]:
                if word in ("&&", "||", ";", "|"):
                    program = [w for w in segment if not re.match(r"^\w+=", w)]
                    if program and (program[0] == "render" or program[0].endswith("/render")):
                        found.append((program[1:], piped))
                    piped = program[1] if word == "|" and program[:1] == ["cat"] else None
                    segment = []
                else:
                    segment.append(word)
    return found


def manifests(text: str) -> dict[str, str]:
    """{file name: text} of the toml blocks that name themselves on their first line."""
    out = {}
    for language, lines in code_blocks(text):
        if language == "toml" and lines and re.match(r"^#\s*\S+\.toml\s*$", lines[0]):
            out[lines[0].lstrip("#").strip()] = "\n".join(lines) + "\n"
    return out


# ---- the working folder -----------------------------------------------------------------

def model(name: str) -> Path:
    """The model a file name of the README stands for."""
    base = Path(name).name
    if base in PLACEHOLDERS:
        return SHARED / PLACEHOLDERS[base]
    for folder in (SHARED, OWN):
        hits = sorted(folder.rglob(base))
        if hits:
            return hits[0]
    pytest.fail(f"the README names '{name}': map it to a model in PLACEHOLDERS")


def prepare_inputs(args: list[str], work: Path, text: str) -> list[str]:
    """The arguments with each file a command reads made present: a manifest of the README
    written, a light file made, a model's placeholder replaced by the model."""
    out = []
    shown = manifests(text)
    for k, word in enumerate(args):
        previous = args[k - 1] if k else ""
        if previous in WRITES or word.startswith("-") or "{" in word or \
                Path(word).suffix.lower() not in INPUTS or (work / word).exists():
            out.append(word)
            continue
        if word in shown:
            (work / word).write_text(mapped_manifest(shown[word]))
            out.append(word)
        elif word.endswith(".toml") and previous == "--light-file":
            (work / word).write_text(LIGHTS)
            out.append(word)
        else:
            out.append(str(model(word)))
    return out


def mapped_manifest(text: str) -> str:
    """A manifest with each of its scene files replaced by the model it stands for."""
    table = tomllib.loads(text)
    scenes = list(table.get("scenes", []))
    for jobs in table.get("jobs", []):
        scenes += list(jobs.get("scenes", []))
    from vrender.scenes import BUILTIN

    for scene in dict.fromkeys(scenes):
        if scene.lower() not in BUILTIN:
            text = text.replace(f'"{scene}"', f'"{model(scene)}"')
    return text


def make_goldens(args: list[str], work: Path) -> None:
    """The golden folder of a ``--check`` that is not there yet: the outputs of the batch run
    before it (every picture under the manifest's output folder)."""
    if "--check" not in args:
        return
    golden = work / args[args.index("--check") + 1]
    if golden.exists():
        return
    manifest = next(a for a in args if a.endswith(".toml"))
    template = tomllib.loads((work / manifest).read_text())["output"]
    outputs = work / template.split("{", 1)[0].rsplit("/", 1)[0]
    shutil.copytree(outputs, golden, ignore=shutil.ignore_patterns(".vrender-batch.json"))


def snapshot(work: Path) -> dict:
    return {p: p.stat().st_mtime_ns for p in work.rglob("*") if p.is_file()}


# ---- checking what a command wrote ------------------------------------------------------

def frames(path: Path):
    with Image.open(path) as im:
        for frame in ImageSequence.Iterator(im):
            yield np.asarray(frame.convert("RGBA"))


def inside(rgba: np.ndarray) -> bool:
    """Whether what is drawn keeps off the border: pixels unlike the corners' background."""
    background = rgba[0, 0]
    drawn = np.any(rgba != background, axis=2)
    if rgba[..., 3].min() < 255 and background[3] == 0:
        drawn = rgba[..., 3] > 0
    border = np.concatenate([drawn[0], drawn[-1], drawn[:, 0], drawn[:, -1]])
    return bool(drawn.any()) and not border.any()


@pytest.fixture(scope="module")
def readme() -> str:
    return README.read_text()


def test_the_readme_has_its_examples_and_marks_what_is_not_run(readme):
    found = commands(readme)
    assert len(found) >= 30
    assert ["views"] in found
    marked = [ln for _, lines in code_blocks(readme) for ln in shell_lines(lines)
              if ln.rstrip().endswith(NOT_RUN)]
    # the installation lines, the cluster and the long fuzzing campaign
    assert any("pip install" in ln for ln in marked)
    assert any("--scheduler" in ln for ln in marked)
    assert any("HYPOTHESIS_PROFILE=long" in ln for ln in marked)
    assert not any("--scheduler" in " ".join(c) for c in found)


def test_every_render_command_of_the_readme_runs_and_frames_its_object(readme, tmp_path,
                                                                      monkeypatch,
                                                                      capfdbinary):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    pictures = 0
    for args, piped in piped_commands(readme):
        args = prepare_inputs(args, work, readme)
        make_goldens(args, work)
        before = snapshot(work)
        if piped is not None:
            monkeypatch.setattr("sys.stdin", io.TextIOWrapper(open(model(piped), "rb")))
        code = main(list(args))
        out, err = capfdbinary.readouterr()
        shown = "render " + shlex.join(args)
        assert code == 0, f"{shown}: exit {code}: {err.decode(errors='replace')[-400:]}"
        wrote = [p for p, t in snapshot(work).items() if before.get(p) != t]
        if not wrote:
            assert out.strip(), f"{shown}: printed and wrote nothing"
        for path in wrote:
            assert path.stat().st_size > 0, f"{shown}: {path} is empty"
            if path.suffix.lower() in PICTURES and path.parent.name != "golden":
                for k, rgba in enumerate(frames(path)):
                    assert inside(rgba), f"{shown}: {path.relative_to(work)} frame {k}: " \
                                         "the object touches the border (or is not there)"
                    pictures += 1
    assert pictures > 100  # the orbits' frames and the batch's outputs among them
