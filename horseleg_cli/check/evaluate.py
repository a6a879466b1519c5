"""`horseleg check`: plan the runs a mechanism's targets need, run them, and evaluate every target.
Nothing here prints or writes files; the CLI formats the reports.

The pieces, and how `fit` uses them:

* `plan_check(text, file, sources) -> CheckPlan` resolves everything once: names checked against the
  mechanism (with the targets' file:line:column), metric names, the analysis each target needs, the
  reference paths read and converted to SI, and the distinct runs (`plan.requests`: each run once,
  however many targets read it).
* `plan.evaluate(runs) -> list[Evaluation]` is a pure function of the runs' datasets (`RunData`, one
  per request, in memory): no files, no parsing. `fit` calls it for every candidate, after running
  `plan.requests_with(overrides)` (the same runs with its parameters set).
* `cost(evaluations)` = Σ w r² and `residual_vector(evaluations)` = √w · residuals are what an
  optimiser minimises.

Residuals (|r| ≤ 1 ⇔ pass, by construction `pass` is |r| ≤ 1):

* value ± tolerance: r = (got − value) / tolerance;
* min / max: a hinge, continuous, r = 1 at the bound and 0 at `scale` inside it, beyond the bound
  r = 1 + distance / scale (negative when below min);
* status: 0 when it matches, else `PENALTY`; with `time`: (stop time − time) / time_tolerance;
* loop range: (Δlo, Δhi) / tolerance, r the larger in magnitude (the ends are compared modulo whole
  turns);
* path: the largest distance / tolerance;
* classify: 0 when the loop's type, label and transmission are the ones asked for, else `PENALTY`;
* trend: the hinge of a `min: 0` target on the smallest step between consecutive runs (signed so
  the wanted direction is positive): r = -1 at a flat step, 0 at `scale` (default 1) and above;
* a target that cannot be evaluated on its run (the run stopped, the metric is undefined): `PENALTY`.

A target's run is its `drivers`, its `set` overrides and its analysis: the target's, else the
targets' `run.analysis`, else the mechanism file's, except that a driver metric (effort and power)
needs torques, so a kinematic default becomes `inverse`. Targets whose analysis comes from a default
share the inverse run when one of them needs it (the kinematics are the same).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from horseleg_cli.analysis.gait import GaitMetrics, GroundRule, metrics_window
from horseleg_cli.analysis.ground import target_rule
from horseleg_cli.analysis.metrics import LOOP_METRICS, run_metrics
from horseleg_cli.analysis.path import STRAIGHTEST, PathMetrics
from horseleg_cli.analysis.setup import MetricSetup, metric_setup
from horseleg_cli.classification import fourbar as AC
from horseleg_cli.classification.loop_entry import loop_entry
from horseleg_cli.classification.run import LINEAR_THRESHOLD, RATE_FLOOR, declared_levels
from horseleg_cli.errors import HorselegError, InputFileError, ModelError, SpecError
from horseleg_cli.io.path_reference import PathReferenceError, read_path_reference
from horseleg_cli.io.text import number_text
from horseleg_cli.model.compile import Model, compile_model
from horseleg_cli.model.graph import crank_sides, loop_definitions
from horseleg_cli.simulation.run import RunOptions, RunRequest, period_of, resolve_drivers
from horseleg_cli.spec import targets as T
from horseleg_cli.spec.load import LoadedSpec, Override, parse_spec, read_text, suggest
from horseleg_cli.spec.source import YamlProblem, load_yaml

PENALTY = 10.0  # r of a status mismatch, or of a target its run cannot answer
DRIVER_METRICS = ("effort_peak", "effort_peak_signed", "t_effort_peak", "power_mean", "power_mean_positive",
                  "power_mean_negative", "effort_mean_stance",
                  "effort_mean_swing")  # analysis.gait.driver_metrics' keys (a test keeps them equal)
GAIT_METRICS = tuple(f.name for f in dataclasses.fields(GaitMetrics) if f.name != "stance")
PATH_METRICS = tuple(f.name for f in dataclasses.fields(PathMetrics)
                     if f.name not in ("stroke_direction", "straight_fraction"))  # a list, and a setting
OTHER_METRICS = ("constraint_violation_max",)


# ------------------------------------------------------------------------------------------ runs
@dataclass(frozen=True)
class RunData:
    """One run's attributes and datasets (relative path -> array, SI), as evaluation reads them.

    What the targets read: attrs `status` (and `message`), `period`, `end_effector`,
    `reference_point`, `driver_names`; datasets `time`, `points/<p>/position|velocity|acceleration`
    and, for driver metrics, `drivers/<d>/effort|power` (the layout `simulation.run.datasets` writes)."""

    attrs: Mapping[str, Any]
    datasets: Mapping[str, np.ndarray]

    def fetch(self, path: str) -> np.ndarray:
        return self.datasets[path]

    def has(self, path: str) -> bool:
        return path in self.datasets

    @classmethod
    def from_record(cls, record) -> RunData:
        """From an io.results.RunRecord (datasets as (array, unit)), read through: a record whose
        datasets are made when read (`simulation.run.RunDatasets`) makes only those the targets read."""
        return cls(record.attrs, _Arrays(record.datasets))


class _Arrays(Mapping):
    """A record's datasets without their units."""

    def __init__(self, datasets: Mapping[str, tuple[np.ndarray, str | None]]):
        self._datasets = datasets

    def __getitem__(self, path: str) -> np.ndarray:
        return self._datasets[path][0]

    def __contains__(self, path) -> bool:
        return path in self._datasets

    def __iter__(self):
        return iter(self._datasets)

    def __len__(self) -> int:
        return len(self._datasets)


