"""Sweeps: the cartesian product of driver settings and field overrides, one run per combination,
run serially, in local processes (`simulation.pool`), or on a Dask distributed cluster.

Values are level names, numbers in the file's units, or ranges `start:stop:count` (inclusive, like
numpy.linspace). Combinations come in command-line order, the first option varying slowest.

Nothing is materialised before its size is known: a range is a formula, not a list, and the plan is
a sequence that builds each combination's request when asked. So the number of runs is checked
against the budget (`simulation.budget`) before anything is expanded, and a sweep of 10^8 combinations
is refused at once instead of planned for minutes. Every value is checked before any run starts, so
a typo fails at once: each listed value, and the two ends of each range (the schema's numeric
constraints are intervals, so the ends of a range decide for all the values between them).

A stop signal (Ctrl-C, SIGTERM) ends a sweep in every mode: the runs not started are dropped, the
runs in progress come back as "interrupted", and `run_all` reports that it was interrupted, so the
caller still writes every finished run.

Runs that share one model (the same file, overrides and options; only driver settings differ, as in
an L3 sweep) are solved in groups of consecutive runs (up to `GROUP_RUNS`, a sweep cut into at least
`GROUPS_AT_LEAST` groups), each group in one process with one parse, one compile and one workspace
(`core.workspace`: the solvers' buffers and one LU plan; `run_group`). The groups depend on the
sweep alone, never on the mode, so serial, `--jobs N` and Dask give the same bits. Processes and
Dask workers hand their runs back packed (`io.results.pack_run`): written and compressed where
they were computed, so the leader only copies them into the file.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from horseleg_cli.errors import HorselegError, SpecError
from horseleg_cli.model.compile import compile_model
from horseleg_cli.simulation import budget
from horseleg_cli.simulation.interrupts import deferred
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute, resolve_drivers
from horseleg_cli.spec.load import Override, parse_scalar, parse_spec


class _Lazy(Sequence):
    """A sequence whose items are computed when asked for: subclasses give `__len__` and `_item(i)`
    for 0 <= i < len; slices and negative indices are handled here."""

    def _item(self, i: int):
        raise NotImplementedError

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._item(k) for k in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        return self._item(i)


@dataclass(frozen=True)
class LinearRange(_Lazy):
    """`start:stop:count`: the values numpy.linspace(start, stop, count) gives, computed on demand."""

    start: float
    stop: float
    count: int

    def __len__(self) -> int:
        return self.count

    def _item(self, i: int) -> float:
        if i == self.count - 1:
            return float(self.stop) if self.count > 1 else float(self.start)
        step = (self.stop - self.start) / (self.count - 1)
        return float(i * step + self.start)  # linspace's own arithmetic, so the values agree bit for bit

    def ends(self) -> tuple:
        return (self[0], self[-1])


class Values(_Lazy):
    """An axis's values: listed tokens and ranges, in order, without expanding the ranges."""

    def __init__(self, pieces: Sequence):
        self.pieces = tuple(pieces)  # each a 1-tuple (a token or number) or a LinearRange
        self._len = sum(len(p) for p in self.pieces)

    def __len__(self) -> int:
        return self._len

    def _item(self, i: int):
        for piece in self.pieces:
            if i < len(piece):
                return piece[i]
            i -= len(piece)
        raise IndexError(i)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Sequence) or len(other) != len(self):
            return False
        return all(a == b for a, b in zip(self, other, strict=True))

    def __hash__(self) -> int:
        return hash(tuple(self.pieces))

    def __repr__(self) -> str:
        return f"Values({list(self.pieces)!r})"

    def checked_values(self) -> list:
        """What plan() must check: every listed value and the ends of every range."""
        return [v for piece in self.pieces for v in (piece.ends() if isinstance(piece, LinearRange) else piece)]


@dataclass(frozen=True)
class Axis:
    """One swept quantity: a driver (`kind = "driver"`) or a field path (`kind = "set"`)."""

    kind: str
    name: str
    values: Values
    option: str = ""  # the option the user typed, for messages

    def label(self, value) -> str:
        """`name=value`, a number at 12 significant digits: a range's 0.08800000000000001 reads 0.088
        (the run's attributes keep the exact value)."""
        if isinstance(value, float):
            value = f"{value:.12g}"
        return f"{self.name}={value}"


