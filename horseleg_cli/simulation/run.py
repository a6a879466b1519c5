"""One run, from a loaded spec to a results record: the work shared by `simulate`, `sweep` and the
Dask workers. It never prints and never touches files (the CLI writes the record).

A run is described by `RunRequest` (picklable, so a worker process can take it) and produces a
`RunOutcome`: the HDF5 record (`io.results.RunRecord`), the trajectory, and the status.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from horseleg_cli.core import constraints as C
from horseleg_cli.core import dynamics as D
from horseleg_cli.core import kinematics as K
from horseleg_cli.core import reactions as R
from horseleg_cli.core.data import Trajectory
from horseleg_cli.core.diagnostics import singular_pose
from horseleg_cli.core.forces import energies
from horseleg_cli.core.workspace import Workspace, workspace_for
from horseleg_cli.errors import HorselegError, ModelError, NumericalError, RunInterrupted, SpecError
from horseleg_cli.io.results import RunRecord, run_name
from horseleg_cli.model.compile import Model, compile_model
from horseleg_cli.spec.load import LoadedSpec, Override, parse_spec, suggest
from horseleg_cli.spec.settings import RunOptions

__all__ = ["RunOptions", "RunOutcome", "RunRequest", "assemble", "datasets", "execute", "period_of",
           "resolve_drivers", "RunDatasets", "solve_alike", "solve_together", "stored"]


@dataclass(frozen=True)
class RunRequest:
    """Everything a worker needs: the mechanism text (not a path), overrides, driver settings."""

    text: str
    file: str
    index: int
    label: str
    options: RunOptions = RunOptions()
    overrides: tuple[Override, ...] = ()
    drivers: tuple[tuple[str, str], ...] = ()  # (driver name, level name or number in file units)


@dataclass
class RunOutcome:
    """A run's record, trajectory and status, with the model and the workspace it was solved in (a
    caller that runs more of the same model passes both on: `execute(..., workspace=outcome.workspace)`)."""

    record: RunRecord
    trajectory: Trajectory
    model: Model
    status: str
    message: str = ""
    details: list[str] = field(default_factory=list)
    exit_code: int = 0
    workspace: Workspace | None = None


def period_of(model: Model, functions) -> float | None:
    """The crank period T of the first rotational driver (2 pi / |rate|, or the period of a harmonic
    or periodic-table motion); None without one."""
    for d in model.drivers:
        if d.kind == "rotational":
            return functions.cycle_period(d.column)[0]
    return None


def resolve_drivers(model: Model, settings: tuple[tuple[str, str], ...], option: str = "--driver"):
    """Apply `--driver NAME=VALUE` settings: a level name or a number in the file's units.
    Returns (functions, attrs). The one check of such settings: `sweep` runs it on every value
    before anything starts; `option` is the flag the user typed, for messages."""
    functions = model.functions
    attrs: dict[str, Any] = {}
    names = [d.name for d in model.drivers]
    for name, value in settings:
        if name not in names:
            raise SpecError(
                option,
                [("", f"no driver named '{name}'{suggest(name, names)}; drivers: {', '.join(names) or 'none'}")],
            )
        d = model.driver(name)
        scale = model.units.angle if d.kind == "rotational" else model.units.length
        if value in d.levels:
            si, level = d.levels[value], value
        else:
            try:
                si, level = float(value) * scale, None
            except ValueError:
                allowed = ", ".join(d.levels) if d.levels else "none declared"
                raise SpecError(
                    option,
                    [
                        (
                            "",
                            f"driver '{name}': '{value}' is neither a number nor a level{suggest(value, d.levels)}; "
                            f"levels: {allowed}; or give a number in the file's units",
                        )
                    ],
                ) from None
            if not math.isfinite(si):
                raise SpecError(option, [("", f"driver '{name}': '{value}' is not a finite number")])
            if d.kind == "distance" and not si > 0:
                raise SpecError(option, [("", f"driver '{name}': '{value}' is not a length; a distance driver "
                                              "holds its two points a positive distance apart")])
        functions = functions.with_constant(d.column, si)
        attrs[name] = si
        attrs[f"{name}_level"] = level if level is not None else ""
    for d in model.drivers:  # every driver held at a declared level says which
        if d.name not in attrs and d.default_level is not None:
            attrs[d.name] = d.levels[d.default_level]
            attrs[f"{d.name}_level"] = d.default_level
    return functions, attrs


def execute(request: RunRequest, progress: Callable[[int, int], None] | None = None,
            loaded: LoadedSpec | None = None, model: Model | None = None,
            sink: Callable[[dict], None] | None = None, workspace: Workspace | None = None,
            solved: Trajectory | NumericalError | None = None, keep_stopped: bool = True,
            lazy: bool = False) -> RunOutcome:
    """Run one request. Numerical failures come back as an outcome with a status (and the samples
    computed before the failure, possibly none); spec and model errors raise. A stop signal
    (KeyboardInterrupt) ends the run with status "interrupted" and the samples so far, for a caller
    that keeps them (`simulate`, `sweep`, `check`); with `keep_stopped` False it propagates as
    KeyboardInterrupt instead, for a caller that has no use for part of a run and must stop itself
    (a fit's candidate, a cycle of `classify` or of `validate`). The request's text is
    parsed and compiled here unless the caller has done it: `loaded` is that text already parsed with
    its overrides (`fit` validates a copy of the parsed data per candidate rather than reading the
    YAML again), `model` the compiled model, `workspace` the model's workspace (`core.workspace`; its
    model is then the run's). The runs of a sweep group share one model and one workspace, and with
    it its LU plan; without a workspace the run makes its own (`outcome.workspace`), so that its bits
    depend on nothing that ran before it.

    The time grid is solved `SEGMENT` samples at a time (`_segments`), and each segment's datasets
    are made as soon as it is solved. With `sink`, they are handed to it, in order (a writer appends
    them: `io.results.RunStream`), and only the last samples are kept: the outcome's trajectory and
    record then hold the tail of the run that its metrics read (one crank period and a few samples),
    with the largest constraint violation of the whole run folded into the tail's first sample, so the
    metrics, `constraint_violation_max` included, are the whole run's. A run's numbers do not depend
    on whether it is streamed: the segments are the same. `solved`: the run's whole trajectory (or
    the error it stopped with) solved already, with the runs of its sweep group (`solve_together`)."""
    if model is None and workspace is not None:
        model = workspace.model
    if model is None:
        model = compile_model(loaded or parse_spec(request.text, request.file, request.overrides))
    ws = workspace_for(model, workspace)
    grid = _grid(model, request)
    functions, driver_attrs, opts, analysis = grid.functions, grid.driver_attrs, grid.options, grid.analysis
    period, t_end, dt, times, merged = grid.period, grid.t_end, grid.dt, grid.times, grid.merged
    settings = D.DynamicSettings(integrator=merged.integrator, alpha=merged.alpha, beta=merged.beta,
                                 rtol=merged.rtol, atol=merged.atol, linear_solver=merged.linear_solver)
    gravity = merged.gravity
    method = {"newton": "batched"}.get(merged.kinematics, merged.kinematics)
    status, message, details, code = "ok", "", [], 0
    out = _Output(sink, _tail_rows(period, dt))
    if solved is not None:
        pieces = _solved(solved, progress)
    else:
        pieces = _segments(model, ws, request.file, analysis, times, functions, settings, progress, method)
    with _quiet_numerics():
        try:
            try:
                for piece in pieces:
                    out.add(piece, {} if lazy else stored(datasets(model, piece, gravity), opts.store))
            except KeyboardInterrupt:  # between two segments: the run stops after the samples handed on
                t_stop = times[min(out.samples, len(times) - 1)]
                raise RunInterrupted(f"interrupted at t = {t_stop:.6g} s", partial=Trajectory.empty(model)) from None
        except (NumericalError, RunInterrupted) as exc:
            if isinstance(exc, RunInterrupted) and not keep_stopped:
                raise KeyboardInterrupt from None
            piece = exc.partial if exc.partial is not None else Trajectory.empty(model)
            if analysis in ("inverse", "dynamic") and piece.lam is None:
                piece.lam = D.inverse_dynamics(model, ws, piece, gravity)
            if len(piece) or not out.samples:
                out.add(piece, {} if lazy else stored(datasets(model, piece, gravity), opts.store))
            status, message, details = exc.status, exc.message, list(exc.details)
            code = int(exc.exit_code)
    attrs: dict[str, Any] = {
        "analysis": analysis,
        "status": status,
        "dt": dt,
        "t_end": t_end,
        "mechanism": model.name,
        "samples": out.samples,
        "message": message,
        "period": period if period is not None else float("nan"),
        "end_effector": model.end_effector or "",
        "reference_point": model.reference_point or "",
        "total_mass": model.total_mass,
        "mobility": model.mobility,
    }
    if analysis == "dynamic":
        attrs.update(integrator=settings.integrator, alpha=settings.alpha, beta=settings.beta_value)
        if settings.integrator not in D.FIXED_STEP:
            attrs.update(rtol=settings.rtol, atol=settings.atol)
    else:
        attrs["kinematics"] = K.kinematic_method(model, ws, merged.kinematics)[0]
    attrs["store"] = opts.store
    attrs.update(driver_attrs)
    attrs["driver_names"] = [d.name for d in model.drivers]
    attrs["parameters"] = {**driver_attrs, **{o.path: o.value for o in request.overrides}}
    attrs.update({f"option.{k}": v for k, v in opts.given().items()})
    if request.overrides:
        attrs["overrides"] = {o.path: o.value for o in request.overrides}
    trajectory = out.trajectory()
    data = RunDatasets(model, trajectory, gravity, opts.store) if lazy and sink is None else out.datasets()
    record = RunRecord(run_name(request.index, request.label), attrs, data)
    return RunOutcome(record, trajectory, model, status, message, details, code, ws)


@dataclass(frozen=True)
class _Grid:
    """What a request asks of its model: driver functions, options, settings, analysis, time grid."""

    functions: Any
    driver_attrs: dict
    options: RunOptions
    merged: Any  # spec.settings.Settings: the file's settings with the request's on top
    analysis: str
    period: float | None
    t_end: float
    dt: float
    times: np.ndarray


def _grid(model: Model, request: RunRequest) -> _Grid:
    functions, driver_attrs = resolve_drivers(model, request.drivers)
    opts = request.options.validate()
    merged = model.analysis.merged(opts)  # the file's settings with the request's on top (spec.settings)
    period = period_of(model, functions)
    t_end = _first(merged.t_end, period, 1.0)
    dt = merged.dt
    from horseleg_cli.simulation.budget import check_run  # refuse a run over budget before its grid exists

    check_run(model, t_end, dt)
    return _Grid(functions, driver_attrs, opts, merged, merged.analysis, period, t_end, dt, K.time_grid(t_end, dt))


def solve_together(requests: Sequence[RunRequest]
                   ) -> tuple[dict[int, Trajectory | NumericalError], dict[tuple, Workspace]]:
    """The kinematic solves of a sweep group's runs in one vectorised call (`solve_alike`), each
    request's model compiled once per distinct set of overrides. Returns ({request index: its
    trajectory, or the error it stops with}, {overrides: the workspace of their model}, which the
    group's runs go on with). A run left out (another grid, solver or decomposition, a failure
    before its first sample, an error of its request) is solved by `execute` alone, which then
    reports what went wrong."""
    workspaces: dict[tuple, Workspace] = {}
    runs = []
    for request in requests:
        key = request.overrides
        try:
            if key not in workspaces:
                workspaces[key] = Workspace(compile_model(parse_spec(request.text, request.file, key)))
        except HorselegError:  # this run's own failure, which it reports alone
            continue
        runs.append((request, workspaces[key]))
    solved = solve_alike(runs)
    return {req.index: r for (req, _), r in zip(runs, solved, strict=True) if r is not None}, workspaces


def solve_alike(runs: Sequence[tuple[RunRequest, Workspace]]) -> list[Trajectory | NumericalError | None]:
    """The kinematic solves of several runs, each a request with its model's workspace, in one
    closed-form call (`constructive.solve_runs`): the runs whose kinematic or inverse analysis the
    closed-form solver takes, with one decomposition (the same steps and branches: models of one
    topology with other lengths, or one model with other driver settings; the first such run
    decides), over one time grid of at most `SEGMENT` samples, each from its model's assembly and
    its drivers' continuation to t = 0 (in closed form: `start_angles`). The runs of a sweep group
    and the candidates of a fit's generation are solved so. Per run its trajectory, the error it
    stops with, or None: left out, for `execute` to solve alone (and to report what went wrong)."""
    from horseleg_cli.core.constructive import solve_runs, start_angles

    chosen, grids, starts, assembled = [], [], [], {}
    with _quiet_numerics():
        for k, (request, ws) in enumerate(runs):
            try:
                model, d = ws.model, ws.decomposition
                grid = _grid(model, request)
                if (grid.analysis == "dynamic" or len(grid.times) > SEGMENT
                        or K.kinematic_method(model, ws, grid.merged.kinematics)[0] != "constructive"
                        or not d.decomposable or (grids and not _alike(d, grid, chosen[0][1].decomposition, grids[0]))):
                    continue
                if id(ws) not in assembled:  # the file's own check: it assembles, and not at a toggle
                    assembled[id(ws)] = assemble(model, request.file, workspace=ws)
                # the body angles at t = 0, continued from the reference pose in the steps Newton's
                # continuation takes, in closed form (None: within one step, so within half a turn)
                a0 = start_angles(d, [model], grid.functions.evaluate(float(grid.times[0]))[0][0])
            except HorselegError:  # this run's own failure, which it reports alone
                continue
            chosen.append((k, ws))
            grids.append(grid)
            starts.append(np.zeros(d.n_bodies) if a0 is None else a0[0])
        out: list[Trajectory | NumericalError | None] = [None] * len(runs)
        if len(chosen) < 2:
            return out
        first = chosen[0][1]
        gravity = np.array([g.merged.gravity for g in grids]) if grids[0].analysis == "inverse" else None
        results = solve_runs(first.decomposition, [ws.model for _, ws in chosen], grids[0].times,
                             [g.functions for g in grids], angles=np.stack(starts), gravity=gravity,
                             workspaces=[ws for _, ws in chosen])
    for (k, _), r in zip(chosen, results, strict=True):
        out[k] = r
    return out


def _alike(d, grid: _Grid, d0, grid0: _Grid) -> bool:
    """Two runs one call solves: one structure and the same steps and branches, one analysis and
    one time grid."""
    return (d.key == d0.key and d.steps == d0.steps and grid.analysis == grid0.analysis
            and np.array_equal(grid.times, grid0.times))


def _solved(result: Trajectory | NumericalError, progress):
    """A run solved beforehand as the one piece `_segments` would give (the progress callback told
    once it is handed on: a stop signal it raises ends the run there)."""
    if isinstance(result, NumericalError):
        raise result
    yield result
    if progress is not None:
        progress(len(result), len(result))


def stored(data: dict, store: str) -> dict:
    """The datasets a run keeps under `store` (`STORES`)."""
    if store == "all":
        return data
    return {k: v for k, v in data.items()
            if not (k.startswith("bodies/") and k.endswith(("/qd", "/qdd")))
            and not (k.startswith("joints/") and k.endswith(("/reaction", "/reaction_moment")))}


def assemble(model: Model, file: str, validating: bool = False, workspace: Workspace | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """The assembly at the reference pose, (q, driver values). Newton cannot start from a toggle, so
    a reference pose where the Jacobian is singular is a lock-up naming its joints (LockupError), not
    a failed assembly; other failures name the file (the core does not know files). `validating`
    (validate): an assembled pose that is singular is such a lock-up too, and the message names
    the file. `workspace`: the model's (None: one for this call)."""
    singular = None
    try:
        q, f = K.assemble_reference(model, workspace)
    except ModelError as exc:
        singular = singular_pose(model, model.q_ref, C.driver_values(model, model.q_ref[None])[0],
                                 "at the reference pose")
        if singular is None:
            exc.message = f"{file}: {exc.message}"
            raise
    else:
        if validating and model.mobility_after_drivers == 0:
            singular = singular_pose(model, q, f, "at the reference pose")
    if singular is not None:
        if validating:
            singular.message = f"{file}: {singular.message}"
        raise singular from None
    return q, f


