"""`horseleg plot`, `horseleg animate`, `horseleg view` and `horseleg export`: figures, a GIF, an
interactive HTML page and CSV tables drawn from a results file. Only typer and the standard library
at the top: matplotlib, Pillow, numpy and h5py are loaded by the API's figure functions, so
`horseleg --help` and the commands that draw nothing never load them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from horseleg_cli.cli.console import emit_json, err, handle_errors, out, shown
from horseleg_cli.cli.options import (
    GROUND_NAMES,
    ForceOpt,
    GroundLineOpt,
    GroundTolOpt,
    JsonOpt,
    ResultsArg,
    StanceDirOpt,
)
from horseleg_cli.figures import KINDS as KIND_NAMES

RunOpt = Annotated[
    list[str] | None,
    typer.Option("--run", help="a run by name (0001_L3=avg), label (L3=avg) or position (1); repeat for more"),
]


def _size(n: int) -> str:
    return f"{n / 1024:.0f} kB" if n < 1024 * 1024 else f"{n / 1024 / 1024:.2f} MB"


@handle_errors
def plot(
    results: ResultsArg,
    kind: Annotated[str, typer.Option("--kind", help=" | ".join((*KIND_NAMES, "all")))] = "all",
    run: RunOpt = None,
    output: Annotated[
        Path | None,
        typer.Option("-o", "--output", help="figure file (.png, .svg, .pdf) or directory "
                     "(default: <stem>_<kind>.png, or <stem>_figures/ for all)"),
    ] = None,
    at: Annotated[float | None, typer.Option("--at", help="mechanism: draw the one instant nearest T s")] = None,
    instants: Annotated[
        int | None, typer.Option("--instants", min=1, max=36, help="mechanism: instants overlaid (default 6, 4 "
                                 "for more than 8 bodies)")
    ] = None,
    fmt: Annotated[str | None, typer.Option("--format", help="png | svg | pdf, for a directory -o")] = None,
    ground_tolerance: GroundTolOpt = None,
    ground_line: GroundLineOpt = None,
    stance_direction: StanceDirOpt = None,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Figures from a results file: the linkage, paths, speeds, torques, loop angles, sweep metrics."""
    from horseleg_cli.api.figures import plot as draw

    def shown_file(entry: dict) -> None:
        if not as_json:
            out.print(f"{shown(entry['path'])}  ({entry['kind']}, {_size(entry['bytes'])})")

    report = draw(results, kind, output, runs=run, at=at, instants=instants, format=fmt,
                  ground_tolerance=ground_tolerance, ground_line=ground_line, stance_direction=stance_direction,
                  force=force, on_file=shown_file, on_note=lambda note: err.print(shown(note)), names=GROUND_NAMES)
    for s in report["skipped"]:
        err.print(f"skipped {s['kind']}: {shown(s['reason'])}")
    if as_json:
        emit_json(report)


@handle_errors
def animate(
    results: ResultsArg,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="GIF file (default: <stem>.gif)")] = None,
    run: Annotated[str | None, typer.Option("--run", help="the run to animate (default: the first)")] = None,
    fps: Annotated[float, typer.Option("--fps", help="frames per second")] = 20.0,
    frames: Annotated[int, typer.Option("--frames", min=2, max=2000, help="frames over one crank cycle")] = 60,
    ground_tolerance: GroundTolOpt = None,
    ground_line: GroundLineOpt = None,
    stance_direction: StanceDirOpt = None,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """One crank cycle of a run as an animated GIF: links, joints and the path so far."""
    from horseleg_cli.api.figures import animate as write_gif

    report = write_gif(results, output, run=run, fps=fps, frames=frames, ground_tolerance=ground_tolerance,
                       ground_line=ground_line, stance_direction=stance_direction, force=force,
                       on_note=lambda note: err.print(shown(note)), names=GROUND_NAMES)
    if as_json:
        emit_json(report)
    else:
        out.print(f"{shown(report['file'])}  ({report['run']}, {report['frames']} frames at {report['fps']:g} fps, "
                  f"{_size(report['bytes'])})")


@handle_errors
def view(
    results: ResultsArg,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="HTML file (default: <stem>.html)")] = None,
    run: RunOpt = None,
    frames: Annotated[int, typer.Option("--frames", min=2, max=2000, help="instants per crank cycle")] = 360,
    ground_tolerance: GroundTolOpt = None,
    ground_line: GroundLineOpt = None,
    stance_direction: StanceDirOpt = None,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """One self-contained interactive HTML page: the linkage and its path, time and run sliders."""
    from horseleg_cli.api.figures import view as write_page

    report = write_page(results, output, runs=run, frames=frames, ground_tolerance=ground_tolerance,
                        ground_line=ground_line, stance_direction=stance_direction, force=force, names=GROUND_NAMES)
    if as_json:
        emit_json(report)
    else:
        most = max(r["frames"] for r in report["runs"])
        count = len(report["runs"])
        out.print(f"{shown(report['file'])}  ({count} run{'s' if count > 1 else ''}, {most} instants a cycle, "
                  f"{_size(report['bytes'])})")


@handle_errors
def export(
    results: ResultsArg,
    csv_dir: Annotated[Path, typer.Option("--csv", help="directory to write the CSV files into")],
    run: RunOpt = None,
    ground_tolerance: GroundTolOpt = None,
    ground_line: GroundLineOpt = None,
    stance_direction: StanceDirOpt = None,
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Tidy CSV: per run, every point, the drivers, energies, bodies and stance; metrics.csv per file."""
    from horseleg_cli.api.figures import export as write_csv

    report = write_csv(results, csv_dir, runs=run, ground_tolerance=ground_tolerance, ground_line=ground_line,
                       stance_direction=stance_direction, force=force, names=GROUND_NAMES)
    if as_json:
        emit_json(report)
    else:
        out.print(f"{shown(str(csv_dir))}  ({len(report['runs'])} runs, {report['files']} CSV files)")