# ----------------------------------------------------------------------------------- evaluations
@dataclass
class Evaluation:
    """One evaluated target. `got` is a number, a text (status) or None; `margin` is how far inside
    the pass band it is (negative: outside), in `unit`."""

    file: str
    name: str
    kind: str
    wanted: str
    got: float | str | None
    margin: float | None
    passed: bool
    r: float
    residuals: tuple[float, ...]
    weight: float = 1.0
    unit: str = ""
    run: str = ""
    location: str = ""
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    error: bool = False  # the target could not be planned: its file is unreadable or invalid
    time: float = 0.0  # s of wall time attributed to it (its share of its run, plus its evaluation)
    skipped: str = ""  # why it was not evaluated (the check was stopped before its run finished)

    @property
    def got_text(self) -> str:
        """What the run gave, as a report shows it (with its unit)."""
        if self.error:
            return "not checked"
        if self.skipped:
            return "not evaluated"
        if self.got is None:
            return "-"
        return number_text(self.got, 8) + (f" {self.unit}" if isinstance(self.got, float) and self.unit else "")

    @property
    def margin_text(self) -> str:
        return "-" if self.margin is None else f"{self.margin:+.3g}"

    def to_json(self) -> dict[str, Any]:
        out = {"file": self.file, "name": self.name, "kind": self.kind, "wanted": self.wanted, "got": self.got,
               "margin": self.margin, "pass": self.passed, "r": self.r, "weight": self.weight, "unit": self.unit,
               "run": self.run, "location": self.location}
        if self.note:
            out["note"] = self.note
        if self.error:
            out["error"] = True
        if self.skipped:
            out["skipped"] = self.skipped
        out.update(self.extra)
        return out


def cost(evaluations: Sequence[Evaluation]) -> float:
    """Σ w r², the objective `fit` minimises over the same evaluations `check` reports."""
    return float(sum(e.weight * e.r * e.r for e in evaluations))


def residual_vector(evaluations: Sequence[Evaluation]) -> np.ndarray:
    """√w times each target's residual components (two for a loop range), for least squares."""
    return np.array([math.sqrt(e.weight) * c for e in evaluations for c in e.residuals], dtype=float)


# ------------------------------------------------------------------------------------------ plan
@dataclass(frozen=True)
class PlannedTarget:
    """A target with everything its evaluation needs resolved (names, units, reference arrays)."""

    name: str
    kind: str
    target: Any  # a spec.targets target
    run: int  # index into CheckPlan.requests (a trend's or classify target's first run)
    location: str
    wanted: str
    unit: str = ""
    rule: GroundRule | None = None
    setup: MetricSetup | None = None  # what the metrics read from the mechanism, `rule` included
    angle: tuple[str, ...] | None = None
    reference: tuple[np.ndarray, np.ndarray] | None = None  # (t in s, xy in m)
    reference_file: str | None = None  # where the reference was read from (None: inline samples)
    length_scale: float = 1.0  # m per unit of the mechanism file
    length_unit: str = "m"
    runs: tuple[int, ...] = ()  # a trend's runs, in the order of its driver's values; a classify target's levels
    at: tuple[str, ...] = ()  # a trend's driver values (levels, or numbers in the file's units); the levels' labels
    loop_def: Any = None  # a classify target's loop (model.graph.LoopDefinition) ...
    crank: tuple = ()  # ... the rotational drivers' sides (model.graph.crank_sides) ...
    reference: int = 0  # ... the position of the reference level among its runs ...
    points: tuple[str, ...] = ()  # ... and the points whose positions it reads

    @property
    def run_indices(self) -> tuple[int, ...]:
        """Every run the target reads: its one, or a trend's or classify target's, in order."""
        return self.runs or (self.run,)


@dataclass
class CheckPlan:
    """The runs and targets of one mechanism file (see the module docstring)."""

    file: str
    text: str
    requests: list[RunRequest]
    targets: list[PlannedTarget]
    sources: list[str]  # where the targets were written (files)

    @property
    def input_files(self) -> list[str]:
        """Every file the plan reads: the mechanism, the targets files, the path references (no
        output may replace one of them)."""
        refs = [t.reference_file for t in self.targets if t.reference_file]
        return list(dict.fromkeys([self.file, *self.sources, *refs]))

    def requests_with(self, overrides: Sequence[Override] = (), start: int = 0) -> list[RunRequest]:
        """The same runs with extra overrides first (fit's parameters; a target's own `set` wins),
        indexed from `start`."""
        return [dataclasses.replace(r, index=start + i, overrides=(*overrides, *r.overrides))
                for i, r in enumerate(self.requests)]

    def evaluate(self, runs: Sequence[RunData | None]) -> list[Evaluation]:
        """Every target on the runs of `requests` (in order): a pure function of the runs' data. A
        run given as None (a stopped check's run that did not finish) leaves its targets
        unevaluated (`Evaluation.skipped`)."""
        if len(runs) != len(self.requests):
            raise ValueError(f"{len(self.requests)} runs planned, {len(runs)} given")
        cache: dict = {}
        return [evaluate_target(pt, [runs[k] for k in pt.runs] if pt.runs else runs[pt.run], self.file,
                                self.requests[pt.run].label, cache)
                if all(runs[k] is not None for k in pt.run_indices)
                else _not_evaluated(pt, self.file, self.requests[pt.run].label)
                for pt in self.targets]


def _where(source: T.LoadedTargets, i: int, *path) -> str:
    return source.target_where(i, *path)


class NoTargets(SpecError):
    """A mechanism file checked on its own targets has no `expect:` block."""


