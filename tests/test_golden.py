"""Golden images (SPEC §9): what a person sees, compared pixel by pixel.

``golden/manifest.toml`` is a `render batch` manifest: the project's regression check is the
users' tool, ``render batch golden/manifest.toml --check golden``. Here the same jobs
(``renderer/jobs/manifest.py``) are rendered as the batch renders them (``workers.run_task``) and
compared with the same code (``compare.check_file``, the comparison of ``render diff``), one
test per picture, under the manifest's ``[check]`` tolerances: with delta the largest
difference over R, G, B, A of a pixel on the 0..255 scale, at most ``max_bad_fraction`` of
the pixels may have delta > ``channel_tol``, and the RMS of delta may be at most ``max_rms``.

A mismatch (or a missing golden) writes the actual picture and the difference (|delta| x 10
over a dimmed copy of the golden, bad pixels in magenta) under ``build/golden-results/`` and
says so. ``make golden`` (``pytest tests/test_golden.py --golden-update``, or ``render batch
golden/manifest.toml --check golden --update``) rewrites them: look at every changed picture
before committing it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vrender.renderer.jobs.compare import Tolerance, check_file, compare_pictures
from vrender.renderer.jobs.manifest import read_manifest
from vrender.renderer.export.output import write_atomic
from vrender.renderer.jobs.workers import SceneKeeper, Task, run_task

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "golden"
RESULTS = ROOT / "build" / "golden-results"
JOBS = read_manifest(GOLDEN / "manifest.toml")
SCENES = SceneKeeper(kept=4)


@pytest.mark.parametrize("job", JOBS, ids=[j.relative for j in JOBS])
def test_golden(job, request):
    outcome = run_task(Task(job.index, job.source, job.options), SCENES)
    assert outcome.ok, outcome.error
    golden = GOLDEN / job.relative
    if request.config.getoption("--golden-update"):
        golden.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(golden, outcome.data)
        return
    actual = RESULTS / (job.relative + ".actual" + Path(job.relative).suffix)
    actual.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(actual, outcome.data)
    check = check_file(job.relative, actual, golden, Tolerance.of(job.tolerance),
                       diff_dir=RESULTS)
    if check.passed:
        actual.unlink()
        return
    update = ("make golden   (or: render batch golden/manifest.toml --check golden --update; "
              f"pytest tests/test_golden.py --golden-update -k '{job.relative}')")
    if check.comparison is None:
        pytest.fail(f"GOLDEN MISSING {job.relative}\n  actual {actual}\n  create it with: "
                    f"{update}")
    pytest.fail(f"GOLDEN MISMATCH {job.relative}\n  {check.comparison.summary()}\n  actual "
                f"{actual}, diff {check.diff_path}\n  if the change is intended: {update}")


def test_every_golden_picture_is_a_job_of_the_manifest():
    """No stale golden: each picture in golden/ is the counterpart of one job."""
    pictures = {p.relative_to(GOLDEN).as_posix() for p in GOLDEN.rglob("*.png")}
    assert pictures == {j.relative for j in JOBS}


def test_the_comparison_catches_one_wrong_polygon():
    """The metric is not blind: a single small wrong-coloured patch fails it."""
    tol = Tolerance.of(JOBS[0].tolerance)
    a = np.full((100, 100, 4), 200, np.uint8)
    b = a.copy()
    b[10:14, 10:14, :3] = 0  # 16 px of 10,000
    assert compare_pictures(a, a, tol).equal
    assert not compare_pictures(a, b, tol).equal
    c = a.copy()
    c[..., 0] += 1  # a one-level shift everywhere stays within the tolerance
    assert compare_pictures(a, c, tol).equal
