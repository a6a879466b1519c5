"""Shared test helpers."""

from __future__ import annotations

import importlib.util
from pathlib import Path

TOOLS = Path(__file__).resolve().parent.parent / "tools"


def load_tool(stem: str):
    """Import a script of tools/ (not a package) as a module."""
    spec = importlib.util.spec_from_file_location(stem, TOOLS / f"{stem}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