def plan_check(text: str, file: str, sources: Sequence[T.LoadedTargets] | None = None) -> CheckPlan:
    """Resolve the targets of a mechanism (its own `expect:` block when `sources` is None) into runs.
    Raises SpecError (names, metrics, overrides, references; with the targets' line), ModelError
    (the file does not assemble) or InputFileError (a reference file is missing)."""
    from horseleg_cli.core import kinematics as K

    loaded = parse_spec(text, file)
    if sources is None:
        own = T.inline_targets(loaded)
        if own is None:
            raise NoTargets(file, [(file, "no targets: add an `expect:` block to the file, or give --targets")])
        sources = [own]
    model = compile_model(loaded)
    try:
        K.assemble_reference(model, None)
    except ModelError as exc:
        exc.message = f"{file}: {exc.message}"
        raise
    checked_overrides: dict[str, str | None] = {}  # override set -> its problem, if any
    pending: list[tuple[T.LoadedTargets, int, Any, tuple, bool, str]] = []
    upgrade: set[tuple] = set()  # runs whose defaulted kinematic analysis becomes inverse
    for src in sources:  # every problem of a source at once, as for mechanism files
        named = T.check_target_names(src.spec, loaded.spec)
        flagged = {p[1] for p, _ in named if len(p) > 1}  # targets already told about
        problems = [(src.where(p), m) for p, m in named] + _parameter_problems(src, text, file)
        for i, t in enumerate(src.spec.targets):
            if isinstance(t, T.MetricTarget | T.TrendTarget):
                problems += _metric_problems(t, src, i, model, loaded)
            overrides = tuple(Override(p, v) for p, v in t.set_.items())
            okey = json.dumps([[o.path, o.value] for o in overrides], default=str)
            if overrides and okey not in checked_overrides:
                checked_overrides[okey] = _first_problem(lambda o=overrides: parse_spec(text, file, o))
            if checked_overrides.get(okey):
                problems.append((_where(src, i, "set"), f"this override makes the mechanism invalid: "
                                 f"{checked_overrides[okey]}"))
            explicit = t.analysis or src.spec.run.analysis
            needs_torque = isinstance(t, T.MetricTarget | T.TrendTarget) and t.metric.startswith("drivers.")
            if explicit == "kinematic" and needs_torque:
                problems.append((_where(src, i, "metric"), f"{t.metric} needs driver efforts: an inverse or "
                                 "dynamic run, not analysis: kinematic"))
            drivers = tuple(sorted((k, str(v)) for k, v in t.drivers.items()))
            if drivers and i not in flagged:
                bad = _first_problem(lambda d=drivers: resolve_drivers(model, d, option="drivers"))
                if bad:
                    problems.append((_where(src, i, "drivers"), bad))
            bases = []  # the runs the target reads: one, or a trend's, one per value of its driver
            trend = isinstance(t, T.TrendTarget) and i not in flagged  # (a flagged one names what is missing)
            levels = [tuple(sorted(st)) for _, st, _ in declared_levels(model)] if isinstance(t, T.ClassifyTarget) \
                else [drivers]
            for settings in _trend_settings(t, loaded) if trend else levels:
                if trend:
                    bad = _first_problem(lambda d=settings: resolve_drivers(model, d, option="over"))
                    if bad:
                        problems.append((_where(src, i, "over"), bad))
                        break
                bases.append((settings, okey, src.spec.run.options()))
            pending.append((src, i, t, tuple(bases), explicit is None, explicit or model.analysis.analysis))
            if explicit is None and needs_torque and model.analysis.analysis == "kinematic":
                upgrade.update(bases)
        if problems:
            raise SpecError(src.file, problems)
    requests: list[RunRequest] = []
    index_of: dict[tuple, int] = {}
    planned: list[PlannedTarget] = []
    reads = {t.metric for _, _, t, *_ in pending if isinstance(t, T.MetricTarget)}
    setup = dataclasses.replace(metric_setup(loaded.spec),  # once: the targets' own ground rules go into it
                                straightest=bool(reads & set(STRAIGHTEST)))  # the search only when read
    names: dict[str, int] = {}
    problems = []
    for src, i, t, bases, defaulted, analysis in pending:
        indices = []
        for base in bases:
            run_analysis = "inverse" if defaulted and analysis == "kinematic" and base in upgrade else analysis
            key = (*base, run_analysis)
            if key not in index_of:
                index_of[key] = len(requests)
                drivers, _, run_layer = base
                overrides = tuple(Override(p, v) for p, v in t.set_.items())
                options = RunOptions(analysis=run_analysis).over(run_layer)
                requests.append(RunRequest(text, file, len(requests),
                                           _run_label(drivers, overrides, run_analysis, model), options, overrides,
                                           drivers))
            indices.append(index_of[key])
        name = t.name or default_name(t)
        names[name] = names.get(name, 0) + 1
        if names[name] > 1:
            name = f"{name} #{names[name]}"
        try:
            pt = _planned(t, src, i, name, indices[0], model, loaded, setup)
            if isinstance(t, T.TrendTarget):
                pt = dataclasses.replace(pt, runs=tuple(indices), at=tuple(v for _, v in _trend_values(t, loaded)))
            if isinstance(t, T.ClassifyTarget):
                pt = _classify_planned(pt, indices, model, loaded)
            planned.append(pt)
        except SpecError as exc:  # a reference that cannot be used
            problems += [(exc.file, p) for p in exc.problems]
    if problems:
        raise SpecError(problems[0][0], [p for _, p in problems])
    return CheckPlan(file, text, requests, planned, list(dict.fromkeys(s.file for s in sources)))


def _classify_planned(pt: PlannedTarget, runs: list[int], model: Model, loaded: LoadedSpec) -> PlannedTarget:
    """A classify target with what `classify` would read: its loop, the crank sides, the levels."""
    crank = crank_sides(loaded.spec, model)
    defs, _, _ = loop_definitions(loaded.spec, model, crank)
    levels = declared_levels(model)
    return dataclasses.replace(pt, runs=tuple(runs), at=tuple(label for label, _, _ in levels),
                               loop_def=next(d for d in defs if d.name == pt.target.classify), crank=tuple(crank),
                               reference=next(k for k, (_, _, ref) in enumerate(levels) if ref),
                               points=tuple(model.point_names))


def _trend_values(t: T.TrendTarget, loaded: LoadedSpec) -> list[tuple[str, str]]:
    """(driver, value) of each of a trend's runs, in order (values as `drivers:` takes them)."""
    levels = dict(getattr(loaded.spec.drivers[t.driver], "levels", None) or {})
    return [(t.driver, v) for v in t.values(levels)]


def _trend_settings(t: T.TrendTarget, loaded: LoadedSpec) -> list[tuple[tuple[str, str], ...]]:
    """The driver settings of each of a trend's runs: its own driver's value with the others held."""
    held = [(k, str(v)) for k, v in t.drivers.items()]
    return [tuple(sorted([*held, dv])) for dv in _trend_values(t, loaded)]


def _first_problem(call: Callable[[], Any]) -> str | None:
    """The loader's message(s) when `call` raises SpecError, else None."""
    try:
        call()
    except SpecError as exc:
        return "; ".join(msg for _, msg in exc.problems)
    return None


def _run_label(drivers, overrides, analysis: str, model: Model) -> str:
    parts = [f"{k}={v}" for k, v in drivers] + [o.label() for o in overrides]
    if analysis != model.analysis.analysis:
        parts.append(analysis)
    return ",".join(parts) or "base"


def _parameter_problems(src: T.LoadedTargets, text: str, file: str) -> list[tuple[str, str]]:
    """`parameters` (fit's): each path must be a field `--set` reaches, and both bounds valid values."""
    out = []
    for path, bounds in src.spec.free_parameters().items():
        for bound in bounds:
            bad = _first_problem(lambda b=bound, p=path: parse_spec(text, file, [Override(p, b)]))
            if bad:
                out.append((src.where(("parameters", path)), f"parameter {path} = {bound:g}: {bad}"))
                break
    return out


