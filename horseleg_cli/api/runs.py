"""Running a mechanism from Python: `simulate` (one run) and `sweep` (a run per combination).

Both run in memory unless given `output`, a results file: the run (each run of a sweep) is then
written to it as it is computed, and only what the metrics need stays in memory, so a run of 10^6
samples or a sweep of 10^4 runs needs no more memory than a short one. Either way the numbers are
the same (the same segments, the same groups of runs), and so are `horseleg simulate` and
`horseleg sweep`, which call these.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from horseleg_cli.api.mechanism import Mechanism, Overrides, as_overrides, source_text
from horseleg_cli.api.results import MemoryRun, PathRun, Result, write_runs
from horseleg_cli.errors import UsageError
from horseleg_cli.spec.settings import RunOptions

Progress = Callable[[int, int], None]
DriverSettings = Mapping[str, str | float] | Iterable[tuple[str, str | float]] | None


def _limits(budget):
    """The budget in force for the call: `budget` (simulation.budget.Budget), else the process's."""
    from horseleg_cli.simulation import budget as B

    return B.limits(budget) if budget is not None else contextlib.nullcontext()


def _driver_settings(drivers: DriverSettings) -> tuple[tuple[str, str], ...]:
    """Driver settings as the run takes them: (name, level name or number in the file's units)."""
    if drivers is None:
        return ()
    pairs = drivers.items() if isinstance(drivers, Mapping) else drivers
    return tuple((str(name), str(value)) for name, value in pairs)


def _call_text(name: str, file: str, **given: Any) -> str:
    """The call, for a results file's `command` attribute (the command line, for the CLI)."""
    args = [repr(file)] + [f"{k}={v!r}" for k, v in given.items() if v not in (None, (), [], {}, False)]
    return f"horseleg_cli.{name}({', '.join(args)})"


def simulate(
    mechanism: Mechanism | str | PathLike,
    *,
    analysis: str | None = None,
    dt: float | None = None,
    t_end: float | None = None,
    integrator: str | None = None,
    alpha: float | None = None,
    beta: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    linear_solver: str = "auto",
    kinematics: str = "auto",
    drivers: DriverSettings = None,
    set: Overrides = None,  # noqa: A002 (the command line's --set)
    output: str | PathLike | None = None,
    force: bool = False,
    compression: str = "gzip",
    progress: Progress | None = None,
    budget=None,
    command: str | None = None,
) -> Result:
    """Run one analysis ("kinematic", "inverse" or "dynamic"; default the file's) and return the
    run. Each setting left None is the mechanism file's (`analysis:` block), else its default
    (spec.settings). `drivers` holds drivers at a level or value ({"L3": "max"}; numbers in the
    file's units); `set` overrides fields as `--set` does. `kinematics` ("auto", "constructive",
    "newton"): the position solver of a kinematic or inverse run; "auto" takes the closed-form one
    when the mechanism decomposes (`Mechanism.kinematics` says whether it does), Newton-Raphson
    otherwise; the run's attribute `kinematics` says which ran.

    With `output`, the run is written to that results file as it is solved (an existing file needs
    `force`) and the Result reads its datasets from there; a run that stops early still writes its
    samples, with the status saying why. A stopped run is not an error: see `status`, `message`.

    Raises SpecError (bad file, `set` or `drivers`), ModelError (it does not assemble), UsageError
    (a setting that makes no sense, a budget exceeded), OutputExistsError (`output` exists)."""
    from horseleg_cli.io.outputs import check_output
    from horseleg_cli.io.results import COMPRESSIONS
    from horseleg_cli.simulation import budget as B
    from horseleg_cli.simulation.run import RunRequest, execute
    from horseleg_cli.spec.load import parse_spec

    text, file, path, overrides = source_text(mechanism)
    overrides = (*overrides, *as_overrides(set))
    out = None
    if output is not None:
        if compression not in COMPRESSIONS:
            raise UsageError(f"unknown compression '{compression}' (allowed: {', '.join(COMPRESSIONS)})")
        out = check_output(output, force, inputs=[path] if path is not None else [], what="results")
    options = RunOptions(analysis=analysis, t_end=t_end, dt=dt, integrator=integrator, alpha=alpha, beta=beta,
                         rtol=rtol, atol=atol, linear_solver=linear_solver, kinematics=kinematics).validate()
    settings = _driver_settings(drivers)
    with _limits(budget):
        if isinstance(mechanism, Mechanism) and overrides == mechanism.overrides:
            mech = mechanism
        else:
            mech = Mechanism(parse_spec(text, file, overrides), path)
        B.check_bodies(len(mech.spec.bodies), file)
        request = RunRequest(text, file, 0, mech.label, options, tuple(overrides), settings)
        command = command or _call_text("simulate", file, analysis=analysis, dt=dt, t_end=t_end,
                                        integrator=integrator, drivers=dict(settings),
                                        set={o.path: o.value for o in overrides})
        keep = dict(mechanism_text=text, spec=mech.written_spec, mechanism=mech, command=command)
        inputs = [path] if path is not None else []
        if out is None:
            outcome = execute(request, progress=progress, model=mech.model)
            return Result.from_record(outcome.record, message=outcome.message, details=outcome.details,
                                      exit_code=outcome.exit_code, **keep)
        return _streamed(request, mech, out, force, compression, progress, keep, inputs)


