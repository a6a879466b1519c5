"""`horseleg fit`: choose a mechanism file's free fields to meet a targets file's targets, and write
the fitted file (the input with the fitted numbers in place and a header saying how it was made).

The report goes to stdout (the targets table `check` prints, the parameters, the constraints);
progress to stderr; `--json` prints `{"cost", "parameters", "targets", ...}` on stdout. Exit code 0
when every target and constraint holds on the fitted file, 9 when one does not (the file is still
written), 10 when no candidate meets the constraints (nothing is written), 130 when a stop signal
ends it (nothing is written), and the input codes (2, 3, 4, 5, 7) for bad input; 2 also for a search
whose first population alone is over the budget (`--max-evaluations`, `--max-memory`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from horseleg_cli.cli.console import FitProgress, clean_json, emit_json, err, handle_errors, shown
from horseleg_cli.cli.options import (
    BUDGET,
    ForceOpt,
    JobsOpt,
    JsonOpt,
    MaxEvaluationsOpt,
    MaxMemoryOpt,
    MaxSamplesOpt,
    SchedulerOpt,
    budget_of,
    command_line,
)


@handle_errors
def fit(
    ctx: typer.Context,
    file: Annotated[Path, typer.Argument(help="mechanism YAML file: the start design")],
    output: Annotated[Path, typer.Option("-o", "--output", help="the fitted mechanism file to write")],
    targets: Annotated[
        Path | None,
        typer.Option("--targets", help="targets file with parameters (default: the file's own expect: block)"),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, help="seed of the search (the same seed, the same file)")] = 0,
    jobs: JobsOpt = 1,
    scheduler: SchedulerOpt = None,
    max_evaluations: MaxEvaluationsOpt = BUDGET.max_evaluations,
    max_samples: MaxSamplesOpt = BUDGET.max_samples,
    max_memory: MaxMemoryOpt = "4G",
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Fit the free parameters of FILE to the targets; write the fitted file."""
    from horseleg_cli.api.workflows import fit as fit_file
    from horseleg_cli.cli.render import print_fit
    from horseleg_cli.errors import ExitCode

    def warn(text: str) -> None:
        err.print(f"[yellow]warning:[/] {shown(text)}")

    with FitProgress() as bar:
        fr = fit_file(file, targets, seed=seed, jobs=jobs, scheduler=scheduler, output=output, force=force,
                      on_progress=bar.update, on_warning=warn, command=command_line(ctx),
                      budget=budget_of(max_samples, max_memory, max_evaluations=max_evaluations))
    if as_json:
        emit_json(clean_json(fr.to_json()))
    else:
        print_fit(fr)
    if not fr.passed:
        raise typer.Exit(int(ExitCode.TARGET_FAILED))
