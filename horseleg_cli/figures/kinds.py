"""The figure kinds of `horseleg plot`: which apply to a file, and drawing one to a file."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from horseleg_cli.errors import UsageError
from horseleg_cli.figures import KINDS, loops, mechanism, metrics, paths, series, style, timeseries
from horseleg_cli.figures.data import FigureData, NotApplicable


def _always(data: FigureData) -> str:
    return ""


APPLIES: dict[str, Callable[[FigureData], str]] = {
    "mechanism": _always,
    "trajectory": paths.applies,
    "kinematics": timeseries.kinematics_applies,
    "torque": timeseries.torque_applies,
    "loops": loops.applies,
    "metrics": metrics.applies,
    "energy": timeseries.energy_applies,
    "coordinates": timeseries.coordinates_applies,
    "series": series.applies,
}
AGAINST_TIME = ("kinematics", "torque", "energy", "coordinates")  # the kinds `--x time|angle` applies to


def applies(kind: str, data: FigureData, y: Sequence[str] = ()) -> str:
    """"" when ``kind`` can be drawn from this file, else the reason it cannot."""
    if kind == "series" and y:
        return ""
    return APPLIES[kind](data)


def build(kind: str, data: FigureData, *, at: float | None = None, instants: int | None = None,
          x: str | None = None, y: Sequence[str] = ()):
    """(figure, note): the note says what was left out, if anything. NotApplicable (exit 8) when the
    kind does not apply to the file. `x`: time or angle for the figures against time, any quantity
    for `series` (default time); `y`: the quantities of `series`."""
    why = applies(kind, data, y)
    if why:
        raise NotApplicable(f"{data.path}: no {kind} figure: {why}")
    if x is not None and kind not in (*AGAINST_TIME, "series"):
        raise UsageError(f"--x applies to the figures against time ({', '.join(AGAINST_TIME)}) and to series, "
                         f"not to {kind}")
    if y and kind != "series":
        raise UsageError(f"--y belongs to --kind series, not to {kind}")
    if kind == "mechanism":
        return mechanism.figure(data, at=at, count=instants)
    if kind == "series":
        return series.figure(data, y, x or "time"), ""
    if kind == "coordinates":
        return timeseries.coordinates(data, x or "time")
    if kind in AGAINST_TIME:
        draw = {"kinematics": timeseries.kinematics, "torque": timeseries.torque, "energy": timeseries.energy}[kind]
        return draw(data, x or "time"), ""
    draw = {"trajectory": paths.figure, "loops": loops.figure, "metrics": metrics.figure}[kind]
    return draw(data), ""


def render(kind: str, data: FigureData, path: Path, *, force: bool, at: float | None = None,
           instants: int | None = None, x: str | None = None, y: Sequence[str] = ()) -> str:
    """Draw ``kind`` into ``path`` (format from the suffix); returns the note. NotApplicable when the
    kind does not apply, before anything is written."""
    fig, note = build(kind, data, at=at, instants=instants, x=x, y=y)
    style.save(fig, path, force)
    return note


__all__ = ["AGAINST_TIME", "KINDS", "NotApplicable", "applies", "build", "render"]