def _streamed(request, mech: Mechanism, out: Path, force: bool, compression: str, progress, keep, inputs) -> Result:
    """The run written into `out` as it is solved: memory stays flat however long it is. An error
    before the run ends leaves no file; a stop keeps the samples so far."""
    from horseleg_cli import __version__
    from horseleg_cli.io.results import ResultsWriter, run_name, stored_attrs
    from horseleg_cli.simulation.interrupts import deferred
    from horseleg_cli.simulation.run import execute

    with ResultsWriter(out, mechanism_text=request.text, command=keep["command"], software_version=__version__,
                       force=force, compression=compression, inputs=inputs) as writer:
        stream = writer.begin_run(run_name(request.index, request.label))
        outcome = execute(request, progress=progress, model=mech.model, sink=stream.append)
        with deferred():  # the run is finished whole, even if Ctrl-C comes now
            stream.finish(outcome.record.attrs)
            writer.close()
    tail = outcome.record  # the last crank period, what the metrics read (the whole run's numbers)
    return Result(tail.name, stored_attrs(tail), PathRun(out, tail.name), metrics_source=MemoryRun(tail.datasets),
                  message=outcome.message, details=outcome.details, exit_code=outcome.exit_code, file=out, **keep)


# -------------------------------------------------------------------------------------- sweeps
class Sweep(list):
    """The runs of a sweep (Result), in run order, and their summaries under one ground rule.

    `table` is the /sweep table (run, status, parameters, then every scalar metric: one numpy
    column each), `entries` the runs as `sweep --json` prints them, `interrupted` whether a stop
    signal ended the sweep early (then only the runs that started are here)."""

    def __init__(self, results: Iterable[Result], entries: list[dict], rule, *, interrupted: bool = False,
                 output: Path | None = None, total: int = 0, text: str = "", command: str = ""):
        super().__init__(results)
        self.entries = entries
        self.rule = rule  # analysis.ground.GroundChoice
        self.interrupted = interrupted
        self.output = output
        self.total = total  # the runs planned
        self._text, self._command = text, command

    @property
    def table(self) -> dict[str, np.ndarray]:
        from horseleg_cli.analysis.metrics import sweep_table

        return sweep_table(self.entries)

    def to_json(self) -> dict[str, Any]:
        """`sweep --json`'s document."""
        from horseleg_cli.errors import printable

        head = {"output": printable(str(self.output))} if self.output is not None else {}
        return {**head, "ground_rule": self.rule.rule.describe(), "runs": self.entries}

    def save(self, path: str | PathLike, *, force: bool = False, compression: str = "gzip") -> Path:
        """Write every run and the /sweep table to a results file (as `sweep -o` does)."""
        return write_runs(path, self._text, (r.record for r in self), command=self._command, force=force,
                          compression=compression, sweep=self.table)