SEGMENT = 8192  # samples solved (and turned into datasets) at a time; a run of at most this many is one piece


def _segments(model: Model, ws: Workspace, file: str, analysis: str, times, functions, settings, progress,
              method: str = "auto"):
    """The run's samples in consecutive pieces (Trajectory objects, no sample twice): the grid cut
    into segments of `SEGMENT` samples sharing their end samples, each solved from where the one
    before ended (the last pose, or the last state of a fixed-step integration, which then continues
    exactly as it would have). Adaptive integrators run in one piece. A stop raises as `_run` does,
    its `partial` holding only the samples after the ones already yielded."""
    N = len(times)
    whole = analysis == "dynamic" and settings.integrator not in D.FIXED_STEP
    bounds = [0, N - 1] if whole or N <= SEGMENT else [*range(0, N - 1, SEGMENT - 1), N - 1]
    state = None
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        seg = times[a : b + 1]
        step = None if progress is None else (lambda done, total, a=a: progress(a + done, N))
        try:
            traj = _run(model, ws, file, analysis, seg, functions, settings, step, state, method)
        except (NumericalError, RunInterrupted) as exc:
            if k and exc.partial is not None:
                exc.partial = exc.partial.part(1)
            raise
        yield traj if k == 0 else traj.part(1)
        state = (traj.q[-1].copy(), traj.qd[-1].copy())


