"""Figures, an animation, an interactive page and CSV tables drawn from a results file: `plot`,
`animate`, `view`, `export` and `figure_data`. They never rerun the physics: positions, speeds and
efforts are the file's datasets, the linkage's shape its stored mechanism, the metrics and stance
those of `summary` under the same ground rule. Each writes only the files asked for, and returns
what its command's `--json` prints.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from os import PathLike
from pathlib import Path
from typing import Any

from horseleg_cli.errors import UsageError
from horseleg_cli.figures import FORMATS, KINDS

Note = Callable[[str], None]


@contextmanager
def figure_data(results: str | PathLike, runs: Sequence[str] | None = None,
                ground_tolerance: str | float | None = None, ground_line: float | None = None,
                stance_direction: str | None = None, *, names: Mapping[str, str] | None = None):
    """The results file as figures read it (figures.data.FigureData: runs, labels, geometry,
    metrics under the file's ground rule), open for the `with` block. `runs` selects runs by name,
    label or position."""
    from horseleg_cli.api.results import ResultsFile
    from horseleg_cli.figures.data import FigureData

    with ResultsFile(results) as f:
        choice = f.ground_rule(ground_tolerance, ground_line, stance_direction, names=names)
        yield FigureData(f.io, choice.rule, runs)


def plot_targets(results: Path, kind: str, output: Path | None, fmt: str | None) -> dict[str, Path]:
    """Which file each kind goes to. `all` (and a directory `output`) write DIR/<kind>.<fmt>; one kind
    without `output` writes <results stem>_<kind>.<fmt> in the working directory."""
    kinds = list(KINDS) if kind == "all" else [kind]
    suffix = output.suffix.lstrip(".").lower() if output is not None else ""
    is_file = output is not None and suffix != "" and not output.is_dir() and not str(output).endswith("/")
    if is_file and suffix not in FORMATS:
        raise UsageError(f"-o {output}: unknown figure format '.{suffix}' (use .png, .svg or .pdf)")
    if is_file and fmt is not None and fmt != suffix:
        raise UsageError(f"-o {output} and --format {fmt} disagree; give one of them")
    fmt = suffix if is_file else (fmt or "png")
    if is_file:
        if kind == "all":
            raise UsageError(f"--kind all writes one file per kind: give -o a directory, not {output}")
        return {kind: output}
    if output is None:
        if kind == "all":
            return {k: Path(f"{results.stem}_figures") / f"{k}.{fmt}" for k in kinds}
        return {kind: Path(f"{results.stem}_{kind}.{fmt}")}
    return {k: output / f"{k}.{fmt}" for k in kinds}


def plot(results: str | PathLike, kind: str = "all", output: str | PathLike | None = None, *,
         runs: Sequence[str] | None = None, at: float | None = None, instants: int | None = None,
         format: str | None = None, ground_tolerance: str | float | None = None,  # noqa: A002 (--format)
         ground_line: float | None = None, stance_direction: str | None = None, force: bool = False,
         on_file: Callable[[dict], None] | None = None, on_note: Note | None = None,
         names: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Draw figures of a results file: `kind` one of figures.KINDS (mechanism, trajectory,
    kinematics, torque, loops, metrics) or "all" (every kind that applies; the others are listed
    under "skipped" with the reason). `output`: a file (.png, .svg, .pdf) or a directory (default
    <stem>_<kind>.png, or <stem>_figures/ for all). Returns `{"files": [{"kind", "path",
    "bytes"}], "skipped": [{"kind", "reason"}]}`; `on_file` sees each file as it is written and
    `on_note` what a figure left out."""
    from horseleg_cli.figures import kinds as K
    from horseleg_cli.io.outputs import check_output

    if kind != "all" and kind not in KINDS:
        raise UsageError(f"unknown --kind '{kind}' (allowed: {', '.join(KINDS)}, all)")
    if format is not None and format not in FORMATS:
        raise UsageError(f"unknown --format '{format}' (allowed: {', '.join(FORMATS)})")
    if at is not None and not math.isfinite(at):
        raise UsageError(f"--at must be a finite time in s (got {at})")
    targets = plot_targets(Path(results), kind, Path(output) if output is not None else None, format)
    written, skipped = [], {}
    with figure_data(results, runs, ground_tolerance, ground_line, stance_direction, names=names) as data:
        if kind == "all":
            for k in list(targets):
                why = K.applies(k, data)
                if why:
                    skipped[k] = why
                    del targets[k]
        for folder in {p.parent for p in targets.values()}:
            if not folder.is_dir():  # a directory output is made if its parent exists
                check_output(folder, True, directory=True)
                folder.mkdir()
        for path in targets.values():
            check_output(path, force, inputs=[results])
        for k, path in targets.items():
            note = K.render(k, data, path, force=force, at=at, instants=instants)
            entry = {"kind": k, "path": str(path), "bytes": path.stat().st_size}
            written.append(entry)
            if note and on_note is not None:
                on_note(note)
            if on_file is not None:
                on_file(entry)
    return {"files": written, "skipped": [{"kind": k, "reason": w} for k, w in skipped.items()]}


def animate(results: str | PathLike, output: str | PathLike | None = None, *, run: str | None = None,
            fps: float = 20.0, frames: int = 60, ground_tolerance: str | float | None = None,
            ground_line: float | None = None, stance_direction: str | None = None, force: bool = False,
            on_note: Note | None = None, names: Mapping[str, str] | None = None) -> dict[str, Any]:
    """One crank cycle of a run (default the first) as an animated GIF (default <stem>.gif).
    Returns `{"file", "run", "frames", "fps", "bytes"}`."""
    from horseleg_cli.figures.animation import animate as write_animation
    from horseleg_cli.io.outputs import check_output

    out_path = Path(output) if output is not None else Path(f"{Path(results).stem}.gif")
    if out_path.suffix.lower() != ".gif":
        raise UsageError(f"-o {out_path}: animate writes a GIF; give a name ending in .gif")
    if not (math.isfinite(fps) and 0 < fps <= 100):
        raise UsageError(f"--fps must be in (0, 100] (got {fps})")
    check_output(out_path, force, inputs=[results])
    with figure_data(results, [run] if run else None, ground_tolerance, ground_line, stance_direction,
                     names=names) as data:
        chosen = data.drawable()[0]
        if run is None and len(data.all_runs) > 1 and on_note is not None:
            on_note(f"animating {chosen.name}, the first of {len(data.all_runs)} runs (choose with --run)")
        path, count = write_animation(data, chosen, out_path, fps=fps, count=frames, force=force)
    return {"file": str(path), "run": chosen.name, "frames": count, "fps": fps, "bytes": path.stat().st_size}


def view(results: str | PathLike, output: str | PathLike | None = None, *, runs: Sequence[str] | None = None,
         frames: int = 360, ground_tolerance: str | float | None = None, ground_line: float | None = None,
         stance_direction: str | None = None, force: bool = False,
         names: Mapping[str, str] | None = None) -> dict[str, Any]:
    """One self-contained interactive HTML page of a results file (default <stem>.html): the linkage
    and its end-effector path over one crank cycle, a time slider with play/pause, a slider over the
    runs (default every run; `runs` selects by name, label or position), each point's name and
    coordinates on hover; it works offline and requests nothing. `frames`: instants per cycle (2 to
    2000; a run with fewer samples in its cycle keeps them all). Returns `{"file", "runs": [{"name",
    "label", "frames"}], "bytes"}`."""
    from horseleg_cli.figures import view as page
    from horseleg_cli.io.outputs import check_output

    out_path = Path(output) if output is not None else Path(f"{Path(results).stem}.html")
    if out_path.suffix.lower() not in (".html", ".htm"):
        raise UsageError(f"-o {out_path}: view writes an HTML page; give a name ending in .html")
    if isinstance(frames, bool) or not isinstance(frames, int) or not 2 <= frames <= page.MAX_FRAMES:
        raise UsageError(f"--frames must be a whole number from 2 to {page.MAX_FRAMES} (got {frames})")
    check_output(out_path, force, inputs=[results])
    with figure_data(results, runs, ground_tolerance, ground_line, stance_direction, names=names) as data:
        doc = page.page_data(data, frames)
        page.publish(page.page(doc), out_path, force=force, inputs=[results])
    return {"file": str(out_path), "runs": [{"name": r["name"], "label": r["label"], "frames": len(r["time"])}
                                            for r in doc["runs"]], "bytes": out_path.stat().st_size}


def export(results: str | PathLike, directory: str | PathLike, *, runs: Sequence[str] | None = None,
           ground_tolerance: str | float | None = None, ground_line: float | None = None,
           stance_direction: str | None = None, force: bool = False,
           names: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Tidy CSV into `directory`: per run every point, the drivers, energies, bodies and stance,
    and metrics.csv (a row per run) for the file (io.export). Returns `{"directory", "runs",
    "files"}`."""
    from horseleg_cli.analysis.metrics import flat_metrics
    from horseleg_cli.io.export import export_run, metric_unit, run_directories, write_metrics_csv
    from horseleg_cli.io.outputs import check_output, published_directory

    csv_dir = Path(directory)
    check_output(csv_dir, force, directory=True, inputs=[results])
    with figure_data(results, runs, ground_tolerance, ground_line, stance_direction, names=names) as data, \
            published_directory(csv_dir, force, inputs=[results]) as tmp:
        rf = data.rf
        rows, units, files = [], {"run": None, "status": None}, 0
        folders = run_directories(tmp, [r.name for r in data.runs])
        for r in data.runs:
            listed = [p for p, *_ in rf.list_datasets(r.name)]
            points = [p.split("/")[1] for p in listed if p.startswith("points/") and p.endswith("/position")]
            bodies = [p.split("/")[1] for p in listed if p.startswith("bodies/") and p.endswith("/q")]
            files += len(export_run(folders[r.name], r.fetch, r.has, r.unit, points, bodies, r.driver_names,
                                    r.stance if r.metrics else None))
            row = {"run": r.name, "status": r.status}
            for k, v in r.parameters.items():
                row[k] = v
                units[k] = None if k.endswith("_level") else data.parameter_unit(k)
            effort_units = {d: r.unit(f"drivers/{d}/effort") for d in r.driver_names if r.has(f"drivers/{d}/effort")}
            for k, v in flat_metrics(r.metrics).items():
                row[k] = v
                units[k] = metric_unit(k, effort_units)
            rows.append(row)
        write_metrics_csv(tmp / "metrics.csv", rows, units)
        files += 1
        names_of_runs = [r.name for r in data.runs]
    return {"directory": str(csv_dir), "runs": names_of_runs, "files": files}
