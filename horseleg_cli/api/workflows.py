"""The analyses built on runs: `classify` (loop classes), `check` (targets) and `fit` (choose a
file's free fields to meet its targets). Each returns what its command's `--json` prints, or an
object that gives it (`.to_json()`), and writes nothing unless asked.
"""

from __future__ import annotations

import datetime
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

from horseleg_cli.api.mechanism import Mechanism, source_text
from horseleg_cli.api.targets import Targets
from horseleg_cli.errors import FitInfeasibleError, SpecError, UsageError


# ------------------------------------------------------------------------------------ classify
def classify(mechanism: Mechanism | str | PathLike, *, levels: Mapping[str, Sequence[str] | str] | None = None,
             dt: float | None = None, linear_threshold: float = 0.02) -> dict[str, Any]:
    """What `classify --json` prints: every loop of the joint graph with its Grashof class,
    Muller-style code, transmission and, per level of the distance drivers, its input and output
    angle ranges over one simulated crank cycle. `levels` picks the levels ({"L3": ["min", "max"]};
    default every declared level); `dt` the cycle's time step (default the file's)."""
    from horseleg_cli.classification.run import classify_mechanism

    _positive(linear_threshold, "--linear-threshold must be positive (got {})")
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise UsageError(f"--dt must be a positive finite number (got {dt})")
    text, file, _, overrides = source_text(mechanism)
    chosen = None
    if levels:
        chosen = {name: [v.strip() for v in vals.split(",")] if isinstance(vals, str) else [str(v) for v in vals]
                  for name, vals in levels.items()}
    return classify_mechanism(text, file, levels=chosen, dt=dt, linear_threshold=linear_threshold,
                              overrides=overrides)


def classify_fourbar(g: float, a: float, b: float, h: float, *, linear_threshold: float = 0.02) -> dict[str, Any]:
    """What `classify --fourbar G,A,B,H --json` prints: a bare four-bar of ground g, input a,
    output b and coupler h (any one length unit)."""
    from horseleg_cli.classification.run import classify_bare_fourbar

    _positive(linear_threshold, "--linear-threshold must be positive (got {})")
    return classify_bare_fourbar(g, a, b, h, linear_threshold=linear_threshold)


def _positive(value: float, message: str) -> None:
    if not (math.isfinite(value) and value > 0):
        raise UsageError(message.format(value))


# --------------------------------------------------------------------------------------- check


@dataclass
class CheckReport:
    """The targets of every file checked: `reports` (check.evaluate.FileReport, one a file),
    `skipped` (targets files found in a directory, not checked as mechanisms)."""

    reports: list
    skipped: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.reports)

    @property
    def exit_code(self) -> int:
        """`check`'s exit code: 130 when it was stopped, else the first file's input code, else 9 if
        a target fails, else 0."""
        from horseleg_cli.check.evaluate import exit_code

        return exit_code(self.reports)

    def to_json(self) -> dict[str, Any]:
        from horseleg_cli.check.evaluate import report_json

        return report_json(self.reports)

    def write_junit(self, path: str | PathLike, *, force: bool = False, inputs: Sequence = ()) -> Path:
        """A JUnit XML report of the targets, one suite a file (for a CI's test view); never over
        one of `inputs`, over an existing file only with `force`."""
        from horseleg_cli.check.evaluate import junit_suites
        from horseleg_cli.io.junit import write_junit

        return write_junit(path, junit_suites(self.reports), name="horseleg check", force=force, inputs=inputs)