def _tail_rows(period: float | None, dt: float) -> int:
    """Samples a streamed run keeps: one crank period and a margin (the metrics' window)."""
    if period is None or not math.isfinite(period) or not dt > 0:
        return 8
    return int(math.ceil(period / dt)) + 8


class _Output:
    """Where a run's pieces go: concatenated (no sink), or handed to `sink` with a tail kept."""

    def __init__(self, sink, tail: int):
        self.sink, self.tail = sink, tail
        self.samples = 0
        self._pieces: list[tuple[Trajectory, dict]] = []
        self._violation = -math.inf  # of the samples dropped from the tail

    def add(self, piece: Trajectory, data: dict) -> None:
        self.samples += len(piece)
        if self.sink is None:
            self._pieces.append((piece, data))
            return
        from horseleg_cli.simulation.interrupts import deferred

        with deferred():  # a piece is handed on whole
            self.sink(data)
        self._pieces.append((piece, data))
        while len(self._pieces) > 1 and sum(len(p) for p, _ in self._pieces[1:]) >= self.tail:
            _, dropped = self._pieces.pop(0)
            v = dropped.get("constraint_violation")
            if v is not None and len(v[0]):
                self._violation = max(self._violation, float(np.max(v[0])))

    def _kept(self) -> tuple[int, list[tuple[Trajectory, dict]]]:
        if self.sink is None:
            return 0, self._pieces
        n = sum(len(p) for p, _ in self._pieces)
        return max(0, n - self.tail), self._pieces

    def datasets(self) -> dict:
        cut, pieces = self._kept()
        if not pieces:
            return {}
        out, violation = {}, self._violation
        for path, (_, unit) in pieces[0][1].items():
            arrays = [d[path][0] for _, d in pieces]
            whole = arrays[0] if len(arrays) == 1 else np.concatenate(arrays)
            out[path] = (whole[cut:], unit)
            if path == "constraint_violation" and cut:  # the samples before the tail, in its first piece
                violation = max(violation, float(np.max(whole[:cut])))
        v = out.get("constraint_violation")
        if v is not None and len(v[0]) and violation > -math.inf:
            arr = v[0].copy()
            arr[0] = max(arr[0], violation)  # the whole run's largest violation is in the tail
            out["constraint_violation"] = (arr, v[1])
        return out

    def trajectory(self) -> Trajectory:
        cut, pieces = self._kept()
        if len(pieces) == 1 and not cut:
            return pieces[0][0]
        return Trajectory.joined([p for p, _ in pieces]).part(cut)


