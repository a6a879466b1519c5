"""A line per test file as it finishes, instead of rows of dots: which files have run, how many of
their tests passed, failed or were skipped, and how long they took (the sum of their tests' times,
on whichever worker ran them). Works serially and under pytest-xdist (the lines come from the
controlling process, in the order the files finish). Failures are still reported in full at the end,
and `--durations` lists the slowest tests."""

from __future__ import annotations

from collections import Counter, defaultdict

import pytest

_totals: Counter = Counter()  # tests per file, from the collection
_done: dict[str, Counter] = defaultdict(Counter)
_seconds: Counter = Counter()
_config = None


def _file(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def _count(ids) -> None:
    if not _totals:  # every xdist worker collects the same ids: count them once
        _totals.update(_file(i) for i in ids)


def pytest_configure(config) -> None:
    global _config
    _config = config


def pytest_collection_modifyitems(session, config, items) -> None:
    if not hasattr(config, "workerinput"):  # serial run: this process collects
        _count(item.nodeid for item in items)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids) -> None:
    _count(ids)


def pytest_report_teststatus(report, config):
    """No dot per test (the line per file says it); failures and errors keep their letter."""
    if report.when == "call" and report.passed:
        return "passed", "", "PASSED"
    if report.skipped and report.when in ("setup", "call"):
        return "skipped", "", "SKIPPED"
    if report.when in ("setup", "teardown") and report.passed:
        return "", "", ""
    return None


def pytest_runtest_logreport(report) -> None:
    f = _file(report.nodeid)
    _seconds[f] += report.duration
    if report.when == "call" or (report.when == "setup" and not report.passed):
        _done[f]["failed" if report.failed else "skipped" if report.skipped else "passed"] += 1
    elif report.when == "teardown" and report.failed:
        _done[f]["error"] += 1
    if report.when != "teardown":
        return
    counts = _done[f]
    finished = counts["passed"] + counts["failed"] + counts["skipped"]
    reporter = _config.pluginmanager.get_plugin("terminalreporter") if _config is not None else None
    if reporter is not None and _totals.get(f) and finished == _totals[f]:
        parts = [f"{counts[k]} {k}" for k in ("passed", "failed", "skipped", "error") if counts[k]]
        reporter.ensure_newline()
        reporter.write_line(f"{f}  {', '.join(parts)}  ({_seconds[f]:.1f} s)")