def expand_values(text: str, what: str) -> Values:
    """'min,avg,max' / '0.1,0.2' / '0.1:0.2:5' / mixtures -> tokens (str), numbers and ranges."""
    pieces: list = []
    for token in (t.strip() for t in text.split(",")):
        if not token:
            raise SpecError(what, [("", f"empty value in '{text}'")])
        if token.count(":") == 2:
            try:
                a, b, n = token.split(":")
                start, stop, count = float(a), float(b), int(n)
            except ValueError:
                raise SpecError(what, [("", f"'{token}' is not a range start:stop:count")]) from None
            if count < 1:
                raise SpecError(what, [("", f"'{token}': count must be at least 1")])
            if not (math.isfinite(start) and math.isfinite(stop)):
                raise SpecError(what, [("", f"'{token}': the ends of a range must be finite numbers")])
            pieces.append(LinearRange(start, stop, count))
        else:
            value = parse_scalar(token)
            pieces.append((value if isinstance(value, int | float) and not isinstance(value, bool) else token,))
    return Values(pieces)


def parse_axis(kind: str, text: str, option: str | None = None) -> Axis:
    option = option or ("--driver" if kind == "driver" else "--set")
    example = "L3=min,max" if kind == "driver" else "bodies.crank.length=0.02,0.03"
    if "=" not in text:
        raise SpecError(option, [("", f"'{text}' is not NAME=V1,V2,... (e.g. {example})")])
    name, values = text.split("=", 1)
    if kind == "set":
        name = Override.checked(name, None).path
    return Axis(kind, name.strip(), expand_values(values, option), option)


class SweepPlan(_Lazy):
    """The runs of a sweep, in order; each request is built when it is asked for."""

    def __init__(self, text: str, file: str, axes: Sequence[Axis], options: RunOptions):
        self.text, self.file, self.axes, self.options = text, file, tuple(axes), options
        self._len = math.prod(len(a.values) for a in self.axes)

    def __len__(self) -> int:
        return self._len

    def combination(self, index: int) -> tuple[tuple[Axis, Any], ...]:
        """Mixed-radix digits of `index`, the last axis varying fastest."""
        picks = []
        for a in reversed(self.axes):
            index, digit = divmod(index, len(a.values))
            picks.append((a, a.values[digit]))
        return tuple(reversed(picks))

    def _item(self, index: int) -> RunRequest:
        combo = self.combination(index)
        label = ",".join(a.label(v) for a, v in combo) or "base"
        overrides = tuple(Override(a.name, v) for a, v in combo if a.kind == "set")
        driver_settings = tuple((a.name, str(v)) for a, v in combo if a.kind == "driver")
        return RunRequest(self.text, self.file, index, label, self.options, overrides, driver_settings)

    def __iter__(self) -> Iterator[RunRequest]:
        return (self[i] for i in range(self._len))


def plan(text: str, file: str, axes: Sequence[Axis], options: RunOptions) -> SweepPlan:
    """The sweep's runs, after checking its size against the budget and every value it names."""
    n_runs = math.prod(len(a.values) for a in axes)
    budget.check_runs(n_runs)
    base = parse_spec(text, file)
    budget.check_bodies(len(base.spec.bodies), file)
    model = compile_model(base)
    for a in axes:  # every driver value must be a level or a number
        if a.kind == "driver":
            for v in a.values.checked_values():
                resolve_drivers(model, ((a.name, str(v)),), option=a.option)
    for a in axes:  # every override value must give a valid file
        if a.kind == "set":
            for v in a.values.checked_values():
                parse_spec(text, file, [Override(a.name, v)])
    return SweepPlan(text, file, axes, options)


@dataclass
class SweepResult:
    index: int
    record: object  # io.results.RunRecord
    status: str
    message: str


def without_samples(request: RunRequest, status: str, message: str) -> SweepResult:
    """The record of a combination that produced no samples (refused, died, interrupted early)."""
    from horseleg_cli.io.results import RunRecord, run_name

    attrs = {"analysis": request.options.analysis or "", "status": status, "message": message, "samples": 0}
    attrs["parameters"] = {**dict(request.drivers), **{o.path: o.value for o in request.overrides}}
    return SweepResult(request.index, RunRecord(run_name(request.index, request.label), attrs, {}), status, message)


