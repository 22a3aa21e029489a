"""JUnit XML reports, as Jenkins, GitLab and GitHub's test reporters read them.

One ``testsuite`` of ``testcase`` elements (the schema is the Jenkins xunit plugin's
``junit-10.xsd``, which ``tests/test_junit.py`` validates against). A case holds at most one
``failure`` (a test that ran and found a difference) or ``error`` (a test that could not
run), or is ``skipped``; times are in seconds. The document carries no timestamp or host
name, so the same results give the same bytes.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

# characters XML 1.0 cannot hold at all, not even escaped
_NOT_XML = dict.fromkeys(c for c in range(32) if c not in (9, 10, 13))


@dataclass
class Case:
    """One testcase: its name and class name, the seconds it took, and its outcome:
    ``failure`` or ``error`` (a one-line message and, optionally, a longer text) or
    ``skipped`` (a reason), or none of them for a pass."""

    name: str
    classname: str
    seconds: float = 0.0
    failure: tuple[str, str] | None = None
    error: tuple[str, str] | None = None
    skipped: str | None = None


def _clean(text: str) -> str:
    return str(text).translate(_NOT_XML)


def _seconds(value: float) -> str:
    return f"{max(0.0, value):.3f}"


def junit_xml(suite: str, cases: list[Case], seconds: float) -> bytes:
    """The report of ``cases`` as one testsuite named ``suite`` (UTF-8 bytes)."""
    root = ET.Element("testsuite", {
        "name": _clean(suite), "tests": str(len(cases)),
        "failures": str(sum(c.failure is not None for c in cases)),
        "errors": str(sum(c.error is not None for c in cases)),
        "skipped": str(sum(c.skipped is not None for c in cases)),
        "time": _seconds(seconds)})
    for c in cases:
        case = ET.SubElement(root, "testcase", {"name": _clean(c.name),
                                                "classname": _clean(c.classname),
                                                "time": _seconds(c.seconds)})
        for kind, outcome in (("failure", c.failure), ("error", c.error)):
            if outcome is not None:
                message, text = outcome
                node = ET.SubElement(case, kind, {"type": kind, "message": _clean(message)})
                node.text = _clean(text) if text else None
        if c.skipped is not None:
            ET.SubElement(case, "skipped", {"message": _clean(c.skipped)})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"