def run_check(files: Iterable[Mechanism | str | PathLike],
              targets: Iterable[Targets | str | PathLike] | None = None, *, jobs: int = 1,
              scheduler: str | None = None, junit: str | PathLike | None = None, force: bool = False,
              strict: bool = False, on_start: Callable[[int, list[str]], None] | None = None,
              on_result: Callable[[Any], None] | None = None) -> CheckReport:
    """Run what the targets need (each run once) and evaluate them. `files`: mechanism files,
    directories of them (*.yaml, *.yml) or Mechanisms; `targets`: targets files (paths or
    `Targets`) for every file, in place of their own `expect:` blocks. A file that cannot be
    checked is reported (its error in its report), not raised; a file found in a directory without
    an `expect:` block (and without `targets`) is skipped (its report's `skipped` says so), or with
    `strict` is such an error. `junit`: also write a JUnit report there. `on_start(runs, skipped)`
    and `on_result(run)` report progress. A stop signal ends the check: the reports hold the targets
    evaluated (the others `skipped`), the JUnit report is written, and `exit_code` is 130."""
    from horseleg_cli.api.targets import targets_path, targets_source
    from horseleg_cli.check.evaluate import FilePlan, expand_inputs, plan_check, plan_files, run_plans
    from horseleg_cli.errors import HorselegError
    from horseleg_cli.io.outputs import check_output
    from horseleg_cli.simulation.interrupts import deferred

    given = list(files)
    paths, skipped, listed = expand_inputs([f for f in given if not isinstance(f, Mechanism)])
    targets = list(targets or [])
    sources = [targets_source(t) for t in targets]
    # a report is never written over one of them
    inputs = [*paths, *(p for p in map(targets_path, targets) if p is not None)]
    if junit is not None:
        check_output(junit, force, inputs=inputs)
    plans = plan_files(paths, sources, listed, strict)
    for m in (f for f in given if isinstance(f, Mechanism)):
        try:
            plans.append(FilePlan(m.file, plan_check(m.text_with_overrides(), m.file, sources or None)))
        except HorselegError as exc:
            plans.append(FilePlan(m.file, error=exc))
    if on_start is not None:
        on_start(sum(len(p.plan.requests) for p in plans if p.plan is not None), skipped)
    inputs += [f for p in plans if p.plan is not None for f in p.plan.input_files]
    report = CheckReport(run_plans(plans, jobs=jobs, scheduler=scheduler, on_result=on_result), skipped)
    if junit is not None:
        try:
            with deferred():  # the report is written whole, a stop signal now or not
                report.write_junit(junit, force=force, inputs=inputs)
        except KeyboardInterrupt:
            for r in report.reports:
                r.stopped = True
    return report


def check(files: Iterable[Mechanism | str | PathLike] | Mechanism | str | PathLike,
          targets: Iterable[Targets | str | PathLike] | Targets | str | PathLike | None = None, *,
          jobs: int = 1, scheduler: str | None = None, junit: str | PathLike | None = None,
          force: bool = False, strict: bool = False) -> dict[str, Any]:
    """What `check --json` prints: `{"passed", "targets": [{"file", "name", "wanted", "got", "pass",
    ...}], "files": [...], "stopped"}` (see `run_check`)."""
    if isinstance(files, str | PathLike | Mechanism):
        files = [files]
    if isinstance(targets, str | PathLike | Targets):
        targets = [targets]
    return run_check(files, targets, jobs=jobs, scheduler=scheduler, junit=junit, force=force,
                     strict=strict).to_json()


# ----------------------------------------------------------------------------------------- fit
@dataclass
class FitResult:
    """A fit: `parameters` (every written field, in the file's units), `cost` (sum of weight * r^2
    of the targets on the fitted file), `text` (the fitted mechanism file, with a header saying how it
    was made), `passed` (every target and constraint holds), `targets` (check.evaluate.Evaluation
    each, as `check` reports them on the fitted file), `constraints` and `outcome` (the search:
    stages, evaluations, time; fit.search.FitOutcome)."""

    parameters: dict[str, float]
    cost: float
    text: str
    passed: bool
    targets: list
    constraints: list[dict]
    outcome: Any
    plan: Any
    seed: int
    output: Path | None = None

    @property
    def mechanism(self) -> Mechanism:
        """The fitted file as a Mechanism."""
        from horseleg_cli.api.mechanism import loads

        return loads(self.text, file=str(self.output) if self.output is not None else "<fitted>")

    def save(self, path: str | PathLike, *, force: bool = False) -> Path:
        """Write the fitted file (an existing one needs `force`), whole or not at all, and never over
        the start file, the targets file or a path reference."""
        from horseleg_cli.io.outputs import published

        with published(path, force, inputs=self.inputs) as tmp:  # a temporary name, renamed into place
            tmp.write_text(self.text, encoding="utf-8", newline="")
        return Path(path)

    @property
    def inputs(self) -> list[str]:
        """The files the fit read: the start, the targets file, the path references."""
        return [self.plan.file, self.plan.source.file, *self.plan.check.input_files]

    def to_json(self) -> dict[str, Any]:
        """`fit --json`'s document."""
        o, plan = self.outcome, self.plan
        return {
            "output": str(self.output) if self.output is not None else None,
            "cost": self.cost,
            "passed": self.passed,
            "parameters": o.values,
            "start": o.start,
            "bounds": {p.path: [p.low, p.high] for p in plan.free},
            "targets": [e.to_json() for e in self.targets],
            "constraints": self.constraints,
            "stages": [s.to_json() for s in o.stages],
            "seed": self.seed,
            "evaluations": o.evaluations,
            "seconds": o.seconds,
            "evaluations_per_second": o.evaluations_per_second,
            "warnings": o.warnings,
        }


