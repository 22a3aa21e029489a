"""Golden images (SPEC §9): what a person sees, compared pixel by pixel.

The list lives in ``golden/manifest.toml``. A render matches its golden when, with
delta = the largest difference over R, G, B, A of a pixel on the 0..255 scale,

  * at most ``max_bad_fraction`` of the pixels have delta > ``channel_tol``, and
  * the RMS of delta over the whole image is at most ``max_rms``.

Identical arrays pass at once. A mismatch writes ``<name>.actual.png`` and ``<name>.diff.png``
(|delta| x 10 over a dimmed copy of the golden, bad pixels in magenta) under
``build/golden-results/`` and says so; a missing golden fails the same way.
``make golden`` (``pytest tests/test_golden.py --golden-update``) rewrites them: look at every
changed picture before committing it.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vrender.renderer.export import png
from vrender.renderer.load import load_scene
from vrender.renderer.pipeline import RenderOptions, render

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "golden"
RESULTS = ROOT / "build" / "golden-results"
MANIFEST = tomllib.loads((GOLDEN / "manifest.toml").read_text())
DEFAULTS = MANIFEST.get("defaults", {})
ENTRIES = [{**DEFAULTS, **e} for e in MANIFEST["golden"]]
SCENE_CACHE: dict = {}
#: manifest keys of the scene operations (renderer/operations.py), passed on as options
SCENE_OPERATIONS = ("up_axis", "explode", "explode_parts", "only", "exclude", "section")


def scene_path(spec: str) -> str:
    """Built-in names stay; 'models:...' points into the shared third-party models,
    'tests:...' into those kept with the tests (tests/models)."""
    if spec.startswith("models:"):
        return str(ROOT.parent / "shared" / "models" / spec[len("models:"):])
    if spec.startswith("tests:"):
        return str(ROOT / "tests" / "models" / spec[len("tests:"):])
    return spec


def render_entry(e) -> np.ndarray:
    spec = scene_path(e["scene"])
    if spec not in SCENE_CACHE:
        SCENE_CACHE[spec] = load_scene(spec)
    w, h = (int(v) for v in e["size"].split("x"))
    opts = RenderOptions(view=e["view"], size=(w, h), hsr=e["hsr"],
                         cull=e.get("cull"), shading=e.get("shading", "auto"),
                         edges=e.get("edges"),
                         **{k: e[k] for k in SCENE_OPERATIONS if k in e})
    return render(SCENE_CACHE[spec], opts).rgba


def compare(actual: np.ndarray, expected: np.ndarray, e) -> tuple[bool, str, np.ndarray]:
    if actual.shape != expected.shape:
        return False, f"size {actual.shape[1]}x{actual.shape[0]} vs " \
                      f"{expected.shape[1]}x{expected.shape[0]}", np.zeros(actual.shape[:2])
    delta = np.abs(actual.astype(np.int16) - expected.astype(np.int16)).max(axis=2)
    bad = delta > e["channel_tol"]
    frac = bad.mean()
    rms = float(np.sqrt(np.mean(delta.astype(float) ** 2)))
    ok = frac <= e["max_bad_fraction"] and rms <= e["max_rms"]
    worst = np.unravel_index(np.argmax(delta), delta.shape)
    msg = (f"bad {int(bad.sum())}/{bad.size} = {frac:.2%} (max {e['max_bad_fraction']:.2%}, "
           f"channel_tol {e['channel_tol']})   rms {rms:.2f} (max {e['max_rms']:.2f})   "
           f"worst delta={int(delta.max())} at (x={worst[1]}, y={worst[0]})")
    return ok, msg, delta


def diff_image(expected: np.ndarray, delta: np.ndarray, tol) -> np.ndarray:
    base = (expected[..., :3].astype(float) * 0.3 + 255 * 0.7 * 0.3)
    out = np.clip(base + np.minimum(delta * 10, 255)[..., None], 0, 255).astype(np.uint8)
    out[delta > tol] = (255, 0, 255)
    return out


@pytest.mark.parametrize("e", ENTRIES, ids=[e["file"] for e in ENTRIES])
def test_golden(e, request):
    path = GOLDEN / e["file"]
    actual = render_entry(e)
    if request.config.getoption("--golden-update"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(png.encode(actual, "png", transparent=False))
        return
    out = RESULTS / e["file"]
    update = f"make golden   (or: pytest tests/test_golden.py --golden-update -k '{e['file']}')"
    if not path.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(actual[..., :3]).save(out.with_suffix(".actual.png"))
        pytest.fail(f"GOLDEN MISSING {e['file']}\n  actual {out.with_suffix('.actual.png')}"
                    f"\n  create it with: {update}")
    expected = np.asarray(Image.open(path).convert("RGBA"))
    ok, msg, delta = compare(actual, expected, e)
    if not ok:
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(actual[..., :3]).save(out.with_suffix(".actual.png"))
        if delta.shape == expected.shape[:2]:
            Image.fromarray(diff_image(expected, delta, e["channel_tol"])).save(
                out.with_suffix(".diff.png"))
        pytest.fail(f"GOLDEN MISMATCH {e['file']} ({actual.shape[1]}x{actual.shape[0]})\n  "
                    f"{msg}\n  actual {out.with_suffix('.actual.png')} (diff alongside)\n"
                    f"  if the change is intended: {update}")


def test_the_comparison_catches_one_wrong_polygon():
    """The metric is not blind: a single small wrong-coloured patch fails it."""
    e = {**DEFAULTS}
    a = np.full((100, 100, 4), 200, np.uint8)
    b = a.copy()
    b[10:14, 10:14, :3] = 0  # 16 px of 10,000
    assert compare(a, a, e)[0]
    assert not compare(b, a, e)[0]
    c = a.copy()
    c[..., 0] += 1  # a one-level shift everywhere stays within the tolerance
    assert compare(c, a, e)[0]