def metric_names(model: Model) -> list[str]:
    """Every metric a target may name: the end effector's gait and path metrics, the constraint
    violation, each driver's and each declared loop's (whether a file has them is `_metric_problems`')."""
    names = [*GAIT_METRICS, *PATH_METRICS, *OTHER_METRICS]
    names += [f"drivers.{d.name}.{k}" for d in model.drivers for k in DRIVER_METRICS]
    names += [f"loops.{lp}.{k}" for lp in model.loops for k in LOOP_METRICS]
    return names


def _metric_problems(t: T.MetricTarget | T.TrendTarget, src: T.LoadedTargets, i: int, model: Model,
                     loaded: LoadedSpec) -> list[tuple[str, str]]:
    where = _where(src, i, "trend" if isinstance(t, T.TrendTarget) else "metric")
    known = metric_names(model)
    if t.metric not in known:
        hint = suggest(t.metric, known)
        if t.metric.startswith("drivers.") and t.metric.count(".") == 2:
            d = t.metric.split(".")[1]
            drivers = [x.name for x in model.drivers]
            msg = (f"no driver '{d}'{suggest(d, drivers)} (drivers: {', '.join(drivers) or 'none'})" if d not in drivers
                   else f"unknown driver metric '{t.metric.split('.')[2]}'{hint}; "
                        f"driver metrics: {', '.join(DRIVER_METRICS)}")
        elif t.metric.startswith("loops.") and t.metric.count(".") == 2:
            lp = t.metric.split(".")[1]
            loops = list(model.loops)
            msg = (f"no declared loop '{lp}'{suggest(lp, loops)} (loops: {', '.join(loops) or 'none declared'})"
                   if lp not in loops else f"unknown loop metric '{t.metric.split('.')[2]}'{hint}; loop metrics: "
                   f"{', '.join(LOOP_METRICS)}")
        else:
            known = ", ".join(GAIT_METRICS + PATH_METRICS + OTHER_METRICS)
            msg = (f"unknown metric '{t.metric}'{hint}; metrics: {known}, drivers.<driver>.<"
                   + "|".join(DRIVER_METRICS) + "> and loops.<loop>.<" + "|".join(LOOP_METRICS) + ">")
        return [(where, msg)]
    if period_of(model, model.functions) is None:
        return [(where, "metrics are taken over one crank period; this mechanism has no rotational driver")]
    if (t.metric in GAIT_METRICS or t.metric in PATH_METRICS) and model.end_effector is None:
        return [(where, f"{t.metric} is a metric of the end effector's path; the mechanism names no end_effector")]
    if t.metric in GAIT_METRICS and loaded.spec.gait is None:
        return [(where, f"{t.metric} is a gait metric, and this mechanism's end effector {model.end_effector} is "
                        "not a foot: the file has no gait: block (add `gait: {}` to measure it as a foot; its path "
                        f"metrics are {', '.join(PATH_METRICS[:5])}, ...)")]
    if t.gait is not None and loaded.spec.gait is None:
        return [(_where(src, i, "gait"), "a ground rule for a mechanism whose end effector is not a foot (the "
                 "file has no gait: block): there is no stance to measure")]
    if t.metric == "depth_below_pivot" and model.reference_point is None:
        return [(where, "depth_below_pivot needs a reference_point in the mechanism file")]
    if t.gait is not None:
        try:
            target_rule(loaded.spec, t.gait)
        except ValueError as exc:
            return [(_where(src, i, "gait"), str(exc))]
    return []


METRIC_UNITS = {"duty_factor": "", "time_ratio": "", "transmission_angle_min": "rad", "transmission_angle_max": "rad",
                "foot_speed_min": "m/s", "foot_speed_max": "m/s", "walking_speed": "m/s",
                "speed_rise_before_touchdown": "m/s^2", "speed_drop_after_touchdown": "m/s^2",
                "foot_acceleration_max": "m/s^2", "period": "s", "power_mean": "W", "power_mean_positive": "W",
                "power_mean_negative": "W"}


def metric_unit(metric: str, model: Model) -> str:
    key = metric.rsplit(".", 1)[-1]
    if key.startswith("t_"):
        return "s"
    if key.startswith("effort"):
        d = model.driver(metric.split(".")[1])
        return "N m" if d.kind == "rotational" else "N"
    return METRIC_UNITS.get(key, "m")


def _planned(t, src: T.LoadedTargets, i: int, name: str, run: int, model: Model, loaded: LoadedSpec,
             setup: MetricSetup) -> PlannedTarget:
    kind = T.kind_of(t)
    where = _where(src, i)
    scale, unit = model.units.length, loaded.spec.units.length
    common = dict(name=name, kind=kind, target=t, run=run, location=where, length_scale=scale, length_unit=unit)
    if isinstance(t, T.MetricTarget | T.TrendTarget):
        u = metric_unit(t.metric, model)
        rule = target_rule(loaded.spec, t.gait)
        return PlannedTarget(**common, wanted=wanted_text(t, u), unit=u, rule=rule, setup=setup.with_rule(rule))
    if isinstance(t, T.StatusTarget):
        return PlannedTarget(**common, wanted=wanted_text(t), unit="s" if t.time is not None else "")
    if isinstance(t, T.LoopTarget):
        angle = tuple(getattr(loaded.spec.loops[t.loop], t.angle))
        return PlannedTarget(**common, wanted=wanted_text(t), unit="deg", angle=angle)
    if isinstance(t, T.ClassifyTarget):
        return PlannedTarget(**common, wanted=wanted_text(t))
    ref = _reference(t.path, src, i, scale)
    return PlannedTarget(**common, wanted=wanted_text(t, unit), unit=unit, reference=ref,
                         reference_file=None if t.path.samples is not None else str(_reference_path(t.path, src)))


def _reference_path(p: T.PathReference, src: T.LoadedTargets) -> FsPath:
    path = FsPath(p.reference)
    return path if path.is_absolute() else src.base / path


