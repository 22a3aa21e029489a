"""Golden images of the vector drawings, as a third-party client draws them: the SVG of the
house in three views and of the jewel (fills, and the visible edges computed in object
space), rasterised by resvg and compared with ``tests/golden_drawings/`` by ``render diff``'s
comparison (renderer/jobs/compare.py). ``--golden-update`` writes them again."""
from pathlib import Path

import pytest

import client_tools as ct
from vrender.cli.main import main
from vrender.renderer.export.output import write_atomic
from vrender.renderer.jobs.compare import Tolerance, check_file

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden_drawings"  # not golden/: those are the manifest's jobs
RESULTS = ROOT / "build" / "golden-results" / "drawings"
DRAWINGS = [("house", "isometric"), ("house", "cabinet"), ("house", "twopoints"),
            ("house", "isometric", "--lines-only", "--hidden-lines", "dashed"),
            ("jewel", "isometric")]


def _name(drawing) -> str:
    scene, view, *extra = drawing
    return "-".join([scene, view] + [e.strip("-") for e in extra]) + ".png"


@pytest.mark.client
@pytest.mark.parametrize("drawing", DRAWINGS, ids=[_name(d)[:-4] for d in DRAWINGS])
def test_drawing_golden(drawing, tmp_path, request):
    scene, view, *extra = drawing
    svg = tmp_path / "d.svg"
    assert main([scene, "--view", view, *extra, "--size", "320x240", "-q", "-o",
                 str(svg)]) in (0, None)
    png = tmp_path / "d.png"
    ct.resvg(svg, png)
    golden = GOLDEN / _name(drawing)
    if request.config.getoption("--golden-update"):
        golden.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(golden, png.read_bytes())
        return
    RESULTS.mkdir(parents=True, exist_ok=True)
    actual = RESULTS / (_name(drawing)[:-4] + ".actual.png")
    write_atomic(actual, png.read_bytes())
    check = check_file(_name(drawing), actual, golden, Tolerance(), diff_dir=RESULTS)
    assert check.comparison is not None, f"golden missing: {golden} (--golden-update)"
    assert check.passed, f"{check.comparison.summary()}; actual {actual}, diff {check.diff_path}"
    actual.unlink()
