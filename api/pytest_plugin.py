"""The pytest plugin ``vrender`` (installed with the package): golden-image tests of pictures.

A test marked ``@pytest.mark.vrender_compare`` returns a picture (what ``vrender.render``
returns, or any (H, W, 3|4) uint8 array) or the path of a file it wrote; the plugin compares
it with ``baseline/<test name>.png`` (``.svg`` etc. for a file of that kind) beside the test
file, as ``render diff`` and ``render batch --check`` compare (``renderer/jobs/compare.py``,
``check_file``), and fails the test with one line when they differ::

    @pytest.mark.vrender_compare(max_rms=1.5)
    def test_house():
        return vrender.render("house", view="cabinet", size="320x240")

The marker takes ``baseline_dir`` (relative to the test file), ``filename`` and the
tolerances of ``render diff`` (``channel_tol``, ``max_bad_fraction``, ``max_rms``, with its
defaults). Options: ``--vrender-generate`` writes the baselines instead of comparing (the
tests pass); ``--vrender-results DIR`` keeps the expected, actual and difference pictures
(by default a folder of pytest's temporary directory); ``--vrender-report FILE.html`` writes
the report of ``render batch --check``; ``--vrender-fail-unused`` fails the run when a file
in a baseline folder was claimed by no test that ran.

Nothing of the renderer is imported until a marked test returns: a test run without such
tests pays nothing for the plugin. Without the plugin (``-p no:vrender``) a marked test is a
plain test.
"""
from __future__ import annotations

import functools
import os
import re
from pathlib import Path

import pytest

MARKER = "vrender_compare"
#: the marker's arguments: where the baseline is, and the tolerances of ``render diff``
MARKER_ARGS = ("baseline_dir", "filename", "channel_tol", "max_bad_fraction", "max_rms")
TOLERANCES = ("channel_tol", "max_bad_fraction", "max_rms")
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_name(name: str) -> str:
    """A test's name as a file name: runs of other characters than letters, digits, '.',
    '_' and '-' (the brackets and commas of parameters) become '_'."""
    return _UNSAFE.sub("_", name).strip("_") or "test"


#: the plugin's command-line options: (flag, metavar or None for a switch, help)
OPTIONS = (
    ("--vrender-generate", None,
     "Write the baselines of the tests marked vrender_compare instead of comparing with "
     "them (the tests pass)."),
    ("--vrender-results", "DIR",
     "Keep the expected, actual and difference pictures here [default: a folder in "
     "pytest's temporary directory]."),
    ("--vrender-report", "FILE.html",
     "Write an HTML report of the comparisons, worst first, the pictures of those that "
     "differ in the page (as render batch --check)."),
    ("--vrender-fail-unused", None,
     "Fail the run when a file in a baseline folder was compared by no test (run it with "
     "the whole suite)."),
)


def pytest_addoption(parser):
    group = parser.getgroup("vrender", "golden-image tests of vrender pictures")
    for flag, metavar, text in OPTIONS:
        if metavar is None:
            group.addoption(flag, action="store_true", help=text)
        else:
            group.addoption(flag, metavar=metavar, help=text)


def pytest_configure(config):
    config.addinivalue_line(
        "markers", f"{MARKER}(baseline_dir='baseline', filename=None, channel_tol=2, "
                   "max_bad_fraction=0.001, max_rms=1.0): compare the picture the test "
                   "returns with its baseline, as 'render diff' does")
    if config.getoption("vrender_generate") and config.getoption("vrender_fail_unused"):
        raise pytest.UsageError("--vrender-generate writes the baselines and compares none: "
                                "it cannot be combined with --vrender-fail-unused")
    config.pluginmanager.register(Comparisons(config), "vrender-comparisons")


