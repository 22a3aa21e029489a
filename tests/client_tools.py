"""Third-party programs that read our outputs, and the comparisons of their pictures with ours.

The clients (installed by ``.ci/run``; ``build/clients/`` holds the ones not from Debian):
resvg (PyPI resvg-cli, in its own venv), rsvg-convert (librsvg), pdftoppm (poppler),
view3dscene and tovrmlx3d (Castle Game Engine), Coin3D's strict VRML97 reader (a small
checker compiled here from ``clients/coin_vrml_check.cpp``), Ruffle in headless Chromium
(npm @ruffle-rs/ruffle and playwright-core). A missing client fails the test that needs it
(CI installs them all), with the command that installs it.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
CLIENTS = Path(os.environ.get("VRENDER_CLIENTS", ROOT / "build" / "clients"))
HERE = Path(__file__).resolve().parent

INSTALL = "bash .ci/run installs it (.ci/clients)"

#: a pixel is different when its channels differ by more than this in sum (out of 765):
#: antialiasing and rounding inside areas stay far below, a wrong colour far above
PIXEL_TOLERANCE = 96
#: pictures agree when at most this share of the reference's interior pixels differ
INTERIOR_TOLERANCE = 0.01
#: silhouettes agree when their intersection over union is at least this
SILHOUETTE_IOU = 0.9


def tool(name: str) -> str:
    """The path of a client program, or the test fails saying how to install it."""
    candidates = {"resvg": [os.environ.get("RESVG"), CLIENTS / "resvg-venv" / "bin" / "resvg"]}
    for c in candidates.get(name, []):
        if c and Path(c).is_file():
            return str(c)
    found = shutil.which(name)
    if not found:
        pytest.fail(f"{name} is not installed; {INSTALL}")
    return found


def node_dir() -> Path:
    """The folder whose node_modules holds Ruffle and playwright-core."""
    d = CLIENTS / "node"
    if not (d / "node_modules" / "@ruffle-rs" / "ruffle").is_dir() or not \
            (d / "node_modules" / "playwright-core").is_dir():
        pytest.fail(f"Ruffle (npm @ruffle-rs/ruffle, playwright-core) is not in {d}; {INSTALL}")
    tool("node")
    tool("chromium")
    return d


def coin_checker() -> str:
    """Coin3D's strict VRML97 reader: the checker, compiled on first use."""
    src = HERE / "clients" / "coin_vrml_check.cpp"
    binary = CLIENTS / "coin_vrml_check"
    if not binary.is_file() or binary.stat().st_mtime < src.stat().st_mtime:
        CLIENTS.mkdir(parents=True, exist_ok=True)
        p = subprocess.run([tool("g++"), "-O1", "-o", str(binary), str(src), "-lCoin"],
                           capture_output=True, text=True)
        if p.returncode != 0:
            pytest.fail(f"cannot build the Coin3D checker (Debian libcoin-dev): {p.stderr[:300]}")
    return str(binary)


# ---- pictures -------------------------------------------------------------------------------

def load_rgb(path, over=(255, 255, 255)) -> np.ndarray:
    """(H, W, 3) int16 picture, a transparent one composited over ``over``."""
    rgba = np.asarray(Image.open(path).convert("RGBA"), np.float64)
    alpha = rgba[..., 3:] / 255.0
    return np.rint(rgba[..., :3] * alpha + np.asarray(over, float) * (1 - alpha)).astype(np.int16)


