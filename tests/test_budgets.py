"""A scene too large for the chosen backend fails with advice, not a hang (SPEC §8).

The object-space backends count their work (depth-sort: grid entries visited and pairs
tested; BSP: polygons scored and classified, and the polygons in the tree; the visible
fragments: overlapping pairs, the work of the boolean operations) and stop with a
one-line WorkLimitError that names --hsr zbuffer and --hsr-budget once it passes a limit
that ordinary scenes stay far below. The limits are counts, not clocks, so whether a scene
passes does not depend on the machine or its load.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import naive
from vrender.renderer.errors import RenderError, WorkLimitError
from vrender.renderer.hsr import bsp, depthsort, fragments
from vrender.renderer.load import load_scene
from vrender.renderer.pipeline import RenderOptions, fragments as view_fragments, render

RENDER = Path(sys.executable).with_name("render")
PRECIOUS = b"an earlier render, which a failed one must not touch"


def dense_soup_obj(path: Path, n: int, size: float, seed: int = 1) -> Path:
    """n large random triangles in the unit cube: every pair overlaps on screen and most
    cut each other, the worst case of both object-space backends."""
    soup = naive.random_soup(n, size, seed, space="world")
    with open(path, "w") as fh:
        np.savetxt(fh, soup.xyzw[:, :3], fmt="v %.9f %.9f %.9f")
        np.savetxt(fh, soup.vert.reshape(-1, 3) + 1, fmt="f %d %d %d")
    return path


def run(*args, timeout=300):
    return subprocess.run([str(RENDER), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def assert_fails_with_advice(proc, out: Path, backend: str):
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert backend in lines[0] and "--hsr zbuffer" in lines[0] and "--hsr-budget" in lines[0]
    assert out.read_bytes() == PRECIOUS
    assert sorted(p.name for p in out.parent.iterdir()) == sorted(
        p.name for p in out.parent.iterdir() if not p.name.startswith("."))


@pytest.mark.slow
def test_the_default_limits_leave_a_real_mesh_far_inside(models):
    """The Stanford bunny uses under a tenth of every limit (69,451 triangles, trimetric)."""
    scene = load_scene(str(models / "stanford-bunny" / "stanford-bunny.obj"))
    options = RenderOptions(view="trimetric", size=(200, 150))
    r = render(scene, RenderOptions(**{**options.__dict__, "hsr": "depthsort"}))
    ds = r.stats["depthsort"]
    assert 10 * ds["work"] < depthsort.work_limit(ds["n_in"])
    r = render(scene, RenderOptions(**{**options.__dict__, "hsr": "bsp"}))
    tree = r.stats["bsp"]
    max_work, max_polys = bsp.limits(tree["polygons_in"] - tree["degenerate"])
    assert 10 * tree["work"] < max_work and 10 * tree["polygons_out"] < max_polys
    frags = view_fragments(scene, RenderOptions(**{**options.__dict__, "hsr": "bsp"}))
    assert 10 * frags.stats["pairs"] < fragments.pair_limit(frags.stats["polygons"])


def test_depth_sort_stops_past_its_work_limit():
    soup = naive.random_soup(300, 0.5, 3)
    with pytest.raises(WorkLimitError, match=r"steps on 300 polygons \(limit 20,000\).*zbuffer"):
        depthsort.depth_sort(soup, max_work=20_000)
    out, stats = depthsort.depth_sort(soup, max_work=10 ** 12, max_splits=10 ** 9)
    assert 20_000 < stats["work"] < 10 ** 12


def test_depth_sort_stops_at_its_split_limit_and_the_budget_scales_it():
    """Splits are work too: past the limit the sort stops rather than paint a cycle in
    list order (a picture that is written has every cycle split)."""
    soup = naive.random_soup(300, 0.5, 3)
    _, stats = depthsort.depth_sort(soup, max_work=10 ** 12, max_splits=10 ** 9)
    needed = stats["splits"]
    assert needed > depthsort.split_limit(300) and stats["unresolved"] == 0
    with pytest.raises(WorkLimitError, match=r"limit of 2,464 splits on 300 polygons.*zbuffer"):
        depthsort.depth_sort(soup, max_work=10 ** 12)
    budget = 1.01 * needed / depthsort.split_limit(300)
    _, again = depthsort.depth_sort(soup, max_work=10 ** 12,
                                    max_splits=depthsort.split_limit(300, budget))
    assert again["splits"] == needed


def test_bsp_build_stops_past_its_work_limit(monkeypatch):
    soup = naive.random_soup(300, 0.5, 3, space="world")
    tree = bsp.BSPTree.build(soup)
    monkeypatch.setattr(bsp, "WORK_BASE", tree.stats["work"] // 2)
    monkeypatch.setattr(bsp, "WORK_PER_POLYGON", 0)
    with pytest.raises(WorkLimitError, match=r"steps \(limit [\d,]+\).*--hsr zbuffer"):
        bsp.BSPTree.build(soup)


def test_bsp_build_stops_when_the_tree_outgrows_its_size_limit(monkeypatch):
    soup = naive.random_soup(300, 0.5, 3, space="world")
    grown = bsp.BSPTree.build(soup).stats["polygons_out"]
    monkeypatch.setattr(bsp, "POLYGONS_BASE", grown // 2)
    monkeypatch.setattr(bsp, "POLYGONS_PER_POLYGON", 0)
    with pytest.raises(WorkLimitError,
                       match=r"polygons, [\d,]+ splits \(limit [\d,]+\).*--hsr zbuffer"):
        bsp.BSPTree.build(soup)


def test_visible_fragments_stop_past_their_pair_limit(monkeypatch):
    soup = naive.random_soup(200, 0.5, 3)
    with pytest.raises(WorkLimitError, match=r"pairs of 200 polygons \(limit 1,000\).*zbuffer"):
        fragments.visible_fragments(soup, max_pairs=1000)
    frags = fragments.visible_fragments(soup)
    assert frags.stats["pairs"] > 1000
    scene, options = load_scene("house"), RenderOptions(size=(64, 48), hsr="bsp")
    assert view_fragments(scene, options).stats["pairs"] > 0
    monkeypatch.setattr(fragments, "PAIRS_BASE", 0)
    monkeypatch.setattr(fragments, "PAIRS_PER_POLYGON", 0)
    with pytest.raises(WorkLimitError, match="visible fragments stopped"):
        view_fragments(scene, options)


def test_a_larger_budget_lets_the_same_scene_through():
    scene = load_scene("house")
    tight = RenderOptions(size=(64, 48), hsr="depthsort", hsr_budget=1e-9)
    with pytest.raises(RenderError, match="depth-sort stopped"):
        render(scene, tight)
    r = render(scene, RenderOptions(size=(64, 48), hsr="depthsort", hsr_budget=1.0))
    assert (r.tri_id >= 0).any()


def test_the_cli_reports_the_budget_in_one_line(tmp_path):
    scene = dense_soup_obj(tmp_path / "soup.obj", 200, 0.5)
    out = tmp_path / "out.png"
    for backend, name in (("depthsort", "depth-sort"), ("bsp", "BSP tree")):
        out.write_bytes(PRECIOUS)
        proc = run(scene, "--hsr", backend, "--hsr-budget", "1e-6", "--size", "64x64",
                   "-o", out)
        assert_fails_with_advice(proc, out, name)
        # the soup's polygons cut each other: depth-sort needs more splits than 8 n + 64
        proc = run(scene, "--hsr", backend, "--size", "64x64", "--hsr-budget", "16",
                   "-o", out)
        assert proc.returncode == 0, proc.stderr
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
@pytest.mark.parametrize("backend, name", [("bsp", "BSP tree"), ("depthsort", "depth-sort")])
def test_a_tangled_soup_fails_with_advice_under_the_default_limits(tmp_path, backend, name):
    """8,000 large triangles cutting each other: unbounded, the BSP tree grows to 2,581 times
    the input (20.6M polygons, 103 s, 11 GB) and depth-sort runs 11 minutes. Under the
    default limits each stops with advice within seconds; the z-buffer renders the scene."""
    scene = dense_soup_obj(tmp_path / "tangle.obj", 8000, 0.5)
    out = tmp_path / "out.png"
    out.write_bytes(PRECIOUS)
    # the timeout is the "not a hang": it raises if the backend runs on
    proc = run(scene, "--hsr", backend, "--no-cull", "--size", "256x256", "-o", out,
               timeout=240)
    assert_fails_with_advice(proc, out, name)
    proc = run(scene, "--hsr", "zbuffer", "--size", "256x256", "-o", out)
    assert proc.returncode == 0, proc.stderr