class Comparisons:
    """What one run compared: the checks (``compare.Check``), the baselines the tests
    claimed and the folders they are in."""

    def __init__(self, config):
        self.config = config
        self.generate = config.getoption("vrender_generate")
        self.report = config.getoption("vrender_report")
        self.fail_unused = config.getoption("vrender_fail_unused")
        given = config.getoption("vrender_results")
        self.results = Path(given).resolve() if given else None
        self.checks: list = []
        self.written: list = []
        self.claimed: dict = {}     # baseline folder -> names and stems claimed in it
        self.unused: list = []

    # ---- where things are ------------------------------------------------------------

    def results_dir(self) -> Path:
        if self.results is None:
            factory = getattr(self.config, "_tmp_path_factory", None)
            if factory is not None:
                self.results = factory.getbasetemp() / "vrender-results"
            else:  # the tmpdir plugin turned off
                import tempfile

                self.results = Path(tempfile.mkdtemp(prefix="vrender-results-"))
        self.results.mkdir(parents=True, exist_ok=True)
        return self.results

    @staticmethod
    def marker_args(marker) -> dict:
        """The marker's arguments; ValueError for one it does not take."""
        unknown = sorted(set(marker.kwargs) - set(MARKER_ARGS))
        if unknown or marker.args:
            what = ", ".join(unknown) if unknown else "positional arguments"
            raise ValueError(f"{MARKER} takes {', '.join(MARKER_ARGS)} as keywords, not "
                             f"{what}")
        return dict(marker.kwargs)

    @staticmethod
    def folder(item, args) -> Path:
        base = Path(str(item.path)).parent
        return (base / args.get("baseline_dir", "baseline")).resolve()

    # ---- the hooks -------------------------------------------------------------------

    @pytest.hookimpl(tryfirst=True)
    def pytest_runtest_protocol(self, item, nextitem):
        """A marked test that runs (or is skipped) claims its baseline, for
        --vrender-fail-unused."""
        marker = item.get_closest_marker(MARKER)
        if marker is not None:
            try:
                args = self.marker_args(marker)
            except ValueError:
                return None  # the test fails and says why
            names = self.claimed.setdefault(self.folder(item, args), set())
            names.add(args["filename"] if args.get("filename") else
                      ("stem", safe_name(item.name)))

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_call(self, item):
        marker = item.get_closest_marker(MARKER)
        if marker is None or not hasattr(item, "obj"):
            return (yield)
        original = item.obj
        from vrender.renderer.runtime.tune import tune_process

        tune_process()

        @functools.wraps(original)
        def compared(*a, **kw):
            try:
                args = self.marker_args(marker)
            except ValueError as e:
                pytest.fail(str(e), pytrace=False)
            # the picture is taken here, so that pytest sees a test that returns None
            self.compare(item, args, original(*a, **kw))

        item.obj = compared
        try:
            return (yield)
        finally:
            item.obj = original

    def compare(self, item, args: dict, result) -> None:
        data, ext = _file_of(item, result)
        folder = self.folder(item, args)
        name = args.get("filename") or f"{safe_name(item.name)}{ext}"
        baseline = folder / name
        if self.generate:
            from vrender.renderer.export.output import write_atomic

            baseline.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(baseline, data)
            self.written.append(baseline)
            return
        from vrender.renderer.jobs.compare import Tolerance, check_file
        from vrender.renderer.export.output import write_atomic

        try:
            tol = Tolerance.of({k: args[k] for k in TOLERANCES if k in args})
        except ValueError as e:
            pytest.fail(f"{MARKER}: {e}", pytrace=False)
        kept = self.results_dir() / safe_name(item.nodeid)
        kept.mkdir(parents=True, exist_ok=True)
        actual = kept / f"actual{Path(name).suffix or ext}"
        write_atomic(actual, data)
        check = check_file("difference", actual, baseline, tol, diff_dir=kept)
        check.name = item.nodeid
        self.checks.append(check)
        if check.passed:
            return
        if check.comparison is None:
            pytest.fail(f"no baseline {baseline}: write it with pytest --vrender-generate "
                        f"(the picture is {actual})", pytrace=False)
        expected = kept / f"expected{baseline.suffix}"
        write_atomic(expected, baseline.read_bytes())
        pytest.fail(f"differs from its baseline {baseline}: {check.comparison.summary()}; "
                    f"expected, actual and difference in {kept}", pytrace=False)

    def pytest_sessionfinish(self, session, exitstatus):
        if self.report and not self.generate:
            from vrender.renderer.jobs.compare import html_report
            from vrender.renderer.export.output import write_atomic

            checks = sorted(self.checks, key=lambda c: c.badness, reverse=True)
            page = Path(self.report)
            page.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(page, html_report(checks, "pytest: vrender_compare", page).encode())
        if self.fail_unused:
            self.unused = self.unclaimed()
            if self.unused and session.exitstatus == pytest.ExitCode.OK:
                session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def unclaimed(self) -> list[Path]:
        """The files of the baseline folders that no test that ran claims."""
        out = []
        for folder, names in sorted(self.claimed.items()):
            if not folder.is_dir():
                continue
            stems = {n[1] for n in names if isinstance(n, tuple)}
            for p in sorted(folder.rglob("*")):
                rel = p.relative_to(folder).as_posix()
                if p.is_file() and rel not in names and not (
                        "/" not in rel and p.stem in stems):
                    out.append(p)
        return out

    def pytest_terminal_summary(self, terminalreporter):
        tr = terminalreporter
        if self.written:
            tr.write_sep("-", f"vrender: {len(self.written)} baselines written")
            for p in self.written:
                tr.write_line(f"  {_shown(p)}")
        if self.checks:
            bad = sum(not c.passed for c in self.checks)
            where = f"; pictures in {self.results}" if bad else ""
            report = f"; report {self.report}" if self.report else ""
            tr.write_sep("-", f"vrender: {len(self.checks)} pictures compared, {bad} differ"
                              f"{where}{report}")
        if self.unused:
            tr.write_sep("=", f"vrender: {len(self.unused)} baselines compared by no test "
                              "(--vrender-fail-unused)", red=True)
            for p in self.unused:
                tr.write_line(f"  {_shown(p)}")


def _file_of(item, result) -> tuple[bytes, str]:
    """The bytes and extension of what a marked test returned: a picture (encoded as PNG)
    or the file at a path."""
    if isinstance(result, (str, os.PathLike)):
        path = Path(result)
        try:
            return path.read_bytes(), path.suffix or ".png"
        except OSError as e:
            pytest.fail(f"{item.nodeid} returned {path}, which cannot be read ({e.strerror})",
                        pytrace=False)
    shape = getattr(result, "shape", None)
    if shape is not None and len(shape) == 3 and shape[2] in (3, 4):
        from vrender.renderer.jobs.compare import png_bytes

        import numpy as np

        picture = np.asarray(result)
        if picture.dtype != np.uint8:
            pytest.fail(f"{item.nodeid} returned a {picture.dtype} picture; {MARKER} compares "
                        "uint8 pictures (what vrender.render returns)", pytrace=False)
        return png_bytes(picture), ".png"
    pytest.fail(f"{item.nodeid} returned {type(result).__name__}: a test marked {MARKER} "
                "returns a picture (vrender.render) or the path of a file it wrote",
                pytrace=False)


def _shown(p: Path) -> str:
    try:
        return os.path.relpath(p)
    except ValueError:
        return str(p)
