"""The pytest plugin (api/pytest_plugin.py), run by pytest itself in temporary projects of
its own (``pytester``): the marker, baselines, the one-line failure, the pictures kept, the
report, stale baselines, conflicting flags, and the plugin left out."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vrender.cli.main import main

pytest_plugins = ["pytester"]

HOUSE = '''
import pytest
import vrender


@pytest.mark.vrender_compare{args}
def test_house():
    return vrender.render("house", view="{view}", size="80x60")
'''

NO_RETURN_WARNING = ("-W", "error::pytest.PytestReturnNotNoneWarning")


def house(pytester, view="isometric", args=""):
    return pytester.makepyfile(test_pics=HOUSE.format(view=view, args=args))


def test_generate_writes_the_baselines_and_a_run_compares_with_them(pytester):
    house(pytester)
    result = pytester.runpytest("--vrender-generate", *NO_RETURN_WARNING)
    result.assert_outcomes(passed=1)
    baseline = pytester.path / "baseline" / "test_house.png"
    assert baseline.is_file()
    assert np.asarray(Image.open(baseline)).shape == (60, 80, 4)
    # the picture the test returns is taken without pytest's warning about a return value
    result = pytester.runpytest(*NO_RETURN_WARNING)
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["*vrender: 1 pictures compared, 0 differ*"])


def test_a_difference_fails_in_one_line_and_keeps_the_three_pictures(pytester):
    house(pytester)
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    house(pytester, view="cabinet")
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    lines = [ln for ln in result.stdout.lines if "differs from its baseline" in ln]
    assert lines, result.stdout.str()
    line = lines[0]
    assert "pixels differ by more than 2" in line and "rms" in line
    kept = Path(re.search(r"difference in (\S+)$", line).group(1))
    # by default in pytest's temporary folder of the run (pytester's runs share one)
    assert kept.parent.name == "vrender-results" and "basetemp" in kept.parts
    for name in ("expected.png", "actual.png", "difference.diff.png"):
        assert (kept / name).is_file(), name
    # the expected picture is the baseline, the actual one the test's picture
    assert (kept / "expected.png").read_bytes() == \
        (pytester.path / "baseline" / "test_house.png").read_bytes()


def test_results_go_where_vrender_results_says(pytester):
    house(pytester)
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    house(pytester, view="cabinet")
    out = pytester.path / "kept"
    pytester.runpytest("--vrender-results", str(out)).assert_outcomes(failed=1)
    assert sorted(p.name for p in (out / "test_pics.py_test_house").iterdir()) == [
        "actual.png", "difference.diff.png", "expected.png"]


def test_a_missing_baseline_fails_and_says_how_to_write_it(pytester):
    house(pytester)
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*no baseline *baseline/test_house.png: write it with pytest "
                                 "--vrender-generate*"])


def test_the_comparison_is_render_diff_s_with_the_marker_s_tolerances(pytester, tmp_path):
    """A baseline nudged by a few levels everywhere: the marker's max_rms decides as
    render diff's --max-rms does, on the same two files."""
    house(pytester)
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    baseline = pytester.path / "baseline" / "test_house.png"
    picture = np.asarray(Image.open(baseline)).copy()
    actual = tmp_path / "actual.png"
    Image.fromarray(picture).save(actual)
    nudged = picture.copy()
    nudged[..., 0] = np.where(nudged[..., 0] > 1, nudged[..., 0] - 2, nudged[..., 0] + 2)
    Image.fromarray(nudged).save(baseline)
    for max_rms, verdict in ((1.0, "failed"), (2.5, "passed")):
        house(pytester, args=f"(max_rms={max_rms})")
        pytester.runpytest().assert_outcomes(**{verdict: 1})
        code = main(["diff", str(baseline), str(actual), "--max-rms", str(max_rms), "-q"])
        assert code == (0 if verdict == "passed" else 1)


def test_baseline_dir_and_filename(pytester):
    house(pytester, args="(baseline_dir='pictures/house', filename='iso.png')")
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    assert (pytester.path / "pictures" / "house" / "iso.png").is_file()
    pytester.runpytest().assert_outcomes(passed=1)