def _run(model: Model, ws: Workspace, file: str, analysis: str, times, functions, settings, progress,
         state: tuple[np.ndarray, np.ndarray] | None = None, method: str = "auto") -> Trajectory:
    """Assemble, move the drivers to t = 0, and integrate or solve the time loop; from `state`
    (q, qd at times[0]) instead, when given: a later segment of the run. `method`: the kinematic
    solver (`kinematics.solve_kinematics`)."""
    if state is not None:
        q0, qd0 = state
        if analysis == "dynamic":
            return D.forward_dynamics(model, ws, times, q0, qd0, model.analysis.gravity, settings, functions, progress)
        gravity = model.analysis.gravity if analysis == "inverse" else None
        return K.solve_kinematics(model, ws, times, functions, progress=progress, q_start=q0, gravity=gravity,
                                  method=method)
    assembled = assemble(model, file, workspace=ws)
    t0 = float(times[0])
    try:
        q0 = K.initial_position(model, ws, functions, t0, assembled=assembled)
    except NumericalError as exc:
        raise NumericalError(
            f"the drivers cannot reach their values at t = 0 from the reference pose "
            f"({K.describe_drivers(model, functions.evaluate(t0)[0][0])}): {exc.message}",
            status="unreachable", details=exc.details) from None
    if analysis == "dynamic":
        qd0 = D.project_velocities(model, ws, q0, model.qd_init, functions, t0, model.qd_init_given)
        return D.forward_dynamics(model, ws, times, q0, qd0, model.analysis.gravity, settings, functions, progress)
    gravity = model.analysis.gravity if analysis == "inverse" else None  # the multipliers too
    return K.solve_kinematics(model, ws, times, functions, progress=progress, q_start=q0, gravity=gravity,
                              method=method)


