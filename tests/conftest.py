"""Shared test helpers."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from progress import (  # noqa: F401  a line per test file as it finishes (tests/progress.py)
    pytest_collection_modifyitems,
    pytest_configure,
    pytest_report_teststatus,
    pytest_runtest_logreport,
    pytest_xdist_node_collection_finished,
)

TOOLS = Path(__file__).resolve().parent.parent / "tools"


def load_tool(stem: str):
    """Import a script of tools/ (not a package) as a module."""
    spec = importlib.util.spec_from_file_location(stem, TOOLS / f"{stem}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def assert_points_agree_with_lengths(doc: dict, tol: float = 1e-9) -> None:
    """A mechanism file's coordinates (its parsed YAML `doc`) are a pose of its linkage: every bar's
    two points lie its length apart, every triangle's sides are its lengths, to `tol` (file units)."""
    P = {k: np.array(v, float) for k, v in doc["points"].items()}
    for name, body in doc["bodies"].items():
        pts = body["points"]
        if body["type"] == "bar":
            assert np.hypot(*(P[pts[1]] - P[pts[0]])) == pytest.approx(body["length"], abs=tol), name
        elif body["type"] == "triangle":
            sides = [np.hypot(*(P[pts[(k + 1) % 3]] - P[pts[k]])) for k in range(3)]
            assert sides == pytest.approx(body["lengths"], abs=tol), name