def _values(values, option: str):
    """A sweep axis's values: a text as the command line takes it ("min,avg,max", "0.1:0.2:5") or a
    list (of numbers, level names, or such texts)."""
    from horseleg_cli.simulation.sweep import Values, expand_values

    if isinstance(values, str):
        return expand_values(values, option)
    if isinstance(values, int | float):
        values = [values]
    pieces = []
    for v in values:
        pieces += list(expand_values(v, option).pieces) if isinstance(v, str) else [(v,)]
    return Values(pieces)


def axes_of(drivers: Mapping[str, Any] | None, set: Mapping[str, Any] | None) -> list:  # noqa: A002
    """The sweep's axes (simulation.sweep.Axis): the drivers' in order, then the fields'."""
    from horseleg_cli.simulation.sweep import Axis
    from horseleg_cli.spec.load import Override

    axes = [Axis("driver", str(name), _values(v, "drivers"), "drivers") for name, v in (drivers or {}).items()]
    axes += [Axis("set", Override.checked(str(p), None).path, _values(v, "set"), "set") for p, v in (set or {}).items()]
    return axes


def sweep(
    mechanism: Mechanism | str | PathLike,
    *,
    drivers: Mapping[str, Any] | None = None,
    set: Mapping[str, Any] | None = None,  # noqa: A002
    axes: Sequence | None = None,
    analysis: str | None = None,
    integrator: str | None = None,
    dt: float | None = None,
    t_end: float | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    kinematics: str = "auto",
    store: str = "motion",
    ground_tolerance: str | float | None = None,
    ground_line: float | None = None,
    stance_direction: str | None = None,
    output: str | PathLike | None = None,
    force: bool = False,
    compression: str = "gzip",
    on_start: Callable[[int], None] | None = None,
    on_result: Callable[[Result], None] | None = None,
    budget=None,
    command: str | None = None,
    names: Mapping[str, str] | None = None,
) -> Sweep:
    """A run per combination of driver values and field values, the first axis varying slowest:
    `drivers={"L3": ["min", "avg", "max"]}`, `set={"bodies.crank.length": "12:18:4"}` (level names,
    numbers in the file's units, or ranges start:stop:count). `jobs` local processes, or a Dask
    `scheduler`; every mode gives the same bits. A run that fails is kept with its status; the
    sweep goes on. A Mechanism's `set` numbers are written into the text the sweep runs (and the
    results file stores). With `output` each run is written to that file as it arrives, with the /sweep
    table at the end, and the Results read their datasets from there. `on_start(total)` and
    `on_result(result)` report progress. `axes` are prebuilt axes (simulation.sweep.parse_axis),
    after those of `drivers` and `set`. `kinematics`: as `simulate`'s. `store`: what each run keeps,
    "motion" (the default: every dataset but the body rates and the joint reactions, which no command
    reads; docs/results-format.md) or "all"."""
    from horseleg_cli.analysis.ground import ground_rule, spec_of
    from horseleg_cli.io.outputs import check_output
    from horseleg_cli.io.results import COMPRESSIONS
    from horseleg_cli.simulation.sweep import plan

    text, file, path, _ = source_text(mechanism, written=True)  # a Mechanism's set numbers written in
    out = None
    if output is not None:
        if compression not in COMPRESSIONS:
            raise UsageError(f"unknown compression '{compression}' (allowed: {', '.join(COMPRESSIONS)})")
        out = check_output(output, force, inputs=[path] if path is not None else [], what="results")
    all_axes = [*axes_of(drivers, set), *(axes or [])]
    if not all_axes:
        raise UsageError("nothing to sweep: give drivers={NAME: VALUES} or set={PATH: VALUES}")
    options = RunOptions(analysis=analysis, t_end=t_end, dt=dt, integrator=integrator, kinematics=kinematics,
                         store=store).validate()
    spec = spec_of(text)
    rule = ground_rule(spec, ground_tolerance, ground_line, stance_direction, names=names)
    command = command or _call_text("sweep", file, drivers=drivers, set=set, analysis=analysis, dt=dt, t_end=t_end,
                                    integrator=integrator)
    with _limits(budget):
        requests = plan(text, file, all_axes, options)
        if on_start is not None:
            on_start(len(requests))
        run = dict(text=text, spec=spec, rule=rule, jobs=jobs, scheduler=scheduler, on_result=on_result,
                   command=command)
        if out is None:
            return _sweep_in_memory(requests, **run)
        return _sweep_to_file(requests, **run, out=out, force=force, compression=compression,
                              inputs=[path] if path is not None else [])


