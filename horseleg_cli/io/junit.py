"""JUnit XML reports, the test-result format GitHub Actions (through a report action), GitLab
(`artifacts:reports:junit`) and Jenkins display.

Structure, kept to the common JUnit schema: ``<testsuites>`` (name, tests, failures, errors,
skipped, time) holding one ``<testsuite>`` per suite (name, tests, failures, errors, skipped, time,
timestamp, hostname, id) holding one ``<testcase>`` per case (name, classname, time), with a
``<failure>`` (message, type, and the details as text) for a case that failed, an ``<error>`` for
one that could not be run, or a ``<skipped>`` (message) for one that was not run. Times are
seconds. The file is written to a temporary name beside the target and renamed.
"""

from __future__ import annotations

import datetime as _dt
import os
import socket
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from horseleg_cli.errors import OutputPathError, visible
from horseleg_cli.io.outputs import published


@dataclass
class JUnitCase:
    name: str
    classname: str
    time: float = 0.0
    failure: tuple[str, str] | None = None  # (message, details)
    error: tuple[str, str] | None = None
    skipped: str | None = None  # why it was not run

    @property
    def kind(self) -> str | None:
        """What the case reports: an error before a skip before a failure (one element each)."""
        return next((k for k in ("error", "skipped", "failure") if getattr(self, k) is not None), None)


@dataclass
class JUnitSuite:
    name: str
    cases: list[JUnitCase] = field(default_factory=list)
    timestamp: str = ""  # ISO 8601; default: now

    @property
    def failures(self) -> int:
        return sum(c.kind == "failure" for c in self.cases)

    @property
    def errors(self) -> int:
        return sum(c.kind == "error" for c in self.cases)

    @property
    def skipped(self) -> int:
        return sum(c.kind == "skipped" for c in self.cases)

    @property
    def time(self) -> float:
        return float(sum(c.time for c in self.cases))


def _text(value: str, lines: bool = False) -> str:
    """A name or message as XML can hold it: `errors.visible`, so a control character from a file
    (a target named with \\x01) shows as its escape instead of making the report invalid XML; with
    `lines`, line breaks are kept (a failure's details)."""
    return "\n".join(visible(part) for part in str(value).split("\n")) if lines else visible(str(value))


def _seconds(t: float) -> str:
    return f"{max(float(t), 0.0):.3f}"


def junit_tree(suites: Sequence[JUnitSuite], name: str) -> ET.Element:
    """The report as an element tree (for writing, or for tests to inspect)."""
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%S")
    host = socket.gethostname() or "localhost"
    root = ET.Element("testsuites", {
        "name": _text(name),
        "tests": str(sum(len(s.cases) for s in suites)),
        "failures": str(sum(s.failures for s in suites)),
        "errors": str(sum(s.errors for s in suites)),
        "skipped": str(sum(s.skipped for s in suites)),
        "time": _seconds(sum(s.time for s in suites)),
    })
    for k, s in enumerate(suites):
        el = ET.SubElement(root, "testsuite", {
            "name": _text(s.name), "tests": str(len(s.cases)), "failures": str(s.failures), "errors": str(s.errors),
            "skipped": str(s.skipped), "time": _seconds(s.time), "timestamp": s.timestamp or now, "hostname": host,
            "id": str(k),
        })
        for c in s.cases:
            case = ET.SubElement(el, "testcase", {"name": _text(c.name), "classname": _text(c.classname),
                                                  "time": _seconds(c.time)})
            if c.kind == "skipped":
                ET.SubElement(case, "skipped", {"message": _text(c.skipped)})
            elif c.kind is not None:
                message, details = getattr(c, c.kind)
                sub = ET.SubElement(case, c.kind, {"message": _text(message), "type": c.kind})
                sub.text = _text(details, lines=True)
    return root


def write_junit(path: str | os.PathLike, suites: Sequence[JUnitSuite], name: str, *, force: bool = False,
                inputs: Sequence[str | os.PathLike] = ()) -> Path:
    """Write the report (`io.outputs.published`: complete or not at all, never over an input, and
    over an existing file, one that appeared while the checks ran included, only with `force`)."""
    tree = ET.ElementTree(junit_tree(suites, name))
    ET.indent(tree)
    try:
        with published(path, force, inputs=inputs) as tmp:
            tree.write(tmp, encoding="utf-8", xml_declaration=True)
    except OSError as exc:
        raise OutputPathError(f"{path}: cannot write the JUnit report: {exc.strerror or exc}") from None
    return Path(path)