def _reference(p: T.PathReference, src: T.LoadedTargets, i: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    if p.samples is not None:
        arr = np.asarray(p.samples, dtype=float)
        return arr[:, 0], arr[:, 1:] * scale
    where = _where(src, i, "path", "reference")
    path = _reference_path(p, src)
    try:
        return read_path_reference(path, p.run, p.reference_point or p.point, scale)
    except PathReferenceError as exc:
        raise SpecError(src.file, [(where, exc.message)]) from None
    except InputFileError as exc:
        raise InputFileError(f"{where}: reference {exc.message}") from None
    except HorselegError as exc:  # a results file that is not one (exit 8)
        exc.message = f"{where}: reference {exc.message}"
        raise


# ----------------------------------------------------------------------------------- wording
def _num(x: float) -> str:
    """A number as the user wrote it (shortest form that reads back the same, to 12 digits)."""
    return f"{x:.12g}"


def _at(t) -> str:
    parts = [f"{k}={v}" for k, v in t.drivers.items()] + [f"{k}={v}" for k, v in t.set_.items()]
    gait = getattr(t, "gait", None)
    if gait is not None:
        parts += [f"{k}={v}" for k, v in gait.model_dump(exclude_none=True).items()]
    if t.analysis:
        parts.append(t.analysis)
    return f" @ {', '.join(parts)}" if parts else ""


def default_name(t) -> str:
    """A readable name for a target that has none (it needs no mechanism)."""
    if isinstance(t, T.MetricTarget):
        return t.metric + _at(t)
    if isinstance(t, T.StatusTarget):
        return "status" + _at(t)
    if isinstance(t, T.LoopTarget):
        return f"{t.loop}.{t.angle}" + _at(t)
    if isinstance(t, T.TrendTarget):
        return f"{t.metric} {t.direction} over {t.driver}" + _at(t)
    if isinstance(t, T.ClassifyTarget):
        return f"{t.classify} class" + _at(t)
    src = FsPath(t.path.reference).name if t.path.reference else "samples"
    return f"path of {t.path.point} vs {src}" + _at(t)


def wanted_text(t, unit: str = "") -> str:
    u = f" {unit}" if unit else ""
    if isinstance(t, T.MetricTarget):
        if t.value is not None:
            if isinstance(t.tolerance, str):
                return f"{_num(t.value)}{u} +/- {t.tolerance.strip()}"
            return f"{_num(t.value)} +/- {_num(float(t.tolerance))}{u}"
        if t.min is not None and t.max is not None:
            return f"{_num(t.min)} .. {_num(t.max)}{u}"
        return f">= {_num(t.min)}{u}" if t.min is not None else f"<= {_num(t.max)}{u}"
    if isinstance(t, T.StatusTarget):
        extra = f", stopping at {_num(t.time)} +/- {_num(t.time_tolerance)} s" if t.time is not None else ""
        return f"{t.status}{extra}"
    if isinstance(t, T.LoopTarget):
        return f"[{_num(t.range[0])}, {_num(t.range[1])}] +/- {_num(t.tolerance)} deg"
    if isinstance(t, T.TrendTarget):
        over = t.over[t.driver]
        values = over if isinstance(over, str) else ", ".join(v if isinstance(v, str) else _num(v) for v in over)
        return f"{'rises' if t.direction == 'increasing' else 'falls'} at every step of {t.driver} = {values}"
    if isinstance(t, T.ClassifyTarget):
        return " / ".join(t.wanted().values())
    return f"distance <= {_num(t.tolerance)}{u}"


# -------------------------------------------------------------------------------- evaluation
def evaluate_target(pt: PlannedTarget, run: RunData | Sequence[RunData], file: str = "", run_label: str = "",
                    cache: dict | None = None) -> Evaluation:
    """One target on its run's data (a trend or classify target: its runs', in order). `cache` (a
    dict shared over one evaluation pass) keeps the metrics of a run computed once for all the
    targets reading it."""
    t0 = _time.perf_counter()
    cache = {} if cache is None else cache
    ev = _EVALUATORS[pt.kind](pt, run, cache)
    ev.file, ev.name, ev.kind, ev.wanted, ev.weight = file, pt.name, pt.kind, pt.wanted, float(pt.target.weight)
    ev.unit = ev.unit or pt.unit
    ev.run, ev.location = run_label, pt.location
    ev.passed = bool(abs(ev.r) <= 1.0)
    ev.time = _time.perf_counter() - t0
    return ev


STOPPED = "the check was stopped before its run finished"


def _not_evaluated(pt: PlannedTarget, file: str, run_label: str) -> Evaluation:
    return Evaluation(file, pt.name, pt.kind, pt.wanted, None, None, False, math.nan, (), float(pt.target.weight),
                      pt.unit, run_label, pt.location, note=f"not evaluated: {STOPPED}", skipped=STOPPED)


def _unanswered(note: str, got: float | str | None = None) -> Evaluation:
    return Evaluation("", "", "", "", got, None, False, PENALTY, (PENALTY,), note=note)


def _stopped(run: RunData) -> str | None:
    status = run.attrs.get("status", "ok")
    if status == "ok":
        return None
    message = run.attrs.get("message") or ""
    return f"the run did not finish (status {status}{': ' + message if message else ''})"


def _metric_of(pt: PlannedTarget, run: RunData, cache: dict) -> tuple[float | None, str]:
    """The target's metric on `run` under its stance rule, or None and why not. `cache` keeps each
    run's metrics per rule, computed once for every target reading them."""
    key = (id(run), pt.rule)
    if key not in cache:
        try:
            cache[key] = run_metrics(run.attrs, run.fetch, run.has, pt.setup or pt.rule, f"the run of {pt.location}")
        except (ValueError, KeyError) as exc:
            cache[key] = (None, f"the metrics cannot be taken: {exc}")
    metrics, note = cache[key]
    if metrics is None:
        return None, note
    got: Any = metrics
    for part in pt.target.metric.split("."):
        got = got.get(part) if isinstance(got, dict) else None
    if got is None or not math.isfinite(float(got)):
        return None, f"{pt.target.metric} is not defined for this run"
    return float(got), ""


def _eval_metric(pt: PlannedTarget, run: RunData, cache: dict) -> Evaluation:
    t: T.MetricTarget = pt.target
    got, note = _metric_of(pt, run, cache)
    if got is None:
        return _unanswered(note)
    if t.value is not None:
        tol = t.abs_tolerance()
        d = got - float(t.value)
        return Evaluation("", "", "", "", got, tol - abs(d), False, d / tol, (d / tol,))
    s = t.hinge_scale()
    below = max(1.0 + (t.min - got) / s, 0.0) if t.min is not None else 0.0
    above = max(1.0 + (got - t.max) / s, 0.0) if t.max is not None else 0.0
    r = -below if below > above else above
    margins = ([got - t.min] if t.min is not None else []) + ([t.max - got] if t.max is not None else [])
    return Evaluation("", "", "", "", got, min(margins), False, r, (r,))


def _eval_status(pt: PlannedTarget, run: RunData, cache: dict) -> Evaluation:
    t: T.StatusTarget = pt.target
    status = str(run.attrs.get("status", "ok"))
    stop = float(run.fetch("time")[-1]) if run.has("time") and len(run.fetch("time")) else None
    message = run.attrs.get("message") or ""
    note = message if status != "ok" else ""
    extra = {"stop_time": stop}
    if status != t.status:
        ev = Evaluation("", "", "", "", status, None, False, PENALTY, (PENALTY,), note=note, extra=extra)
        return ev
    if t.time is None:
        return Evaluation("", "", "", "", status, None, False, 0.0, (0.0,), note=note, extra=extra)
    if stop is None:
        return _unanswered("the run holds no samples", status)
    d = stop - float(t.time)
    r = d / float(t.time_tolerance)
    return Evaluation("", "", "", "", stop, float(t.time_tolerance) - abs(d), False, r, (r,), unit="s",
                      note=f"status {status}" + (f": {message}" if message else ""), extra={"status": status})


def _window_samples(run: RunData) -> slice:
    """The last crank period [t_end - T, t_end] when the run has one, else every sample. The last
    sample is in (unlike the metrics' window), so a crank's samples span a whole turn to within one
    step, and the range reads [0, 360] as `classify` reports it."""
    period = float(run.attrs.get("period", float("nan")))
    time = run.fetch("time")
    if math.isfinite(period):
        try:
            return slice(metrics_window(time, period).start, len(time))
        except ValueError:
            pass
    return slice(0, len(time))


def _eval_loop(pt: PlannedTarget, run: RunData, cache: dict) -> Evaluation:
    t: T.LoopTarget = pt.target
    stopped = _stopped(run)
    if stopped:
        return _unanswered(stopped)
    w = _window_samples(run)
    try:
        pts = {p: run.fetch(f"points/{p}/position")[w] for p in pt.angle}
        lo, hi = AC.unwrapped_range_deg(AC.angle_series(pts, pt.angle))
    except (ValueError, KeyError) as exc:
        return _unanswered(f"the angle {list(pt.angle)} cannot be taken: {exc}")
    want_lo, want_hi = float(t.range[0]), float(t.range[1])
    shift = 360.0 * round((lo - want_lo) / 360.0)
    d_lo, d_hi = lo - shift - want_lo, hi - shift - want_hi
    tol = float(t.tolerance)
    worst = d_lo if abs(d_lo) >= abs(d_hi) else d_hi
    got = f"[{lo:.8g}, {hi:.8g}]"
    return Evaluation("", "", "", "", got, tol - abs(worst), False, worst / tol, (d_lo / tol, d_hi / tol),
                      extra={"range": [lo, hi]})


PATH_NODES = 4  # samples around each reference instant that its point's position is interpolated from


def path_offsets(pt: PlannedTarget, run: RunData) -> np.ndarray:
    """(n, 2) offsets (file length unit) of the run's point at the reference's instants from the
    reference at each of its samples. ValueError when the run does not cover them.

    An instant on one of the run's samples (to 1e-12 of its time) takes that sample's position; one
    between two samples takes the point's position from the Hermite polynomial through
    the positions, velocities and accelerations the run holds at the `PATH_NODES` samples around it
    (`core.kinematics.hermite`, degree 11): a fitted design is judged by its motion, not by where
    the run's samples fall. On a four-bar's coupler point at dt 0.02 s the error is at round-off
    (6e-15 m on the Hoekens linkage, whose point is 5 m from the crank; linear interpolation is off
    by 1.5 mm there). A run's last step is short when its duration is not a whole number of steps:
    its second-to-last sample, too close to its last for a well-conditioned polynomial, is left out."""
    from horseleg_cli.core.kinematics import hermite

    t_ref, xy_ref = pt.reference
    point = pt.target.path.point
    time = run.fetch("time")
    if len(time) < 2:
        raise ValueError("the run holds fewer than two samples")
    eps = 1e-9 * max(1.0, abs(float(time[-1])))
    if t_ref[0] < time[0] - eps or t_ref[-1] > time[-1] + eps:
        raise ValueError(f"the reference spans t = {t_ref[0]:.6g} .. {t_ref[-1]:.6g} s, the run "
                         f"{time[0]:.6g} .. {time[-1]:.6g} s")
    keep = slice(None)
    if len(time) > PATH_NODES + 1 and time[-1] - time[-2] < 0.5 * (time[-2] - time[-3]):
        keep = np.r_[0:len(time) - 2, len(time) - 1]
    t, at = time[keep], np.clip(t_ref, time[0], time[-1])
    position = run.fetch(f"points/{point}/position")[keep]
    # an instant that is one of the run's samples (a reference taken at the run's own time step)
    # takes that sample: the polynomial would give it back but for round-off, at a cost
    j = np.clip(np.searchsorted(t, at), 0, len(t) - 1)
    j = np.where((j > 0) & (np.abs(t[j - 1] - at) < np.abs(t[j] - at)), j - 1, j)
    on_sample = np.abs(t[j] - at) <= 1e-12 * np.maximum(np.abs(at), float(t[-1] - t[0]) / len(t))
    xy = position[j]
    between = ~on_sample
    if between.any():
        xy[between] = hermite(t, position, *(run.fetch(f"points/{point}/{what}")[keep]
                                             for what in ("velocity", "acceleration")),
                              at[between], nodes=PATH_NODES)
    return (xy - xy_ref) / pt.length_scale


def _eval_path(pt: PlannedTarget, run: RunData, cache: dict) -> Evaluation:
    """r is the largest distance over the tolerance; the residual components (for fit's least
    squares) are the offsets (dx, dy) at every reference sample over tolerance * sqrt(n), so their
    sum of squares is the mean squared distance over the tolerance squared: smooth where the
    largest distance is not."""
    t: T.PathTarget = pt.target
    try:
        off = path_offsets(pt, run)
    except (ValueError, KeyError) as exc:
        stopped = _stopped(run)
        return _unanswered((f"{stopped}; " if stopped else "") + f"the path cannot be compared: {exc}")
    d = np.hypot(off[:, 0], off[:, 1])
    k = int(np.argmax(d))
    got = float(d[k])
    tol = float(t.tolerance)
    note = f"largest at t = {pt.reference[0][k]:.6g} s over {len(d)} reference samples"
    components = tuple((off / (tol * math.sqrt(len(d)))).ravel().tolist())
    return Evaluation("", "", "", "", got, tol - got, False, got / tol, components, note=note)


def _eval_trend(pt: PlannedTarget, runs: Sequence[RunData], cache: dict) -> Evaluation:
    """got and margin: the smallest step between consecutive runs, signed so that the wanted
    direction is positive (a pass: >= 0); `values` and `at` list every run's metric and setting."""
    t: T.TrendTarget = pt.target
    values = []
    for run, at in zip(runs, pt.at, strict=True):
        got, note = _metric_of(pt, run, cache)
        if got is None:
            return _unanswered(f"{t.driver} = {at}: {note}")
        values.append(got)
    sign = 1.0 if t.direction == "increasing" else -1.0
    steps = [sign * (b - a) for a, b in zip(values, values[1:], strict=False)]
    k = min(range(len(steps)), key=steps.__getitem__)
    smallest = steps[k]
    r = -max(1.0 - smallest / t.hinge_scale(), 0.0)
    at = [a if not T.is_number(a) else number_text(float(a), 4) for a in pt.at]  # levels by name
    note = (f"smallest step from {t.driver} = {at[k]} to {at[k + 1]}; values "
            + ", ".join(number_text(v, 4) for v in values))
    return Evaluation("", "", "", "", smallest, smallest, False, r, (r,), note=note,
                      extra={"values": values, "at": list(pt.at)})


def _eval_classify(pt: PlannedTarget, runs: Sequence[RunData], cache: dict) -> Evaluation:
    """The loop's entry as `classify` makes it, from each level's run (its last crank period); got:
    the asked-for fields in order, `type`, `label`, `transmission` and `linearity_index` beside."""
    t: T.ClassifyTarget = pt.target
    stopped = next((s for s in map(_stopped, runs) if s), None)
    if stopped:
        return _unanswered(stopped)
    try:
        cycles = []
        for run, label in zip(runs, pt.at, strict=True):
            w = _window_samples(run)
            cycles.append((label, {p: run.fetch(f"points/{p}/position")[w] for p in pt.points}))
        entry = loop_entry(pt.loop_def, cycles, pt.reference, pt.crank, eps_fraction=AC.DEFAULT_EPS_FRACTION,
                           linear_threshold=LINEAR_THRESHOLD, rate_floor=RATE_FLOOR)
    except (ValueError, KeyError) as exc:
        return _unanswered(f"the loop cannot be classified: {exc}")
    tr = entry.get("transmission") or {}
    found = {"type": entry["type"], "label": entry["label"],
             "transmission": None if not tr else "linear" if tr["linear"] else "non-linear"}
    wanted = t.wanted()
    off = [k for k, v in wanted.items() if found[k] != v]
    r = PENALTY if off else 0.0
    note = "; ".join(f"{k} {found[k]}, not {wanted[k]}" for k in off)
    return Evaluation("", "", "", "", " / ".join(str(found[k]) for k in wanted), None, False, r, (r,), note=note,
                      extra={**found, "linearity_index": tr.get("linearity_index")})


def residual_count(pt: PlannedTarget) -> int:
    """How many residual components a target gives when it can be evaluated (fit's least squares
    needs a vector of one length): 2 for a loop range, 2 per reference sample for a path, else 1."""
    if pt.kind == "loop":
        return 2
    if pt.kind == "path":
        return 2 * len(pt.reference[0])
    return 1


_EVALUATORS: dict[str, Callable[[PlannedTarget, RunData, dict], Evaluation]] = {
    "metric": _eval_metric, "status": _eval_status, "loop": _eval_loop, "path": _eval_path, "trend": _eval_trend,
    "classify": _eval_classify,
}


# ------------------------------------------------------------------------------- many files
@dataclass
class FilePlan:
    """A mechanism file and its plan, or the problem that kept it from one."""

    file: str
    plan: CheckPlan | None = None
    error: HorselegError | None = None
    known: list[tuple[str, str]] = field(default_factory=list)  # (name, location) of unplanned targets
    skipped: str = ""  # why it is not checked (a file of a directory without targets)


@dataclass
class FileReport:
    file: str
    evaluations: list[Evaluation]
    error: HorselegError | None = None
    sources: list[str] = field(default_factory=list)
    runs: int = 0
    stopped: bool = False  # a stop signal ended the check (some targets may be unevaluated)
    skipped: str = ""  # why the file was not checked (then it has no evaluations)

    @property
    def passed(self) -> bool:
        return self.error is None and all(e.passed for e in self.evaluations)

    @property
    def time(self) -> float:
        return float(sum(e.time for e in self.evaluations))


NO_EXPECT = "no `expect:` block (--strict makes that an error)"


def expand_inputs(paths: Sequence[str | FsPath]) -> tuple[list[str], list[str], list[str]]:
    """Files to check: a directory stands for its *.yaml and *.yml files (sorted, not recursive),
    leaving out the targets files among them. Returns (files, targets files left out, the files
    that were found in a directory rather than named)."""
    files: list[str] = []
    skipped: list[str] = []
    listed: list[str] = []
    for p in map(FsPath, paths):
        if not p.is_dir():
            files.append(str(p))
            continue
        found = sorted([*p.glob("*.yaml"), *p.glob("*.yml")])
        if not found:
            raise InputFileError(f"{p}: holds no *.yaml or *.yml mechanism files")
        for f in found:
            try:
                targets_file = _is_targets_file(read_text(f))
            except HorselegError:
                targets_file = False  # unreadable: checked (and reported) as a mechanism file
            (skipped if targets_file else files).append(str(f))
            if not targets_file:
                listed.append(str(f))
    return files, skipped, listed


def plan_files(files: Sequence[str], sources: Sequence[T.LoadedTargets] = (), listed: Sequence[str] = (),
               strict: bool = False) -> list[FilePlan]:
    """A plan per file (its own `expect:` block, or `sources` for every file when given). A file of
    `listed` (found in a directory) without an `expect:` block is skipped, unless `strict`: then,
    as for a file named on its own, it is an error (exit 4)."""
    out = []
    lenient = set() if strict or sources else set(listed)
    for f in files:
        text = ""
        try:
            text = read_text(f)
            out.append(FilePlan(f, plan_check(text, f, list(sources) or None)))
        except NoTargets as exc:
            out.append(FilePlan(f, skipped=NO_EXPECT) if f in lenient else FilePlan(f, error=exc))
        except HorselegError as exc:
            error = exc
            if isinstance(exc, SpecError) and _is_targets_file(text):
                error = SpecError(f, [(f, "this is a targets file, not a mechanism file: give it with --targets")])
            out.append(FilePlan(f, error=error, known=_known_targets(f, sources)))
    return out


def _is_targets_file(text: str) -> bool:
    try:
        data, _ = load_yaml(text, "<sniff>")
    except YamlProblem:
        return False
    return T.looks_like_targets_file(data)


def _known_targets(file: str, sources: Sequence[T.LoadedTargets]) -> list[tuple[str, str]]:
    """The targets a file that could not be planned would have had, when they can be read."""
    if not sources:
        try:
            own = T.inline_targets(parse_spec(read_text(file), file))
        except HorselegError:
            own = None
        sources = [own] if own is not None else []
    out = []
    for src in sources:
        for i, t in enumerate(src.spec.targets):
            out.append((t.name or default_name(t), src.target_where(i)))
    return out


def run_plans(plans: Sequence[FilePlan], *, jobs: int = 1, scheduler: str | None = None,
              on_result: Callable[[Any], None] | None = None) -> list[FileReport]:
    """Run every plan's requests in one batch (serial, `jobs` processes, or a Dask scheduler) and
    evaluate. A run's wall time is the gap between its result and the one before (over all files),
    shared evenly by the targets reading it.

    A stop signal ends the runs (`simulation.sweep.run_all`): the targets of the runs that finished
    are evaluated, the others are not (`Evaluation.skipped`), and every report says it was
    `stopped`; one during the evaluation is held until the reports are made."""
    from horseleg_cli.simulation.interrupts import deferred
    from horseleg_cli.simulation.sweep import run_all

    batch: list[RunRequest] = []
    offsets: list[int] = []
    for fp in plans:
        offsets.append(len(batch))
        if fp.plan is not None:
            batch.extend(fp.plan.requests_with(start=len(batch)))
    arrival: dict[int, float] = {}
    start = _time.perf_counter()

    def take(result) -> None:
        arrival[result.index] = _time.perf_counter()
        if on_result is not None:
            on_result(result)

    results = run_all(batch, jobs=jobs, scheduler=scheduler, on_result=take) if batch else []
    stopped = bool(getattr(results, "interrupted", False))
    finished = {r.index: r for r in results if not (stopped and r.status == "interrupted")}
    order = sorted(arrival, key=arrival.get)
    spent = {i: arrival[i] - (arrival[order[k - 1]] if k else start) for k, i in enumerate(order)}
    reports = []
    try:
        with deferred():
            for fp, off in zip(plans, offsets, strict=True):
                if fp.skipped:
                    reports.append(FileReport(fp.file, [], skipped=fp.skipped))
                    continue
                if fp.plan is None:
                    reports.append(FileReport(fp.file, _failed_entries(fp), fp.error))
                    continue
                plan = fp.plan
                runs = [RunData.from_record(finished[off + k].record) if off + k in finished else None
                        for k in range(len(plan.requests))]
                evals = plan.evaluate(runs)
                readers = [0] * len(plan.requests)
                for pt in plan.targets:
                    for k in pt.run_indices:
                        readers[k] += 1
                for pt, ev in zip(plan.targets, evals, strict=True):
                    ev.time += sum(spent.get(off + k, 0.0) / readers[k] for k in pt.run_indices)
                reports.append(FileReport(fp.file, evals, None, plan.sources, len(plan.requests)))
    except KeyboardInterrupt:
        stopped = True
    for r in reports:
        r.stopped = stopped
    return reports


def _failed_entries(fp: FilePlan) -> list[Evaluation]:
    message = str(fp.error).replace("\n", "; ")
    names = fp.known or [("(file)", fp.file)]
    return [Evaluation(fp.file, name, "file", "the file checks", message, None, False, PENALTY, (PENALTY,),
                       location=where, note="not evaluated: the file cannot be checked", error=True)
            for name, where in names]


def exit_code(reports: Sequence[FileReport]) -> int:
    """130 when a stop signal ended the check; else the first bad-input code in file order; else 9
    when a target fails; else 0."""
    from horseleg_cli.errors import ExitCode

    if any(r.stopped for r in reports):
        return int(ExitCode.INTERRUPTED)
    for r in reports:
        if r.error is not None:
            return int(r.error.exit_code)
    return int(ExitCode.TARGET_FAILED) if any(not r.passed for r in reports) else 0


def report_json(reports: Sequence[FileReport]) -> dict[str, Any]:
    """`check --json`'s document: `{"passed", "targets": [...], "files": [...]}`."""
    return {
        "passed": all(r.passed for r in reports),
        "targets": [e.to_json() for r in reports for e in r.evaluations],
        "files": [{"file": r.file, "passed": r.passed, "targets": len(r.evaluations), "runs": r.runs,
                   "sources": r.sources, "error": str(r.error) if r.error is not None else None,
                   "exit_code": int(r.error.exit_code) if r.error is not None else None,
                   "skipped": r.skipped or None} for r in reports],
        "stopped": any(r.stopped for r in reports),
    }


def junit_suites(reports: Sequence[FileReport]):
    """The reports as JUnit suites (io.junit): a suite per file, a case per target."""
    from horseleg_cli.io.junit import JUnitCase, JUnitSuite

    suites = []
    for r in reports:
        classname = str(FsPath(r.file).with_suffix("")).replace("\\", "/").strip("./").replace("/", ".")
        cases = [JUnitCase("(file)", classname, skipped=f"not checked: {r.skipped}")] if r.skipped else []
        for e in r.evaluations:
            case = JUnitCase(e.name, classname, e.time)
            details = "\n".join(x for x in (
                f"at {e.location}" if e.location else "", f"run: {e.run}" if e.run else "",
                f"wanted: {e.wanted}", f"got: {e.got_text}", f"margin: {e.margin_text}", f"r: {e.r:.6g}",
                e.note) if x)
            if e.error:
                case.error = (f"{r.file} cannot be checked: {str(r.error).splitlines()[0]}", str(r.error))
            elif e.skipped:
                case.skipped = f"not evaluated: {e.skipped}"
            elif not e.passed:
                case.failure = (f"wanted {e.wanted}, got {e.got_text}, margin {e.margin_text}", details)
            cases.append(case)
        suites.append(JUnitSuite(r.file, cases))
    return suites
