"""Files made from a results file: tidy CSV tables, and the one way every such output (a CSV
directory, a figure, a GIF) reaches its final name.

CSV layout (one directory per export; every header cell is ``name [unit]``, the unit left out for
pure numbers; values in SI, written ``%.17g`` so that reading them back gives the same doubles)::

    DIR/metrics.csv                  one row per run: run, status, parameters..., metrics...
    DIR/<run>/points/<point>.csv     time [s], x [m], y [m], vx [m/s], vy [m/s], ax [m/s^2], ay [m/s^2]
    DIR/<run>/drivers.csv            time [s], <d>.value [rad|m], <d>.target [rad|m],
                                     <d>.effort [N m|N], <d>.power [W], ... (effort/power: inverse and
                                     dynamic runs only)
    DIR/<run>/energy.csv             time [s], kinetic [J], potential [J]
    DIR/<run>/bodies.csv             time [s], <b>.x [m], <b>.y [m], <b>.phi [rad], ...
    DIR/<run>/joints.csv             time [s], <j>.angle.<body> [rad] (a pin: each further body's angle
                                     relative to its first), <j>.travel [m] (a slider), ...
    DIR/<run>/stance.csv             touchdown [s], liftoff [s]: the stance intervals of the metrics
                                     (lift-off < touchdown when the interval wraps the window edge)

Nothing here computes physics or metrics: the arrays come from `io.results.ResultsFile` and the
metrics from `analysis.metrics`, handed in by the caller.

Every output reaches its name through `io.outputs` (a temporary name, then a rename; a directory is
never emptied of what horseleg did not write). Names read from the results file (runs, points)
become file names through `io.outputs.safe_name`, so none can lead a file out of its directory.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from horseleg_cli.io.outputs import MANIFEST, safe_name

__all__ = [
    "METRIC_UNITS",
    "csv_header",
    "export_run",
    "run_directories",
    "metric_unit",
    "read_csv",
    "write_metrics_csv",
    "write_table",
]

FLOAT_FORMAT = "%.17g"  # shortest width that round-trips every float64

METRIC_UNITS: dict[str, str | None] = {
    "duty_factor": None,
    "step_height": "m",
    "stride_length": "m",
    "depth_below_pivot": "m",
    "foot_speed_min": "m/s",
    "foot_speed_max": "m/s",
    "foot_acceleration_max": "m/s^2",
    "ground_tolerance": "m",
    "stance_threshold": "m",
    "stroke": "m",
    "time_ratio": None,
    "path_length": "m",
    "straightness": "m",
    "straight_length": "m",
    "straight_fraction": None,
    "transmission_angle_min": "rad",
    "transmission_angle_max": "rad",
    "period": "s",
    "constraint_violation_max": "m",
    "power_mean": "W",
    "power_mean_positive": "W",
    "power_mean_negative": "W",
}
"""Units of the metrics `analysis.metrics.run_metrics` returns (time instants ``t_*`` are in s; a
driver's ``effort_*`` is in the driver's effort unit)."""


def metric_unit(key: str, effort_units: Mapping[str, str] | None = None) -> str | None:
    """The unit of a flat metric key (``duty_factor``, ``crank.effort_peak``, ``t_speed_min``...)."""
    base = key.rsplit(".", 1)[-1]
    if base.startswith("t_"):
        return "s"
    if base.startswith("effort_"):
        return (effort_units or {}).get(key.rsplit(".", 1)[0])
    return METRIC_UNITS.get(base)


# ------------------------------------------------------------------------------------------ CSV
def csv_header(name: str, unit: str | None) -> str:
    """``name [unit]``, or ``name`` alone for a pure number."""
    return f"{name} [{unit}]" if unit else name


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool | np.bool_):
        return str(bool(value)).lower()
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        v = float(value)
        return FLOAT_FORMAT % v if math.isfinite(v) else ("" if math.isnan(v) else str(v))
    return str(value)


def write_table(path: Path, headers: Sequence[str], columns: Sequence[np.ndarray]) -> None:
    """One CSV file of equal-length numeric columns under a header row."""
    data = np.column_stack([np.asarray(c, dtype=float) for c in columns]) if columns else np.zeros((0, 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        csv.writer(fh, lineterminator="\n").writerow(headers)
        if data.size:
            np.savetxt(fh, data, fmt=FLOAT_FORMAT, delimiter=",")


def read_csv(path: str | os.PathLike) -> tuple[list[str], np.ndarray]:
    """(header cells, float array (rows, columns)) of a numeric table written by `write_table`."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return [], np.zeros((0, 0))
    body = [[float(c) if c else math.nan for c in r] for r in rows[1:]]
    return rows[0], np.array(body, dtype=float).reshape(len(body), len(rows[0]))