def interior(ref: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels whose 3x3 neighbourhood has one colour (not on an edge)."""
    pad = np.pad(ref, ((1, 1), (1, 1), (0, 0)), mode="edge")
    out = np.ones(ref.shape[:2], bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out &= np.abs(pad[dy:dy + ref.shape[0], dx:dx + ref.shape[1]] - ref).sum(axis=2) <= 6
    return out


def mismatch(img: np.ndarray, ref: np.ndarray) -> float:
    """Share of the reference's interior pixels that ``img`` draws in another colour."""
    assert img.shape == ref.shape, (img.shape, ref.shape)
    inside = interior(ref)
    bad = (np.abs(img - ref).sum(axis=2) > PIXEL_TOLERANCE) & inside
    return float(bad.sum() / max(inside.sum(), 1))


def silhouette(img: np.ndarray, background) -> np.ndarray:
    bg = np.rint(np.asarray(background[:3], float) * 255)
    return np.abs(img - bg).sum(axis=2) > PIXEL_TOLERANCE


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


# ---- the clients ----------------------------------------------------------------------------

def resvg(svg: Path, png: Path) -> None:
    _run([tool("resvg"), str(svg), str(png)])


def rsvg(svg: Path, png: Path) -> None:
    _run([tool("rsvg-convert"), "-o", str(png), str(svg)])


def pdftoppm(pdf: Path, png: Path) -> None:
    """The page at 72 dpi: one pixel per point, as the PDF writer maps them."""
    _run([tool("pdftoppm"), "-png", "-r", "72", "-singlefile", str(pdf), str(png.with_suffix(""))])


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, **kw)
    assert p.returncode == 0, f"{Path(cmd[0]).name} failed ({p.returncode}): {p.stderr[:500]}"
    return p


def tovrmlx3d(path: Path) -> list:
    """tovrmlx3d's complaints about a file (it exits 0 on most of them)."""
    p = subprocess.run([tool("tovrmlx3d"), str(path)], capture_output=True, text=True,
                       timeout=120, env=dict(os.environ, HOME=tempfile.mkdtemp()))
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    return lines + ([f"exit {p.returncode}"] if p.returncode else [])


def coin(path: Path) -> tuple:
    """Coin3D's messages on reading a file as VRML97, and the triangles it counted (None
    when it read nothing)."""
    p = subprocess.run([coin_checker(), str(path)], capture_output=True, text=True, timeout=120)
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    m = re.search(r"triangles: (\d+)", p.stdout)
    return (lines + ([f"exit {p.returncode}"] if p.returncode and not lines else []),
            int(m.group(1)) if m else None)


def view3dscene(path: Path, png: Path, size=(400, 300)) -> list:
    """Screenshot of a 3D file from its first viewpoint in view3dscene (under Xvfb), and the
    warnings and errors of its log, which it writes under $HOME, not to stderr (so each run
    gets its own HOME), and of its console (it exits 0 when loading fails)."""
    home = Path(tempfile.mkdtemp(prefix="v3d-home-"))
    try:
        cmd = [tool("view3dscene"), str(path), "--geometry", f"{size[0]}x{size[1]}",
               "--hide-extras", "--no-sound", "--screenshot", "0", str(png)]
        if not os.environ.get("DISPLAY"):
            cmd = [tool("xvfb-run"), "-a", "-s", "-screen 0 1280x1024x24"] + cmd
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=180,
                           env=dict(os.environ, HOME=str(home)))
        log = home / ".config" / "view3dscene" / "view3dscene.log"
        text = p.stdout + p.stderr + (log.read_text(errors="replace") if log.exists() else "")
        problems = [line for line in text.splitlines()
                    if ("Warning" in line or "Error" in line or "Exception" in line)
                    and "ApplicationConfig" not in line and "OpenAL" not in line]
        if not png.exists():
            problems.append("no screenshot")
        return problems
    finally:
        shutil.rmtree(home, ignore_errors=True)


def ruffle(movies: list, out_dir: Path) -> dict:
    """Play SWF movies in Ruffle in one headless Chromium session: per movie its screenshot
    path, Ruffle's metadata (numFrames, width, height, ...) and its WARN/ERROR lines."""
    script = HERE / "clients" / "ruffle_shots.cjs"
    p = subprocess.run([tool("node"), str(script), str(out_dir)] + [str(m) for m in movies],
                       capture_output=True, text=True, timeout=600, cwd=node_dir())
    results = {}
    for line in p.stdout.splitlines():
        if line.startswith("{"):
            r = json.loads(line)
            results[Path(r["swf"]).name] = r
    missing = [m for m in movies if Path(m).name not in results]
    assert not missing, f"Ruffle gave no result for {missing}: {p.stderr[-800:]}"
    return results