@contextmanager
def _quiet_numerics():
    """The run reports its own failures (lock-up, divergence) by status; the floating-point and
    LAPACK warnings that lead up to them are not for the user (scipy's LinAlgWarning is a
    RuntimeWarning; naming it would import scipy.linalg, 0.25 s)."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def _first(*values):
    """The first value that is given (not None); 0 is a value, not a default."""
    return next(v for v in values if v is not None)


# ---------------------------------------------------------------------------------- datasets
Q_UNITS = "m, m, rad"


def datasets(model: Model, traj: Trajectory, gravity) -> dict[str, tuple[np.ndarray, str | None]]:
    """The /runs/<run>/ datasets of docs/results-format.md for a trajectory, in the order a results
    file lists them."""
    return dict(RunDatasets(model, traj, gravity))


class RunDatasets(Mapping):
    """A run's datasets (path -> (array, unit)), each family of them (`GROUPS`: the bodies, the
    points, the drivers, ...) made when one of its paths is first read. A fit's candidate reads a
    few datasets of its runs (a foot's path, a driver's effort): it makes those and no others.
    `store` leaves out what a run stored that way would not hold (`stored`)."""

    GROUPS = ("time", "bodies", "points", "drivers", "joints", "energy", "violations")

    def __init__(self, model: Model, traj: Trajectory, gravity, store: str = "all"):
        self.model, self.traj, self.gravity, self.store = model, traj, gravity, store
        self._made: dict[str, dict] = {}
        self._state = None

    @staticmethod
    def group_of(path: str) -> str | None:
        """The family a path belongs to; a point's datasets are a family of their own."""
        head = path.split("/", 1)[0]
        if head == "points":
            return "/".join(path.split("/")[:2])
        if head in ("bodies", "drivers", "joints", "energy", "time"):
            return head
        return "violations" if path in ("constraint_violation", "angle_violation", "velocity_violation") else None

    def group(self, name: str) -> dict:
        if name not in self._made:
            if name.startswith("points/"):
                self._keep_points([name.split("/", 1)[1]], self._state)
            else:
                self._made[name] = stored(getattr(self, f"_{name}")(), self.store)
        return self._made[name]

    def _keep_points(self, names: Sequence[str], state) -> None:
        for p, made in self._points(names, state).items():
            self._made[f"points/{p}"] = stored(made, self.store)

    def _names(self):
        for name in self.GROUPS:
            if name != "points":
                yield name
                continue
            missing = [p for p in self.model.point_names if f"points/{p}" not in self._made]
            if missing:  # every point at once, from the one pose evaluation
                self._keep_points(missing, self.state)
            yield from (f"points/{p}" for p in self.model.point_names)

    def __getitem__(self, path: str):
        name = self.group_of(path)
        if name is None or (name.startswith("points/") and name[7:] not in self.model.point_names):
            raise KeyError(path)
        return self.group(name)[path]

    def __contains__(self, path) -> bool:
        try:
            self[path]
        except KeyError:
            return False
        return True

    def __iter__(self):
        for name in self._names():
            yield from self.group(name)

    def __len__(self) -> int:
        return sum(len(self.group(name)) for name in self._names())

    @property
    def state(self):
        """One evaluation of the samples' pose, rates and drivers, which every family but the
        bodies' reads."""
        if self._state is None:
            t = self.traj
            self._state = C.state(self.model, t.q, t.qd, t.f, t.fd, t.fdd)
        return self._state

    def _time(self) -> dict:
        return {"time": (self.traj.time, "s")}

    def _bodies(self) -> dict:
        model, traj = self.model, self.traj
        N, nb = len(traj), model.n_bodies
        q3, qd3, qdd3 = (a.reshape(N, nb, 3) for a in (traj.q, traj.qd, traj.qdd))
        out = {}
        for i, b in enumerate(model.body_names):
            out[f"bodies/{b}/q"] = (q3[:, i], "m, m, rad")
            out[f"bodies/{b}/qd"] = (qd3[:, i], "m/s, m/s, rad/s")
            out[f"bodies/{b}/qdd"] = (qdd3[:, i], "m/s^2, m/s^2, rad/s^2")
        return out

    def _points(self, names: Sequence[str], state) -> dict[str, dict]:
        """Each point's positions, velocities and accelerations; without `state` from their bodies'
        alone."""
        model, traj = self.model, self.traj
        k = [model.point_index(p) for p in names]
        pos, vel, acc = C.point_kinematics(model, traj.q, traj.qd, traj.qdd, model.point_body[k],
                                           model.point_local[k], state)
        return {p: {f"points/{p}/position": (pos[:, k], "m"), f"points/{p}/velocity": (vel[:, k], "m/s"),
                    f"points/{p}/acceleration": (acc[:, k], "m/s^2")} for k, p in enumerate(names)}

    def _drivers(self) -> dict:
        model, traj = self.model, self.traj
        values = C.driver_values(model, traj.q, self.state)
        if traj.lam is not None:
            effort, power = R.driver_efforts(model, traj.q, traj.qd, traj.lam, traj.f, self.state)
        out = {}
        for d in model.drivers:
            out[f"drivers/{d.name}/value"] = (values[:, d.column], d.unit)
            out[f"drivers/{d.name}/target"] = (traj.f[:, d.column], d.unit)
            if traj.lam is not None:
                out[f"drivers/{d.name}/effort"] = (effort[:, d.column], "N m" if d.kind == "rotational" else "N")
                out[f"drivers/{d.name}/power"] = (power[:, d.column], "W")
        return out

    def _joints(self) -> dict:
        model, traj = self.model, self.traj
        coordinates = C.joint_coordinates(model, traj.q, self.state)
        reactions = R.joint_reactions(model, traj.q, traj.lam, self.state) if traj.lam is not None else {}
        out = {}
        for name in model.joint_names:  # a joint's datasets together
            for key, values in coordinates.get(name, {}).items():
                out[f"joints/{name}/{key}"] = (values, "rad" if key == "angle" else "m")
            parts = reactions.get(name, {})
            if "reaction" in parts:
                out[f"joints/{name}/reaction"] = (parts["reaction"], "N")
            if "reaction_moment" in parts:
                out[f"joints/{name}/reaction_moment"] = (parts["reaction_moment"], "N m")
        return out

    def _energy(self) -> dict:
        T, V = energies(self.model, self.traj.q, self.traj.qd, self.gravity, self.state)
        return {"energy/kinetic": (T, "J"), "energy/potential": (V, "J")}

    def _violations(self) -> dict:
        model, traj = self.model, self.traj
        pos_v, ang_v = C.violations(model, traj.q, traj.f, self.state)
        if len(traj) and model.n_rows:
            rate_v = np.abs(C.constraint_rates(model, traj.q, traj.qd, traj.f, traj.fd, self.state)).max(axis=1)
        else:
            rate_v = np.zeros(len(traj))
        return {"constraint_violation": (pos_v, "m"), "angle_violation": (ang_v, "rad"),
                "velocity_violation": (rate_v, "mixed (m/s, rad/s, m^2/s)")}
