"""render batch --check GOLDEN --junit FILE: the JUnit XML report CI systems display, checked
against the Jenkins xunit plugin's schema (tests/schemas/junit-10.xsd) and read back by
junitparser, neither of which we wrote."""
from __future__ import annotations

import shutil
from pathlib import Path

import junitparser
import pytest
import xmlschema

from vrender.cli.main import main

SCHEMA = Path(__file__).parent / "schemas" / "junit-10.xsd"


@pytest.fixture(scope="module")
def batch_run(tmp_path_factory):
    """Four outputs: one equal to its golden, one that differs, one without a golden, and
    one whose scene cannot be read."""
    root = tmp_path_factory.mktemp("junit")
    (root / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    (root / "renders.toml").write_text('''
scenes = ["house"]
views = ["isometric", "cabinet"]
size = "64x48"
output = "out/{scene}/{view}.png"

[[jobs]]
scenes = ["jewel", "broken.obj"]
output = "out/{scene}/{view}.png"
''')
    # the broken scene fails its job alone
    assert main(["batch", str(root / "renders.toml"), "-j", "1", "-q"]) == 1
    golden = root / "golden"
    (golden / "house").mkdir(parents=True)
    shutil.copy(root / "out" / "house" / "isometric.png", golden / "house" / "isometric.png")
    # the cabinet's golden is the isometric picture: it differs
    shutil.copy(root / "out" / "house" / "isometric.png", golden / "house" / "cabinet.png")
    shutil.rmtree(root / "out")
    xml = root / "reports" / "junit.xml"
    xml.parent.mkdir()
    code = main(["batch", str(root / "renders.toml"), "-j", "1", "-q", "--check", "golden",
                 "--junit", str(xml)])
    return root, xml, code


def test_the_report_is_valid_against_the_jenkins_xunit_schema(batch_run):
    _, xml, code = batch_run
    assert code == 1
    schema = xmlschema.XMLSchema(str(SCHEMA))
    schema.validate(str(xml))  # raises with the offending element when it is not valid


def test_one_testcase_per_output_with_failures_errors_and_seconds(batch_run):
    root, xml, _ = batch_run
    suites = junitparser.JUnitXml.fromfile(str(xml))
    suite = suites if isinstance(suites, junitparser.TestSuite) else next(iter(suites))
    assert (suite.tests, suite.failures, suite.errors) == (4, 2, 1)
    cases = {c.name: c for c in suite}
    # named by the output's path, as the manifest's output template gives it
    assert set(cases) == {"out/house/isometric.png", "out/house/cabinet.png",
                          "out/jewel/default.png", "out/broken/default.png"}
    by_end = {n.split("out/")[-1]: c for n, c in cases.items()}
    assert by_end["house/isometric.png"].is_passed
    differs = by_end["house/cabinet.png"].result[0]
    assert isinstance(differs, junitparser.Failure)
    assert "pixels differ by more than 2" in differs.message and "rms" in differs.message
    diff = differs.message.split("diff image ")[-1]
    assert diff.endswith("house/cabinet.png.diff.png")
    assert (Path(diff) if Path(diff).is_absolute() else Path.cwd() / diff).is_file()
    missing = by_end["jewel/default.png"].result[0]
    assert isinstance(missing, junitparser.Failure)
    assert f"no golden jewel/default.png in {root / 'golden'}" in missing.message
    error = by_end["broken/default.png"].result[0]
    assert isinstance(error, junitparser.Error)
    assert "broken.obj" in error.message and "\n" not in error.message
    # seconds: a render of 64x48 takes a fraction of one, never minutes or milliseconds x 1000
    for case in cases.values():
        assert 0.0 <= case.time < 60.0
    assert any(case.time > 0.0 for case in cases.values())
    assert 0.0 < suite.time < 600.0


def test_the_report_is_written_without_check_too(tmp_path):
    (tmp_path / "m.toml").write_text('scenes = ["house"]\nsize = "32x24"\n'
                                     'output = "o/{scene}.png"\n')
    xml = tmp_path / "j.xml"
    assert main(["batch", str(tmp_path / "m.toml"), "-j", "1", "-q", "--junit", str(xml)]) == 0
    xmlschema.XMLSchema(str(SCHEMA)).validate(str(xml))
    suite = junitparser.JUnitXml.fromfile(str(xml))
    suite = suite if isinstance(suite, junitparser.TestSuite) else next(iter(suite))
    assert suite.tests == 1 and suite.failures == 0 and suite.errors == 0
