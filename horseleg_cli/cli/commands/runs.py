"""`horseleg simulate` and `horseleg sweep`: one run, or a run per combination, into a results
file (each streamed as it is computed), and the table of their metrics."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Annotated

import typer

from horseleg_cli.cli.console import ProgressBar, clean_json, emit_json, err, handle_errors, shown
from horseleg_cli.cli.options import (
    BUDGET,
    GROUND_NAMES,
    AnalysisOpt,
    CompressionOpt,
    FileArg,
    ForceOpt,
    GroundLineOpt,
    GroundTolOpt,
    IntegratorOpt,
    JobsOpt,
    JsonOpt,
    LinearSolverOpt,
    MaxBodiesOpt,
    MaxMemoryOpt,
    MaxRunsOpt,
    MaxSamplesOpt,
    SchedulerOpt,
    SetOpt,
    StanceDirOpt,
    budget_of,
    check_compression,
    command_line,
    parse_driver_setting,
    sweep_axes,
)
from horseleg_cli.errors import ExitCode, printable


@handle_errors
def simulate(
    ctx: typer.Context,
    file: FileArg,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="results file (default: <stem>.h5)")] = None,
    analysis: AnalysisOpt = None,
    integrator: IntegratorOpt = None,
    dt: Annotated[float | None, typer.Option(help="output / integration time step, s")] = None,
    t_end: Annotated[float | None, typer.Option("--t-end", help="end time, s")] = None,
    alpha: Annotated[float | None, typer.Option(help="Baumgarte alpha (beta defaults to sqrt(2 alpha))")] = None,
    beta: Annotated[float | None, typer.Option(help="Baumgarte beta")] = None,
    rtol: Annotated[float | None, typer.Option(help="relative tolerance of adaptive integrators")] = None,
    atol: Annotated[float | None, typer.Option(help="absolute tolerance of adaptive integrators")] = None,
    linear_solver: LinearSolverOpt = "auto",
    driver: Annotated[
        list[str] | None, typer.Option("--driver", help="hold a driver: NAME=LEVEL or NAME=VALUE (file units)")
    ] = None,
    set_: SetOpt = None,
    max_samples: MaxSamplesOpt = BUDGET.max_samples,
    max_memory: MaxMemoryOpt = "4G",
    max_bodies: MaxBodiesOpt = BUDGET.max_bodies,
    compression: CompressionOpt = "gzip",
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """Run one analysis and write one results file."""
    from horseleg_cli.api.runs import simulate as run
    from horseleg_cli.cli.render import print_run_table

    out_path = output or Path(file.stem + ".h5")
    check_compression(compression)
    drivers = [parse_driver_setting(d) for d in driver or []]
    limits = budget_of(max_samples, max_memory, max_bodies=max_bodies)
    with ProgressBar(f"simulating {file.name}", 1) as bar:
        res = run(file, analysis=analysis, dt=dt, t_end=t_end, integrator=integrator, alpha=alpha, beta=beta,
                  rtol=rtol, atol=atol, linear_solver=linear_solver, drivers=drivers, set=set_, output=out_path,
                  force=force, compression=compression, progress=bar.update, budget=limits,
                  command=command_line(ctx))
    rule = res.ground_rule()
    entry = res.summary(rule=rule)
    if as_json:
        emit_json(clean_json({"output": printable(str(out_path)), "ground_rule": rule.rule.describe(),
                              "runs": [entry]}))
    else:
        print_run_table([entry], title=f"{file.name} -> {out_path}", rule_text=rule.describe())
    if res.status != "ok":
        err.print(f"[bold red]error:[/] {shown(res.message)}")
        for line in res.details:
            err.print(f"  {shown(line)}")
        err.print(f"  the {res.samples} samples before the stop are in {shown(out_path)} (status = {res.status})")
        raise typer.Exit(res.exit_code or int(ExitCode.NUMERICAL))


@handle_errors
def sweep(
    ctx: typer.Context,
    file: FileArg,
    output: Annotated[Path, typer.Option("-o", "--output", help="results file (.h5)")],
    driver: Annotated[
        list[str] | None, typer.Option("--driver", help="NAME=VALUES: levels, numbers (file units) or start:stop:count")
    ] = None,
    l3: Annotated[str | None, typer.Option("--l3", help="shorthand for --driver L3=VALUES")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="PATH=V1,V2,...: sweep any numeric field")] = None,
    jobs: JobsOpt = 1,
    scheduler: SchedulerOpt = None,
    analysis: AnalysisOpt = None,
    integrator: Annotated[str | None, typer.Option(help="integrator for dynamic runs")] = None,
    dt: Annotated[float | None, typer.Option(help="time step, s")] = None,
    t_end: Annotated[float | None, typer.Option("--t-end", help="end time, s")] = None,
    ground_tolerance: GroundTolOpt = None,
    ground_line: GroundLineOpt = None,
    stance_direction: StanceDirOpt = None,
    max_runs: MaxRunsOpt = BUDGET.max_runs,
    max_samples: MaxSamplesOpt = BUDGET.max_samples,
    max_memory: MaxMemoryOpt = "4G",
    max_bodies: MaxBodiesOpt = BUDGET.max_bodies,
    compression: CompressionOpt = "gzip",
    force: ForceOpt = False,
    as_json: JsonOpt = False,
) -> None:
    """One run per combination of driver values and field overrides, into one results file.
    Ctrl-C or SIGTERM stops it: the finished runs (and the interrupted ones, with their samples so
    far) are written, the runs not started are dropped, exit 130."""
    from horseleg_cli.api.runs import sweep as run_sweep
    from horseleg_cli.cli.render import print_run_table

    check_compression(compression)
    axes = sweep_axes(driver, l3, set_)
    limits = budget_of(max_samples, max_memory, max_runs, max_bodies)
    with contextlib.ExitStack() as stack:
        bar: list[ProgressBar] = []  # made when the sweep knows its size
        done = [0]

        def start(total: int) -> None:
            bar.append(stack.enter_context(ProgressBar(f"sweep of {total} runs", total)))

        def take(res) -> None:
            done[0] += 1
            bar[0].advance()
            bar[0].note(f"[{done[0]}/{bar[0].total}] {res.name}: {res.status}")

        runs = run_sweep(file, axes=axes, analysis=analysis, integrator=integrator, dt=dt, t_end=t_end, jobs=jobs,
                         scheduler=scheduler, ground_tolerance=ground_tolerance, ground_line=ground_line,
                         stance_direction=stance_direction, output=output, force=force, compression=compression,
                         on_start=start, on_result=take, budget=limits, command=command_line(ctx),
                         names=GROUND_NAMES)
    entries = runs.entries
    if as_json:
        emit_json(clean_json(runs.to_json()))
    else:
        print_run_table(entries, title=f"{file.name} -> {output}", rule_text=runs.rule.describe())
    failed = [e for e in entries if e["status"] not in ("ok", "interrupted")]
    if failed:
        err.print(
            f"[yellow]{len(failed)} of {len(entries)} runs did not finish:[/] "
            + ", ".join(f"{shown(e['name'])} ({shown(e['status'])})" for e in failed)
        )
    if runs.interrupted:
        stopped = sum(e["status"] == "interrupted" for e in entries)
        err.print(
            f"[bold red]interrupted:[/] {len(entries) - stopped} of {runs.total} runs finished, {stopped} "
            f"stopped part-way, {runs.total - len(entries)} not started; {shown(output)} holds them all"
        )
        raise typer.Exit(int(ExitCode.INTERRUPTED))
    if failed:  # as `simulate` of that run exits: the file holds every run with its status
        raise typer.Exit(int(ExitCode.NUMERICAL))