def _units(unit: str | None, n: int) -> list[str | None]:
    """The per-component units of a dataset's ``unit`` attribute ("m, m, rad" or one unit for all)."""
    parts = [u.strip() for u in unit.split(",")] if unit else []
    return parts if len(parts) == n else [unit] * n


def export_run(directory: Path, fetch, has, unit, point_names: Sequence[str], body_names: Sequence[str],
               driver_names: Sequence[str], stance: Sequence[Sequence[float]] | None,
               joints: Mapping[str, Sequence[str]] | None = None) -> list[Path]:
    """Write one run's CSV files into ``directory`` (created). ``fetch(relpath)``, ``has(relpath)``
    and ``unit(relpath)`` read the run's datasets; ``joints`` maps each joint to its further bodies
    (the columns of its angles). Returns the files written."""
    written: list[Path] = []
    time = fetch("time")
    t_head = csv_header("time", unit("time") or "s")
    taken: set[str] = set()
    for p in point_names:
        cols, heads = [time], [t_head]
        for rel, (cx, cy) in (("position", ("x", "y")), ("velocity", ("vx", "vy")), ("acceleration", ("ax", "ay"))):
            path = f"points/{p}/{rel}"
            if has(path):
                arr = fetch(path)
                ux, uy = _units(unit(path), 2)
                cols += [arr[:, 0], arr[:, 1]]
                heads += [csv_header(cx, ux), csv_header(cy, uy)]
        out = directory / "points" / f"{safe_name(p, taken)}.csv"
        write_table(out, heads, cols)
        written.append(out)
    cols, heads = [time], [t_head]
    for d in driver_names:
        for key in ("value", "target", "effort", "power"):
            path = f"drivers/{d}/{key}"
            if has(path):
                cols.append(fetch(path))
                heads.append(csv_header(f"{d}.{key}", unit(path)))
    if len(cols) > 1:
        write_table(directory / "drivers.csv", heads, cols)
        written.append(directory / "drivers.csv")
    if has("energy/kinetic"):
        cols, heads = [time], [t_head]
        for key in ("kinetic", "potential"):
            path = f"energy/{key}"
            if has(path):
                cols.append(fetch(path))
                heads.append(csv_header(key, unit(path)))
        write_table(directory / "energy.csv", heads, cols)
        written.append(directory / "energy.csv")
    cols, heads = [time], [t_head]
    for b in body_names:
        path = f"bodies/{b}/q"
        if has(path):
            q = fetch(path)
            for k, (comp, u) in enumerate(zip(("x", "y", "phi"), _units(unit(path), 3), strict=True)):
                cols.append(q[:, k])
                heads.append(csv_header(f"{b}.{comp}", u))
    if len(cols) > 1:
        write_table(directory / "bodies.csv", heads, cols)
        written.append(directory / "bodies.csv")
    cols, heads = [time], [t_head]
    for j, further in (joints or {}).items():
        if has(f"joints/{j}/angle"):
            angle = fetch(f"joints/{j}/angle")
            names = list(further) if len(further) == angle.shape[1] else [str(k) for k in range(angle.shape[1])]
            cols += [angle[:, k] for k in range(angle.shape[1])]
            heads += [csv_header(f"{j}.angle.{b}", unit(f"joints/{j}/angle")) for b in names]
        if has(f"joints/{j}/travel"):
            cols.append(fetch(f"joints/{j}/travel")[:, 0])
            heads.append(csv_header(f"{j}.travel", unit(f"joints/{j}/travel")))
    if len(cols) > 1:
        write_table(directory / "joints.csv", heads, cols)
        written.append(directory / "joints.csv")
    if stance is not None:
        arr = np.asarray(stance, dtype=float).reshape(-1, 2)
        write_table(directory / "stance.csv", [csv_header("touchdown", "s"), csv_header("liftoff", "s")],
                    [arr[:, 0], arr[:, 1]])
        written.append(directory / "stance.csv")
    return written


def run_directories(root: Path, run_names: Sequence[str]) -> dict[str, Path]:
    """The directory of each run's CSV files under `root`: its name made safe (`safe_name`) and
    distinct from the others and from the files beside them."""
    taken = {"metrics.csv", MANIFEST}
    return {name: root / safe_name(name, taken) for name in run_names}


def write_metrics_csv(path: Path, rows: Sequence[Mapping[str, Any]], units: Mapping[str, str | None]) -> None:
    """``metrics.csv``: one row per run; the columns are the union of the rows' keys, in first-seen
    order (``run``, ``status`` and the parameters first, as the caller orders them)."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow([csv_header(k, units.get(k)) for k in keys])
        for r in rows:
            w.writerow([_cell(r.get(k)) for k in keys])
