"""`horseleg check`: evaluate targets (expectations) on mechanism files, for CI and for people.

The table goes to stdout (`console.out`), progress and errors to stderr; `--json` prints
`{"passed", "targets": [...], "files": [...], "stopped"}` on stdout; `--junit` writes a JUnit XML
report. Exit code 0 when every target holds, 9 when one fails, the input codes (3, 4, 5, 8) when a
file cannot be checked (its targets count as failed, the other files still run), 130 when a stop
signal ended it (the targets of the runs that finished are reported, the others skipped). A file
found in a directory without an `expect:` block is skipped with a note (`--strict`: an error, 4).
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer

from horseleg_cli.cli.console import ProgressBar, clean_json, emit_json, err, handle_errors, report_error, shown
from horseleg_cli.cli.options import JobsOpt, JsonOpt, SchedulerOpt


@handle_errors
def check(
    files: Annotated[list[Path], typer.Argument(help="mechanism files, or directories of them (*.yaml, *.yml)")],
    targets: Annotated[
        list[Path] | None,
        typer.Option("--targets", help="a targets file for every FILE, in place of their own expect: blocks"),
    ] = None,
    jobs: JobsOpt = 1,
    scheduler: SchedulerOpt = None,
    junit: Annotated[Path | None, typer.Option("--junit", help="write a JUnit XML report here")] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing JUnit report")] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="a file of a directory without an expect: block is an error, not skipped")
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Run what the targets need (each run once) and evaluate them: target, wanted, got, margin, pass."""
    from horseleg_cli.api.workflows import run_check
    from horseleg_cli.cli.render import print_report

    with contextlib.ExitStack() as stack:
        bar: list[ProgressBar] = []

        def start(total: int, skipped: list[str]) -> None:
            for s in skipped:
                err.print(f"note: {s}: a targets file, not checked as a mechanism (give it with --targets)")
            bar.append(stack.enter_context(ProgressBar(f"check: {total} runs", total)))

        report = run_check(files, targets, jobs=jobs, scheduler=scheduler, junit=junit, force=force, strict=strict,
                           on_start=start, on_result=lambda _: bar[0].advance())
    for r in report.reports:
        if r.skipped:
            err.print(f"note: {shown(r.file)}: not checked: {shown(r.skipped)}")
        if r.error is not None:
            report_error(r.error)
    if any(r.stopped for r in report.reports):
        err.print("[bold red]interrupted:[/] the check was stopped; the targets of the runs that had not finished "
                  "are not evaluated" + (f" (skipped in {shown(junit)})" if junit is not None else ""))
    if any(r.error is None for r in report.reports):  # a result to report (README: when stdout has one)
        if as_json:
            emit_json(clean_json(report.to_json()))
        else:
            print_report(report.reports)
    if report.exit_code:
        raise typer.Exit(report.exit_code)
