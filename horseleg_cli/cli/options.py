"""The options commands share, and reading them: typer option types, the budget options, the
command line as typed, `--driver NAME=VALUE`, the sweep axes, `--compression`. Only typer and the
standard library at import (plus lists that load nothing), so `horseleg --help` stays fast.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from horseleg_cli.errors import SpecError, UsageError, printable
from horseleg_cli.simulation.budget import Budget
from horseleg_cli.spec.settings import ANALYSES, INTEGRATORS, LINEAR_SOLVERS

JsonOpt = Annotated[bool, typer.Option("--json", help="print machine-readable JSON on stdout")]
ForceOpt = Annotated[bool, typer.Option("--force", help="overwrite an existing output file")]
CompressionOpt = Annotated[
    str, typer.Option("--compression", help="gzip | lzf | none: compression of the results datasets "
                      "(gzip: read by every HDF5 build; none: fastest to write; lzf: h5py readers only)")
]
SetOpt = Annotated[
    list[str] | None, typer.Option("--set", help="override a field: PATH=VALUE (e.g. bodies.crank.length=0.03)")
]
FileArg = Annotated[Path, typer.Argument(help="mechanism YAML file")]
ResultsArg = Annotated[Path, typer.Argument(help="results file (.h5)")]
AnalysisOpt = Annotated[str | None, typer.Option(help=f"{' | '.join(ANALYSES)} (default: the file's)")]
IntegratorOpt = Annotated[str | None, typer.Option(help=" | ".join(INTEGRATORS))]
LinearSolverOpt = Annotated[str, typer.Option("--linear-solver", help=" | ".join(LINEAR_SOLVERS))]
JobsOpt = Annotated[int, typer.Option("--jobs", min=1, help="parallel local processes")]
SchedulerOpt = Annotated[str | None, typer.Option("--scheduler", help="address of a Dask distributed scheduler")]


# ---------------------------------------------------------------------------------- budgets
BUDGET = Budget()  # the defaults the options show
MaxSamplesOpt = Annotated[int, typer.Option("--max-samples", help="refuse a run of more samples than this (budget)")]
MaxMemoryOpt = Annotated[
    str, typer.Option("--max-memory", help="refuse a run whose results need more memory than this, e.g. 8G (budget)")
]
MaxBodiesOpt = Annotated[
    int, typer.Option("--max-bodies", help="refuse a mechanism of more moving bodies than this (budget)")
]
MaxRunsOpt = Annotated[int, typer.Option("--max-runs", help="refuse a sweep of more runs than this (budget)")]
MaxEvaluationsOpt = Annotated[
    int, typer.Option("--max-evaluations", help="evaluate at most this many candidates over all the stages (budget)")
]


def budget_of(max_samples: int = BUDGET.max_samples, max_memory: str = "4G", max_runs: int = BUDGET.max_runs,
              max_bodies: int = BUDGET.max_bodies, max_evaluations: int = BUDGET.max_evaluations) -> Budget:
    """The budget options as a Budget (UsageError for a value that is no count or size)."""
    from horseleg_cli.simulation.budget import parse_size, positive_count

    return Budget(
        max_samples=positive_count(max_samples, "--max-samples"),
        max_memory=parse_size(max_memory),
        max_runs=positive_count(max_runs, "--max-runs"),
        max_bodies=positive_count(max_bodies, "--max-bodies"),
        max_evaluations=positive_count(max_evaluations, "--max-evaluations"),
    )


# ------------------------------------------------------------------------------ ground rule
GroundTolOpt = Annotated[
    str | None,
    typer.Option(
        "--ground-tolerance",
        help="stance tolerance: a length in m or 'N%' of each run's step height "
        "(default: the file's gait block, else 2%)",
    ),
]
GroundLineOpt = Annotated[float | None, typer.Option("--ground-line", help="a fixed ground line y (m)")]
StanceDirOpt = Annotated[
    str | None, typer.Option("--stance-direction", help="+x or -x: stance also needs the foot to move that way")
]
GROUND_NAMES = {"ground_tolerance": "--ground-tolerance", "ground_line": "--ground-line",
                "stance_direction": "--stance-direction"}  # the ground rule's fields, as typed here


# ------------------------------------------------------------------------------------ parsing
def command_line(ctx: typer.Context) -> str:
    """The command as typed; for in-process calls (tests, scripts) rebuilt from the parsed
    parameters, since sys.argv then belongs to the host program."""
    if Path(sys.argv[0]).name in ("horseleg", "__main__.py") and len(sys.argv) > 1 and sys.argv[1] == ctx.info_name:
        return "horseleg " + " ".join(shlex.quote(printable(a)) for a in sys.argv[1:])
    parts = [f"horseleg {ctx.info_name}"]
    for key, value in ctx.params.items():
        if value in (None, False, [], ()):
            continue
        flag = "--" + key.rstrip("_").replace("_", "-")
        if isinstance(value, bool):
            parts.append(flag)
        elif isinstance(value, list | tuple):
            parts += [f"{flag} {shlex.quote(str(v))}" for v in value]
        elif key == "file":
            parts.append(shlex.quote(str(value)))
        else:
            parts.append(f"{flag} {shlex.quote(str(value))}")
    return " ".join(parts)


def check_compression(value: str) -> None:
    from horseleg_cli.io.results import COMPRESSIONS

    if value not in COMPRESSIONS:
        raise UsageError(f"unknown --compression '{value}' (allowed: {', '.join(COMPRESSIONS)})")


def parse_driver_setting(text: str) -> tuple[str, str]:
    """`--driver NAME=VALUE` -> (name, value)."""
    if "=" not in text:
        raise SpecError("--driver", [("", f"'{text}' is not NAME=VALUE (e.g. L3=max)")])
    name, value = text.split("=", 1)
    return name.strip(), value.strip()


def sweep_axes(driver: list[str] | None, l3: str | None, set_: list[str] | None) -> list:
    """The axes of `sweep`: each --driver NAME=VALUES, then --l3 (L3=VALUES), then each --set, in
    command-line order (simulation.sweep.Axis)."""
    from horseleg_cli.simulation.sweep import parse_axis

    axes = [parse_axis("driver", d) for d in driver or []]
    if l3 is not None:
        axes.append(parse_axis("driver", f"L3={l3}", option="--l3"))
    axes += [parse_axis("set", s) for s in set_ or []]
    if not axes:
        raise UsageError("nothing to sweep: give --l3, --driver NAME=VALUES or --set PATH=VALUES")
    return axes


def driver_levels(driver: list[str] | None, l3: str | None) -> dict[str, list[str]]:
    """`classify --driver NAME=LEVELS` and `--l3 LEVELS` as {driver: [levels]}."""
    levels: dict[str, list[str]] = {}
    for d in driver or []:
        name, values = parse_driver_setting(d)
        levels[name] = [v.strip() for v in values.split(",")]
    if l3 is not None:
        levels["L3"] = [v.strip() for v in l3.split(",")]
    return levels