def _entry(result: Result, rule) -> dict:
    """A sweep member's summary; a run that could not start says why."""
    entry = result.summary(rule=rule)
    if result.status == "error":
        entry["note"] = result.message
    return entry


def _member(record, source, *, text: str, spec, message: str, command: str, file: Path | None = None) -> Result:
    from horseleg_cli.io.results import stored_attrs

    return Result(record.name, stored_attrs(record), source, mechanism_text=text, spec=spec, message=message,
                  command=command, file=file)


def _sweep_in_memory(requests, *, text, spec, rule, jobs, scheduler, on_result, command) -> Sweep:
    from horseleg_cli.simulation.sweep import run_all

    members: dict[int, Result] = {}

    def take(r) -> None:
        members[r.index] = _member(r.record, MemoryRun(r.record.datasets), text=text, spec=spec, message=r.message,
                                   command=command)
        if on_result is not None:
            on_result(members[r.index])

    got = run_all(requests, jobs=jobs, scheduler=scheduler, on_result=take)
    results = [members[r.index] for r in got]
    return Sweep(results, [_entry(r, rule) for r in results], rule, interrupted=got.interrupted,
                 total=len(requests), text=text, command=command)


def _sweep_to_file(requests, *, text, spec, rule, jobs, scheduler, on_result, command, out: Path, force: bool,
                   compression: str, inputs) -> Sweep:
    """Each run written as it arrives, packed by the worker that made it; only its summary stays."""
    from horseleg_cli import __version__
    from horseleg_cli.analysis.metrics import sweep_table
    from horseleg_cli.io.results import ResultsWriter
    from horseleg_cli.simulation.interrupts import deferred
    from horseleg_cli.simulation.sweep import run_all

    done: dict[int, tuple[Result, dict]] = {}
    with ResultsWriter(out, mechanism_text=text, command=command, software_version=__version__, force=force,
                       compression=compression, inputs=inputs) as writer:

        def take(r) -> None:
            writer.add_run(r.record)
            held = _member(r.record, MemoryRun(r.record.datasets), text=text, spec=spec, message=r.message,
                           command=command)
            result = Result(held.name, held.attrs, PathRun(out, held.name), mechanism_text=text, spec=spec,
                            message=r.message, command=command, file=out)
            done[r.index] = (result, _entry(held, rule))
            if on_result is not None:
                on_result(result)

        got = run_all(requests, jobs=jobs, scheduler=scheduler, on_result=take, compression=compression,
                      keep_records=False)
        with deferred():
            members = [done[k] for k in sorted(done)]
            entries = [e for _, e in members]
            writer.set_sweep_table(sweep_table(entries))
    return Sweep([r for r, _ in members], entries, rule, interrupted=got.interrupted, output=out,
                 total=len(requests), text=text, command=command)
