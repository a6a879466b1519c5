"""The `series` figure: any quantity of the runs against any other (`--y joints.B.angle --x
drivers.crank.value`), one panel per `--y`, one line per run, over each run's window (one crank
cycle, or the whole run without a crank).

A quantity is named by its dataset path, its parts joined by `/` or `.` (`joints/B/angle`,
`joints.B.angle`), optionally followed by a component: `x`, `y` of a point's or a joint
reaction's vector, `x`, `y`, `phi` of a body's coordinates, or a column number counted from 0
(`joints.C.angle.1`, the third body of joint C against its first). A dataset of several columns
named without one draws every column. Beside the datasets: `time`, `angle` (the crank angle, as
`--x angle` of the figures against time), `points.<p>.speed` and `points.<p>.acceleration_magnitude`
(|v| and |a|) and `loops.<loop>.transmission_angle` (μ of a declared four-bar loop, as its metrics
take it). Angles are drawn in degrees.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from horseleg_cli.analysis.loops import loop_transmission_angle
from horseleg_cli.errors import UsageError
from horseleg_cli.figures import style
from horseleg_cli.figures.data import FigureData, RunView
from horseleg_cli.figures.timeseries import Abscissa

_VECTOR = {"x": 0, "y": 1}
_BODY = {"x": 0, "y": 1, "phi": 2}
_DERIVED = ("speed", "acceleration_magnitude")


@dataclass
class Quantity:
    """A quantity of one run over its window: columns (n, c), their labels, the unit drawn."""

    values: np.ndarray
    labels: list[str]
    unit: str


def _names(path: str) -> list[str]:
    """The components' names of a dataset's last axis, where they have names."""
    if path.startswith("bodies/"):
        return list(_BODY)
    if path.startswith("points/") or path.endswith("/reaction"):
        return list(_VECTOR)
    return []


def _units(unit: str | None, n: int) -> list[str]:
    parts = [u.strip() for u in unit.split(",")] if unit else []
    return parts if len(parts) == n else [unit or ""] * n


def _shown(values: np.ndarray, unit: str) -> tuple[np.ndarray, str]:
    """Angles in degrees, the rest as stored."""
    if unit in ("rad", "rad/s", "rad/s^2"):
        return np.degrees(values), unit.replace("rad", "deg")
    return values, unit


def quantity(data: FigureData, run: RunView, query: str, option: str = "--y") -> Quantity:
    """The quantity `query` names, of `run` over its window (module docstring). UsageError, with
    the nearest names, for one the run does not have."""
    text = query.strip().strip("/.")
    dotted = text.replace("/", ".")
    w = run.window
    if dotted == "time":
        return Quantity(run.time[w][:, None], ["time t"], "s")
    if dotted == "angle":
        x = Abscissa(data, "angle")
        return Quantity(x.values(run)[:, None], [f"crank angle θ of {data.crank}"], "deg")
    parts = dotted.split(".")
    if len(parts) == 3 and parts[0] == "points" and parts[2] in _DERIVED:
        source = "velocity" if parts[2] == "speed" else "acceleration"
        path = f"points/{parts[1]}/{source}"
        if run.has(path):
            v = run.fetch(path)[w]
            unit = "m/s" if source == "velocity" else "m/s²"
            return Quantity(np.hypot(v[:, 0], v[:, 1])[:, None], [f"|{source[0]}| of {parts[1]}"], unit)
    if len(parts) == 3 and parts[0] == "loops" and parts[2] == "transmission_angle":
        return _transmission(data, run, parts[1], query, option)
    matches = [p for p in run.dataset_paths
               if dotted == p.replace("/", ".") or dotted.startswith(p.replace("/", ".") + ".")]
    if not matches:
        known = [p.replace("/", ".") for p in run.dataset_paths] + ["time", "angle"]
        close = difflib.get_close_matches(dotted, known, n=3, cutoff=0.6)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise UsageError(f"{option} {query}: run {run.name} has no such dataset{hint} (`horseleg info` lists them)")
    path = max(matches, key=len)  # a name with dots in it: the longest dataset it starts with
    rest = [c for c in dotted[len(path.replace("/", ".")):].split(".") if c]
    whole = np.asarray(run.fetch(path))
    shape = whole.shape[1:]  # the axes after the samples'
    arr = whole[w].reshape(len(whole[w]), -1)
    names = _names(path)
    columns = [_component(rest, shape, names, query, option)] if rest else list(range(arr.shape[1]))
    labels = [_column_label(path, c, shape, names) for c in columns]
    units = _units(run.unit(path), shape[-1] if shape else 1)
    unit_of = [units[c % len(units)] for c in columns]  # a unit per component of the last axis
    if len(set(unit_of)) > 1:
        raise UsageError(f"{option} {query}: its columns are in different units ({', '.join(unit_of)}); "
                         f"name one, e.g. {dotted}.{names[-1] if names else 0}")
    values, unit = _shown(arr[:, columns], unit_of[0] if unit_of else "")
    return Quantity(values, labels, unit)


def _component(rest: list[str], shape: tuple[int, ...], names: list[str], query: str, option: str) -> int:
    """The flat column of the component `rest` names, one part per axis after the first (a joint
    reaction of one body needs only its x or y)."""
    axes = list(shape) or [1]
    if len(rest) == 1 and len(axes) == 2 and axes[0] == 1:
        rest = ["0", *rest]
    if len(rest) != len(axes):
        raise UsageError(f"{option} {query}: give one component per axis of its shape (N, "
                         f"{', '.join(map(str, axes))})")
    flat = 0
    for k, (part, size) in enumerate(zip(rest, axes, strict=True)):
        last = k == len(axes) - 1
        if last and part in names:
            i = names.index(part)
        elif part.isdigit():
            i = int(part)
        else:
            allowed = ", ".join([*(names if last else []), f"0..{size - 1}"])
            raise UsageError(f"{option} {query}: unknown component '{part}' (allowed: {allowed})")
        if not 0 <= i < size:
            raise UsageError(f"{option} {query}: component {part} is out of range (0..{size - 1})")
        flat = flat * size + i
    return flat


def _column_label(path: str, column: int, shape: tuple[int, ...], names: list[str]) -> str:
    """The quantity's name, dotted, with its component where it has several."""
    path = path.replace("/", ".")
    if not shape or int(np.prod(shape)) == 1:
        return path
    index, parts = column, []
    for size in reversed(shape):
        parts.append(index % size)
        index //= size
    parts.reverse()
    shown = [str(p) for p in parts[:-1]] + [names[parts[-1]] if names else str(parts[-1])]
    return f"{path}.{'.'.join(shown)}"