def fit_date() -> str:
    """Today (UTC), or the date of SOURCE_DATE_EPOCH when it is set (reproducible builds)."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch and epoch.strip().isdigit():
        return datetime.datetime.fromtimestamp(int(epoch), datetime.UTC).date().isoformat()
    return datetime.datetime.now(datetime.UTC).date().isoformat()


def fit(mechanism: Mechanism | str | PathLike, targets: Targets | str | PathLike | None = None, *, seed: int = 0,
        jobs: int = 1,
        scheduler: str | None = None, max_evaluations: int | None = None, output: str | PathLike | None = None,
        force: bool = False, on_progress: Callable | None = None, on_warning: Callable[[str], None] | None = None,
        command: str | None = None, budget=None) -> FitResult:
    """Choose the targets file's `parameters` (fields of the mechanism, with bounds) to meet its
    targets under its constraints: differential evolution, then least squares and a compass search
    (docs/fitting.md), from the file as written (a Mechanism's `set` numbers written into it).
    `targets` defaults to the file's own `expect:` block. The same seed gives the
    same fit, whatever `jobs`. With `output` the fitted file is written there. `max_evaluations`
    bounds the candidates evaluated over every stage (default: the budget's); `budget`
    (simulation.budget.Budget) is the budget of the fit and its runs (default: the process's).

    Raises SpecError (bad targets), ModelError (the start does not assemble), FitInfeasibleError (no
    candidate meets the constraints), BudgetError (a first population over the budget, before
    anything runs), FitInterrupted (a stop signal; nothing written). A fit whose result misses a
    target is returned (`passed` False)."""
    from horseleg_cli.api.runs import _limits

    with _limits(budget):
        return _fit(mechanism, targets, seed, jobs, scheduler, max_evaluations, output, force, on_progress,
                    on_warning, command)


def _fit(mechanism, targets, seed, jobs, scheduler, max_evaluations, output, force, on_progress, on_warning,
         command) -> FitResult:
    from horseleg_cli import __version__
    from horseleg_cli.api.targets import targets_path, targets_source
    from horseleg_cli.check.evaluate import cost as targets_cost
    from horseleg_cli.fit import search as F
    from horseleg_cli.io.outputs import check_output
    from horseleg_cli.spec.targets import inline_targets

    text, file, _, _ = source_text(mechanism, written=True)
    read = targets_path(targets) if targets is not None else None
    inputs = [file, *([read] if read is not None else [])]
    out = check_output(output, force, inputs=inputs) if output is not None else None
    if targets is not None:
        source = targets_source(targets)
    else:
        from horseleg_cli.spec.load import parse_spec

        source = inline_targets(parse_spec(text, file))
        if source is None:
            raise SpecError(file, [(file, "no targets: give --targets T.yaml, or add an `expect:` block "
                                   "with parameters to the file")])
    warn = on_warning or (lambda _w: None)
    plan = F.plan_fit(text, file, source)
    for w in plan.warnings:
        warn(w)
    outcome = F.fit(plan, seed=seed, jobs=jobs, scheduler=scheduler, max_evaluations=max_evaluations,
                    on_progress=on_progress)
    for w in outcome.warnings[len(plan.warnings):]:
        warn(w)
    if not outcome.feasible:
        raise FitInfeasibleError(
            f"{file}: no candidate within the bounds meets the constraints after {outcome.evaluations} "
            "evaluations; nothing written",
            details=[*outcome.reasons[:5], "widen the bounds, relax the constraints, or start from a design that "
                     "turns fully"])
    body = F.fitted_body(plan, outcome.values)
    evaluations, constraints = F.report_fitted(plan, outcome, body, str(out) if out is not None else f"{file} (fitted)")
    cost = targets_cost(evaluations)
    if command is None:
        given = targets.file if isinstance(targets, Targets) else targets
        command = f"horseleg_cli.fit({file!r}" + (f", targets={str(given)!r}" if targets is not None else "") + \
            f", seed={seed})"
    header = F.header_lines(command, __version__, fit_date(), seed, cost, evaluations, outcome)
    passed = all(e.passed for e in evaluations) and all(c["pass"] for c in constraints)
    result = FitResult(outcome.values, cost, F.fitted_text(body, header), passed, evaluations, constraints, outcome,
                       plan, seed, out)
    if out is not None:
        result.save(out, force=force)
    return result