GROUP_RUNS = 16  # consecutive runs of one model solved together in one process, at most ...
GROUPS_AT_LEAST = 8  # ... and a sweep cut into at least this many groups, so that processes stay busy


def group_size(n_runs: int) -> int:
    """Runs per group: a function of the sweep's size only (never of --jobs), so that every mode
    solves the same groups and gives the same bits."""
    return max(1, min(GROUP_RUNS, n_runs // GROUPS_AT_LEAST))


@dataclass(frozen=True)
class RunGroup:
    """Consecutive runs of a sweep that share one model: the same text, file, overrides and options."""

    requests: tuple[RunRequest, ...]


def grouped(requests: Iterable[RunRequest], size: int) -> Iterator[RunGroup]:
    """The runs in order, in groups of up to `size` consecutive runs that share a model."""
    group: list[RunRequest] = []
    for request in requests:
        if group and (len(group) >= size or not _same_model(group[0], request)):
            yield RunGroup(tuple(group))
            group = []
        group.append(request)
    if group:
        yield RunGroup(tuple(group))


def _same_model(a: RunRequest, b: RunRequest) -> bool:
    return (a.text, a.file, a.overrides, a.options) == (b.text, b.file, b.overrides, b.options)


def run_group(group: RunGroup, compression: str | None = None,
              progress: Callable[[int, int], None] | None = None) -> Iterator[SweepResult]:
    """The group's results in order, each as soon as it is done: one parse and compile for all, one
    model and one workspace (so one LU plan), made by the group's first run and dropped with the
    group. `compression`: hand the records back packed (`io.results.pack_run`). A stop signal ends
    the run in progress as "interrupted" (with its samples when it came inside the time loop) and
    the group with it."""
    workspace = None
    for request in group.requests:  # a failure of one run becomes its status, never the sweep's
        try:
            try:
                outcome = execute(request, progress=progress, workspace=workspace)
            except HorselegError as exc:
                result = without_samples(request, "error", str(exc).replace("\n", "; "))
            else:
                workspace = outcome.workspace
                record = outcome.record
                if compression is not None:
                    from horseleg_cli.io.results import pack_run

                    record = pack_run(record, compression)
                result = SweepResult(request.index, record, outcome.status, outcome.message)
        except KeyboardInterrupt:  # outside the time loop (parsing, assembling, datasets, packing)
            yield without_samples(request, "interrupted", "interrupted before its first sample")
            return
        yield result
        if result.status == "interrupted":
            return


def _group_job(compression: str | None):
    return functools.partial(run_group, compression=compression)


def lost_runs(group: RunGroup, received: int, status: str, message: str) -> list[SweepResult]:
    """The records of a group's runs that did not come back: a stopped group's run in progress
    (those after it were never started, and are dropped), or every run a dead worker held."""
    rest = group.requests[received:]
    if status == "interrupted":
        return [without_samples(rest[0], status, message)] if rest else []
    return [without_samples(r, status, message) for r in rest]


STOP_POLL_SECONDS = 0.25  # how often a Dask task asks whether the sweep was stopped


def run_group_on_dask(group: RunGroup, limits: budget.Budget, stop_event: str,
                      compression: str | None) -> list[SweepResult]:
    """`run_group` in a Dask worker: under the leader's budget, and stopping (with its samples so far)
    when the leader sets the distributed Event `stop_event`. A task that starts after the stop comes
    back "cancelled" at once."""
    import time

    from distributed import Event

    budget.use(limits)
    stop = Event(stop_event)
    if stop.is_set():
        return [without_samples(group.requests[0], "cancelled", "the sweep was stopped before this run started")]
    last = [time.monotonic()]

    def progress(done: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] > STOP_POLL_SECONDS:
            last[0] = now
            if stop.is_set():
                raise KeyboardInterrupt  # the time loop ends the run as "interrupted", samples kept

    results = []
    for result in run_group(group, compression, progress):
        results.append(result)
        if stop.is_set():
            break
    return results


class SweepResults(list):
    """The results in run order; `interrupted` says a stop signal ended the sweep early (then only
    the runs that started are in the list)."""

    interrupted: bool = False


def run_all(
    requests: Sequence[RunRequest],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    on_result: Callable[[SweepResult], None] | None = None,
    compression: str | None = None,
    keep_records: bool = True,
) -> SweepResults:
    """Run every request; `on_result` sees each result as it arrives (any order). With `compression`
    (io.results.COMPRESSIONS) worker processes and Dask hand their records back packed, compressed
    for the results file. Without `keep_records` the results returned hold no records (the caller
    took them in `on_result`), so a long sweep's memory does not grow with its runs."""
    got: dict[int, SweepResult] = {}

    def take(r: SweepResult) -> None:
        with deferred():  # a run is written whole or not at all
            if on_result is not None:
                on_result(r)
            got[r.index] = r if keep_records else SweepResult(r.index, None, r.status, r.message)

    groups = grouped(requests, group_size(len(requests)))
    if scheduler:
        interrupted = _run_dask(groups, scheduler, take, compression)
    elif jobs > 1 and len(requests) > 1:
        from horseleg_cli.simulation.pool import run_pool

        interrupted = run_pool(groups, jobs=min(jobs, len(requests)), job=_group_job(compression), lost=lost_runs,
                               take=take)
    else:
        interrupted = _run_serial(groups, take)
    results = SweepResults(got[k] for k in sorted(got))
    results.interrupted = interrupted
    return results


def _run_serial(groups: Iterable[RunGroup], take: Callable[[SweepResult], None]) -> bool:
    try:
        for group in groups:
            for result in run_group(group):
                take(result)
                if result.status == "interrupted":  # Ctrl-C inside a run ends it, and the sweep
                    return True
    except KeyboardInterrupt:  # between runs: the last one is written
        return True
    return False


def _run_dask(groups: Iterable[RunGroup], scheduler: str, take: Callable[[SweepResult], None],
              compression: str | None) -> bool:
    """Submit the runs to a Dask distributed scheduler, a bounded window at a time. On a stop
    signal a distributed Event tells the running tasks to stop (they come back "interrupted" with
    their samples within `STOP_POLL_SECONDS`); the queued ones come back "cancelled" and are dropped.
    What has not come back after `pool.GRACE_SECONDS` is cancelled and recorded without samples."""
    import uuid

    from horseleg_cli.simulation.cluster import connect
    from horseleg_cli.simulation.pool import GRACE_SECONDS

    client = connect(scheduler)  # refuses a bad address, or a missing Dask, before anything is imported from it
    from distributed import Event
    from distributed import as_completed as dask_completed
    from distributed import wait as dask_wait
    limits = budget.current()
    stop_name = f"horseleg-stop-{uuid.uuid4().hex}"
    window = max(2, 2 * sum(client.nthreads().values()))
    todo = iter(groups)
    running: dict[Any, RunGroup] = {}

    def settle(future) -> None:
        group = running.pop(future)
        if future.status == "finished":
            for result in future.result():
                if result.status != "cancelled":
                    take(result)
        else:
            for result in lost_runs(group, 0, "error", f"the Dask task failed: {future.exception()}"):
                take(result)

    try:
        completed = dask_completed()

        def submit() -> None:
            group = next(todo, None)
            if group is not None:
                future = client.submit(run_group_on_dask, group, limits, stop_name, compression, pure=False)
                running[future] = group
                completed.add(future)

        for _ in range(window):
            submit()
        try:
            for future in completed:
                with deferred():
                    settle(future)
                    submit()
        except KeyboardInterrupt:
            with deferred():
                Event(stop_name, client=client).set()
                try:
                    dask_wait(list(running), timeout=GRACE_SECONDS)
                except TimeoutError:
                    pass
                for future in [f for f in running if f.done()]:
                    settle(future)
                client.cancel(list(running), force=True)
                for group in running.values():
                    for result in lost_runs(group, 0, "interrupted", "stopped on the Dask cluster without its samples"):
                        take(result)
                running.clear()
            return True
        return False
    finally:
        with deferred():
            client.close(timeout=1)