def test_a_file_the_test_wrote_is_compared_under_its_own_extension(pytester):
    pytester.makepyfile(test_svg='''
import pytest
import vrender


@pytest.mark.vrender_compare
def test_drawing(tmp_path):
    path = tmp_path / "house.svg"
    vrender.export("house", path, size="80x60", view="cabinet")
    return path
''')
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    assert (pytester.path / "baseline" / "test_drawing.svg").is_file()
    pytester.runpytest().assert_outcomes(passed=1)


def test_a_bad_tolerance_or_argument_fails_the_test_and_says_why(pytester):
    house(pytester, args="(max_rms=-1)")
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*vrender_compare: max_rms = -1 is not a number of levels, "
                                 "at least 0*"])
    house(pytester, args="(tolerance=3)")
    result = pytester.runpytest()
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*vrender_compare takes baseline_dir, filename, channel_tol, "
                                 "max_bad_fraction, max_rms as keywords, not tolerance*"])


def test_the_report_embeds_the_failures_and_links_the_rest(pytester):
    pytester.makepyfile(test_two='''
import pytest
import vrender


@pytest.mark.vrender_compare
def test_same():
    return vrender.render("house", size="80x60")


@pytest.mark.vrender_compare
def test_changed():
    return vrender.render("house", size="80x60", view="{view}")
'''.replace("{view}", "isometric"))
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=2)
    pytester.makepyfile(test_two=(pytester.path / "test_two.py").read_text()
                        .replace('view="isometric"', 'view="cabinet"'))
    report = pytester.path / "out" / "report.html"
    pytester.runpytest("--vrender-report", str(report)).assert_outcomes(passed=1, failed=1)
    page = report.read_text()
    rows = page.split("<tr class=")[1:]
    assert rows[0].startswith('"fail"') and "test_changed" in rows[0]
    assert rows[0].count('src="data:image/png;base64,') == 3  # expected, actual, diff
    assert rows[1].startswith('"pass"') and "test_same" in rows[1]
    assert rows[1].count('src="data:image/png;base64,') == 1  # a thumbnail
    assert 'href="../baseline/test_same.png"' in rows[1]


def test_fail_unused_fails_the_run_on_a_stale_baseline(pytester):
    house(pytester)
    pytester.makepyfile(test_skipped='''
import pytest


@pytest.mark.skip(reason="not today")
@pytest.mark.vrender_compare
def test_skipped():
    pass
''')
    pytester.runpytest("--vrender-generate", "test_pics.py").assert_outcomes(passed=1)
    folder = pytester.path / "baseline"
    (folder / "test_skipped.png").write_bytes((folder / "test_house.png").read_bytes())
    pytester.runpytest("--vrender-fail-unused").assert_outcomes(passed=1, skipped=1)
    assert pytester.runpytest("--vrender-fail-unused").ret == 0
    (folder / "test_gone.png").write_bytes((folder / "test_house.png").read_bytes())
    result = pytester.runpytest("--vrender-fail-unused")
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    result.stdout.fnmatch_lines(["*vrender: 1 baselines compared by no test*",
                                 "*baseline/test_gone.png"])
    assert pytester.runpytest().ret == 0


def test_generate_with_fail_unused_is_a_usage_error(pytester):
    house(pytester)
    result = pytester.runpytest("--vrender-generate", "--vrender-fail-unused")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    result.stderr.fnmatch_lines(["*--vrender-generate * cannot be combined with "
                                 "--vrender-fail-unused*"])


def test_without_the_plugin_a_marked_test_just_runs(pytester):
    house(pytester)
    result = pytester.runpytest("-p", "no:vrender")
    result.assert_outcomes(passed=1)
    assert not (pytester.path / "baseline").exists()


def test_a_run_without_marked_tests_imports_nothing_of_the_renderer(pytester):
    pytester.makepyfile(test_plain='''
import sys


def test_plain():
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("numpy", "PIL", "numba"))
    assert loaded == [], loaded
    assert "vrender.pytest_plugin" in sys.modules
''')
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)


def test_the_readme_s_example_runs(pytester):
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = readme.split("The pytest plugin (installed with the package)")[1]
    example = block.split("```python\n")[1].split("```")[0]
    assert len(example.strip().splitlines()) == 3
    pytester.makepyfile(test_readme_example="import pytest\nimport vrender\n\n\n" + example)
    pytester.runpytest("--vrender-generate").assert_outcomes(passed=1)
    pytester.runpytest(*NO_RETURN_WARNING).assert_outcomes(passed=1)