def _transmission(data: FigureData, run: RunView, name: str, query: str, option: str) -> Quantity:
    loops = {lp.name: lp for lp in data.setup.loops}
    if name not in loops:
        listed = ", ".join(loops) or "none declared"
        raise UsageError(f"{option} {query}: no declared loop '{name}' (loops: {listed})")
    lp = loops[name]
    w = run.window
    positions = {j: run.position(p)[w] for j, p in zip(lp.joints, lp.points, strict=True)} if lp.revolute else {}
    found = loop_transmission_angle(lp.joints, lp.sides, positions, lp.input, lp.output, data.setup.crank) \
        if positions else None
    if found is None:
        raise UsageError(f"{option} {query}: loop {name} is no four-bar of pins, so it has no transmission angle")
    (a, b, q), mu = found
    return Quantity(np.degrees(mu)[:, None], [f"transmission angle of {name} at {b} ({a}-{b}-{q})"], "deg")


# ----------------------------------------------------------------------------------- the figure
def applies(data: FigureData) -> str:
    return "it needs the quantities to draw: --y PATH (and --x PATH, default time)"


def figure(data: FigureData, y: Sequence[str], x: str = "time"):
    """A panel per quantity of `y` against `x`, every selected run a line (a colour) in each."""
    if not y:
        raise UsageError("--kind series needs at least one --y PATH (e.g. --y joints.B.angle)")
    runs = data.drawable()
    colors = style.run_colors(len(runs))
    fig, axes = style.new_figure(6.8, 1.2 + 2.6 * len(y), len(y), 1, sharex=True)
    xlabel = x
    for run, c in zip(runs, colors, strict=True):
        xq = quantity(data, run, x, "--x")
        if xq.values.shape[1] != 1:
            raise UsageError(f"--x {x}: {xq.values.shape[1]} columns; name one "
                             f"(e.g. {x}.{xq.labels[0].rsplit('.', 1)[-1]})")
        xlabel = f"{xq.labels[0]} ({xq.unit})" if xq.unit else xq.labels[0]
        for ax, query in zip(axes[:, 0], y, strict=True):
            yq = quantity(data, run, query)
            styles = ("-", "--", ":", "-.")
            for k, label in enumerate(yq.labels):
                text = run.label if len(yq.labels) == 1 else f"{run.label}: {label.rsplit('.', 1)[-1]}"
                ax.plot(xq.values[:, 0], yq.values[:, k], color=c, lw=1.4, ls=styles[k % len(styles)], label=text)
            ax.set_ylabel(f"{yq.labels[0] if len(yq.labels) == 1 else query} ({yq.unit})" if yq.unit else query)
    for ax in axes[:, 0]:
        ax.margins(x=0.02)
        if len({ln.get_linestyle() for ln in ax.get_lines()}) > 1:  # several components: say which is which
            ax.legend(fontsize=7, loc="best")
    axes[-1][0].set_xlabel(xlabel)
    fig.suptitle(f"{data.name}: {', '.join(y)} against {x}\n{runs[0].window_text}", fontsize=10)
    style.legend_outside(fig, axes[0][0], ncol=2)
    return fig
