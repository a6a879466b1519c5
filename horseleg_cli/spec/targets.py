"""Targets: what a run must show. One vocabulary for `horseleg check` (pass or fail) and `horseleg fit`
(minimise the weighted residuals), written in a targets file (`schema_version: 1`) or inline in a
mechanism file under `expect:`.

A target is one of six kinds, told apart by the key it carries:

* ``metric``: a gait or driver metric as `summary --json` prints it (SI units), e.g. ``stride_length``
  or ``drivers.crank.effort_peak``; with ``value`` and ``tolerance`` (absolute, or "N%" of |value|),
  or with ``min`` and/or ``max``;
* ``status``: the run's status (``ok``, ``lockup``, ``branch_jump``, ...), optionally with the ``time``
  it stopped at, so expected failures can be pinned;
* ``loop``: the range of a declared loop's ``input`` or ``output`` angle (degrees, as `classify`
  reports it) with a ``tolerance`` in degrees;
* ``path``: a point's path against a reference (an export CSV, a results file, or inline samples),
  the largest distance in the mechanism file's length unit, matched in time;
* ``classify``: a declared loop's type, label and transmission as `classify` reports them, over
  one run per declared level (the levels `classify` simulates);
* ``trend``: a metric that rises (or falls) at every step of one driver's values ``over`` several
  runs (a list of levels and numbers, or ``A:B:N``, N values from A to B), e.g. a depth that grows
  with L3.

Every kind takes an optional ``name`` and ``weight`` and the run it reads: driver ``drivers``
(levels or values in file units), ``set`` overrides (as `--set`) and an ``analysis``. The
``parameters`` block (free fields as `--set` paths with [low, high] bounds) is validated by `check`
and used by `fit`.

This module is the spec layer: it validates shapes and the names a mechanism defines (points, loops,
drivers, levels). Metric names, reference files and runs are the run layer's (`check/evaluate.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PlainValidator,
    Tag,
    ValidationError,
    WithJsonSchema,
    model_validator,
)
from pydantic_core import PydanticCustomError

from horseleg_cli.spec.settings import ANALYSES, RunOptions
from horseleg_cli.spec.source import Path, SourceMap, YamlProblem, load_yaml
from horseleg_cli.spec.types import Finite, NonNegative, Positive, SchemaVersion

SCHEMA_VERSION = 1
KINDS = ("metric", "status", "loop", "path", "trend", "classify")
TAG_PREFIX = "target:"  # the union tags below; spec.load drops them from error locations
# What a run can end with: `ok`, the core's numerical stops, `interrupted`, and `error` (a run that
# could not start, e.g. an override that makes the file invalid or unassemblable).
STATUSES = ("ok", "lockup", "branch_jump", "failed", "diverged", "integrator_failed", "interrupted", "error")

Word = Annotated[str, Field(min_length=1, max_length=200)]
Analysis = Literal[ANALYSES]  # type: ignore[valid-type]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def percent(text: Any) -> float | None:
    """'5%' -> 5.0; anything else -> None."""
    if isinstance(text, str) and text.strip().endswith("%"):
        try:
            value = float(text.strip()[:-1])
        except ValueError:
            return None
        return value if math.isfinite(value) else None
    return None


def _problem(message: str) -> PydanticCustomError:
    """A validation problem whose message is printed as written (no "Value error, " prefix)."""
    return PydanticCustomError("target_form", message.replace("{", "{{").replace("}", "}}"))


# ------------------------------------------------------------------------------- shared settings
class RunSettings(_Strict):
    """How the runs are made, for every target of the file; each field defaults to the mechanism
    file's `analysis` block (and t_end to one crank period)."""

    analysis: Analysis | None = None
    dt: Positive | None = Field(None, description="time step, s")
    t_end: Positive | None = Field(None, description="end time, s")

    def options(self) -> RunOptions:
        """This block as its layer of the settings tree (`spec.settings`), over the mechanism file's."""
        return RunOptions(analysis=self.analysis, dt=self.dt, t_end=self.t_end)


class GroundSettings(_Strict):
    """The stance rule for this target's gait metrics, in place of the mechanism file's `gait` block:
    the same fields and forms (a tolerance such as 0.001, "1mm" or "2%")."""

    ground_tolerance: Positive | str | None = None
    ground_line: Finite | None = None
    stance_direction: Literal["+x", "-x"] | None = None


def _number_or_percent(v: Any, number_ok, percent_ok, bad_number: str, bad_percent: str, example: str) -> float | str:
    """A number (`number_ok`), or a percentage 'N%' (`percent_ok`), kept as its text. Text that reads
    as a number is one: YAML 1.1 reads `1e-5` (no dot) as text."""
    if isinstance(v, str) and percent(v) is not None:
        if not percent_ok(percent(v)):
            raise _problem(bad_percent)
        return v.strip()
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            raise _problem(f"is neither a number nor a percentage such as '{example}'") from None
    if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and number_ok(v)):
        raise _problem(bad_number)
    return float(v)


def _tolerance(v: Any) -> float | str:
    """A positive number, or a positive percentage 'N%'."""
    return _number_or_percent(v, lambda x: x > 0, lambda p: p > 0, "must be a positive number or a percentage "
                              "such as '2%'", "must be a positive percentage", "2%")


Tolerance = Annotated[
    float | str,
    PlainValidator(_tolerance),
    WithJsonSchema({"anyOf": [{"type": "number", "exclusiveMinimum": 0},
                              {"type": "string", "pattern": r"^\s*[0-9.eE+-]+\s*%\s*$"}]}),
]


class _Target(_Strict):
    """Fields every target has: a name, a weight, and the run it reads."""

    name: Word | None = Field(None, description="default: a readable description")
    weight: NonNegative = Field(1.0, description="fit: weight of this target's squared residual")
    drivers: dict[Word, str | Finite] = Field(
        default_factory=dict, description="driver levels or values (file units) of this target's run"
    )
    set_: dict[Word, Any] = Field(
        default_factory=dict, alias="set", description="field overrides of this target's run, as --set PATH=VALUE"
    )
    analysis: Analysis | None = Field(None, description="default: the file's (inverse when a driver metric needs it)")


# ------------------------------------------------------------------------------------- the kinds
class MetricTarget(_Target):
    """A metric of the run, as `summary --json` prints it (SI units): `value` with a `tolerance`
    (absolute, or "N%" of |value|), or `min` and/or `max`."""

    metric: str = Field(
        min_length=1, pattern=r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_.\-]+)?$",
        description="a metric name, or drivers.<driver>.<metric>",
    )
    value: Finite | None = None
    tolerance: Tolerance | None = Field(None, description="absolute (SI), or 'N%' of |value|")
    min: Finite | None = None
    max: Finite | None = None
    scale: Positive | None = Field(
        None,
        description="min/max only: the residual falls from 1 at the bound to 0 this far inside it "
        "(default: half the band with both bounds, else 10 % of |bound|, or 1 for a bound of 0)",
    )
    gait: GroundSettings | None = None

    @model_validator(mode="after")
    def _one_form(self) -> MetricTarget:
        bounded = self.min is not None or self.max is not None
        if self.value is None and not bounded:
            raise _problem("give value and tolerance, or min and/or max")
        if self.value is not None and bounded:
            raise _problem("give either value and tolerance or min/max, not both")
        if self.value is not None:
            if self.tolerance is None:
                raise _problem("value needs a tolerance (absolute, or 'N%' of the value)")
            if isinstance(self.tolerance, str):
                if self.value == 0:
                    raise _problem("a relative tolerance needs a non-zero value; give an absolute one")
            if self.scale is not None:
                raise _problem("scale belongs to min/max targets; value targets use tolerance")
        else:
            if self.tolerance is not None:
                raise _problem("min/max take no tolerance (use scale for the residual's scale)")
            if self.min is not None and self.max is not None and self.min > self.max:
                raise _problem(f"min {self.min:g} is above max {self.max:g}")
        return self

    def abs_tolerance(self) -> float:
        pct = percent(self.tolerance)
        return abs(float(self.value)) * pct / 100.0 if pct is not None else float(self.tolerance)

    def hinge_scale(self) -> float:
        if self.scale is not None:
            return float(self.scale)
        if self.min is not None and self.max is not None and self.max > self.min:
            return 0.5 * (self.max - self.min)
        bound = self.min if self.min is not None else self.max
        return 0.1 * abs(bound) if bound else 1.0


class StatusTarget(_Target):
    """The run's status; with `time`, also the time the run stopped at (its last sample), in s."""

    status: Literal[STATUSES]  # type: ignore[valid-type]
    time: NonNegative | None = None
    time_tolerance: Positive | None = Field(None, description="s; required with time")

    @model_validator(mode="after")
    def _time_pair(self) -> StatusTarget:
        if (self.time is None) != (self.time_tolerance is None):
            raise _problem("time and time_tolerance go together")
        return self


class LoopTarget(_Target):
    """The range [lo, hi] in degrees of a declared loop's input or output angle over the last crank
    period of the run, as `classify` reports it (lo in [0, 360), a whole turn reads [0, 360])."""

    loop: Word
    angle: Literal["input", "output"]
    range: tuple[Finite, Finite] = Field(description="[lo, hi] in degrees")
    tolerance: Positive = Field(description="degrees, on each end of the range")

    @model_validator(mode="after")
    def _ordered(self) -> LoopTarget:
        if self.range[0] > self.range[1]:
            raise _problem(f"range [{self.range[0]:g}, {self.range[1]:g}] must have lo <= hi")
        return self


class PathReference(_Strict):
    """Where the reference path comes from: a file (`reference`: an export CSV with columns time, x,
    y; an export directory; or a results file, with `run`) or inline `samples` [t, x, y] in s and
    the mechanism file's length unit. Relative file names start at the file that names them."""

    point: Word
    reference: Word | None = None
    run: Word | int | None = Field(None, description="the run of a results file or export directory")
    reference_point: Word | None = Field(None, description="the point in the reference (default: point)")
    samples: list[tuple[Finite, Finite, Finite]] | None = Field(None, min_length=1)

    @model_validator(mode="after")
    def _one_source(self) -> PathReference:
        if (self.reference is None) == (self.samples is None):
            raise _problem("give either reference (a file) or samples ([t, x, y] rows)")
        if self.samples is not None:
            if self.run is not None or self.reference_point is not None:
                raise _problem("run and reference_point belong to a reference file, not to samples")
            times = [s[0] for s in self.samples]
            if any(b <= a for a, b in zip(times, times[1:], strict=False)):
                raise _problem("the samples' times must increase")
        return self


class PathTarget(_Target):
    """A point's path against a reference: the largest distance between the point and the reference,
    in the mechanism file's length unit, with the run interpolated at the reference's times."""

    path: PathReference
    tolerance: Positive = Field(description="largest allowed distance, in the mechanism file's length unit")


class ClassifyTarget(_Target):
    """A declared loop's class as `classify` reports it: its `type` (the Grashof class of a
    crank-driven four-bar, its Muller code otherwise, `foot` for a rigid triangle, `5R`, ...), its
    `label` (biological where the transmission is linear) and its `transmission` (linear at every
    level, or not); at least one of them. Its runs are the ones `classify` makes: every declared
    level of the distance drivers that declare levels, each held."""

    classify: Word = Field(description="a loop the mechanism declares under loops:")
    type: Word | None = Field(None, description="crank-rocker, 2Plsls, 5R, foot, ... as classify prints it")
    label: Literal["biological", "engineering"] | None = None
    transmission: Literal["linear", "non-linear"] | None = None

    @model_validator(mode="after")
    def _something(self) -> ClassifyTarget:
        if self.type is None and self.label is None and self.transmission is None:
            raise _problem("give the loop's type, label or transmission (any of them)")
        if self.drivers:
            raise _problem("a classify target runs at every declared level, as classify does: it takes no drivers")
        return self

    def wanted(self) -> dict[str, str]:
        return {k: v for k, v in (("type", self.type), ("label", self.label), ("transmission", self.transmission))
                if v is not None}


def _over_range(text: str) -> tuple[str, str, int] | None:
    """'A:B:N' -> (A, B, N): N values from A to B (levels or numbers), ends included; else None."""
    parts = [p.strip() for p in text.split(":")]
    if len(parts) != 3 or not all(parts):
        return None
    try:
        count = int(parts[2])
    except ValueError:
        return None
    return parts[0], parts[1], count


def _over_values(v: Any) -> Any:
    if isinstance(v, str):
        found = _over_range(v)
        if found is None:
            raise _problem(f"'{v}' is neither a list of levels and values nor a range 'A:B:N' (e.g. 'min:max:7')")
        if found[2] < 2:
            raise _problem(f"'{v}': a trend needs at least 2 values")
        return v.strip()
    if isinstance(v, list | tuple) and len(v) < 2:
        raise _problem("a trend needs at least 2 values")
    return v


OverValues = Annotated[list[Word | Finite] | str, BeforeValidator(_over_values)]


class TrendTarget(_Target):
    """A metric that rises (`direction: increasing`) or falls at every step of one driver's values
    `over` several runs: the smallest step, signed so that the wanted direction is positive, must
    be >= 0. `over` is {driver: values}, the values a list of levels and numbers (file units) or a
    range 'A:B:N' (N values from A to B, ends included; A and B levels or numbers). The other
    fields are a metric target's: `drivers` holds the other drivers, `gait` the stance rule."""

    trend: str = Field(
        min_length=1, pattern=r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_.\-]+)?$",
        description="a metric name, or drivers.<driver>.<metric>",
    )
    over: dict[Word, OverValues] = Field(description="one driver and its values, in order")
    direction: Literal["increasing", "decreasing"] = "increasing"
    scale: Positive | None = Field(
        None, description="the residual falls from 1 at a flat step to 0 at a step this large (default: 1)")
    gait: GroundSettings | None = None

    @property
    def metric(self) -> str:
        return self.trend

    @property
    def driver(self) -> str:
        return next(iter(self.over))

    @model_validator(mode="after")
    def _one_driver(self) -> TrendTarget:
        if len(self.over) != 1:
            raise _problem(f"over names one driver and its values (got {len(self.over)} drivers)")
        if self.driver in self.drivers:
            raise _problem(f"driver '{self.driver}' is both in over and in drivers")
        return self

    def hinge_scale(self) -> float:
        return 1.0 if self.scale is None else float(self.scale)

    def values(self, levels: dict[str, float]) -> list[str]:
        """The driver settings of the runs, in order, as `drivers:` takes them: a level by its name
        (so the run is the one a target at that level reads), a number as its text (file units).
        `levels`: the driver's declared levels (file units)."""
        over = self.over[self.driver]
        if not isinstance(over, str):
            return [v if isinstance(v, str) else repr(float(v)) for v in over]
        a, b, count = _over_range(over)
        ends = [float(levels[e]) if e in levels else float(e) for e in (a, b)]
        step = (ends[1] - ends[0]) / (count - 1)
        inner = [repr(float(ends[0] + k * step)) for k in range(1, count - 1)]
        return [a, *inner, b]

    def ends(self) -> list[str]:
        """The values a check of names must look at: each listed one, or the range's two ends."""
        over = self.over[self.driver]
        if isinstance(over, str):
            a, b, _ = _over_range(over)
            return [a, b]
        return [v for v in over if isinstance(v, str)]


def _kind(value: Any) -> str | None:
    if isinstance(value, dict):
        found = [k for k in KINDS if k in value]
        return TAG_PREFIX + found[0] if len(found) == 1 else None
    for k, cls in zip(KINDS, (MetricTarget, StatusTarget, LoopTarget, PathTarget, TrendTarget, ClassifyTarget),
                      strict=True):
        if isinstance(value, cls):
            return TAG_PREFIX + k
    return None


Target = Annotated[
    Annotated[MetricTarget, Tag(TAG_PREFIX + "metric")]
    | Annotated[StatusTarget, Tag(TAG_PREFIX + "status")]
    | Annotated[LoopTarget, Tag(TAG_PREFIX + "loop")]
    | Annotated[PathTarget, Tag(TAG_PREFIX + "path")]
    | Annotated[TrendTarget, Tag(TAG_PREFIX + "trend")]
    | Annotated[ClassifyTarget, Tag(TAG_PREFIX + "classify")],
    Discriminator(
        _kind,
        custom_error_type="target_kind",
        custom_error_message="a target is a mapping with exactly one of the keys " + ", ".join(KINDS),
    ),
]


def kind_of(target: Any) -> str:
    return (_kind(target) or "")[len(TAG_PREFIX):]


def _low_below_high(bounds: tuple[float, float]) -> tuple[float, float]:
    if not bounds[0] < bounds[1]:
        raise _problem(f"bounds [{bounds[0]:g}, {bounds[1]:g}] must have low < high")
    return bounds


def _two_values(v: Any) -> Any:
    if isinstance(v, list | tuple) and len(v) != 2:
        raise _problem(f"bounds are [low, high], two numbers (got {len(v)} value{'s' if len(v) != 1 else ''})")
    return v


Bounds = Annotated[tuple[Finite, Finite], BeforeValidator(_two_values), AfterValidator(_low_below_high)]


# ---------------------------------------------------------------------------------- fit's blocks
class TiedParameter(_Strict):
    """A field that follows a free parameter: value = scale * (that parameter) + offset, e.g. the
    opposite sides of a parallelogram kept equal. The tied field is rewritten in the fitted file too."""

    same_as: Word = Field(description="the free parameter (a path under parameters, with bounds) it follows")
    scale: Finite = 1.0
    offset: Finite = Field(0.0, description="in the mechanism file's units")


def _parameter_form(value: Any) -> str | None:
    if isinstance(value, list | tuple):
        return TAG_PREFIX + "bounds"
    if isinstance(value, dict | TiedParameter):
        return TAG_PREFIX + "tie"
    return None


Parameter = Annotated[
    Annotated[Bounds, Tag(TAG_PREFIX + "bounds")] | Annotated[TiedParameter, Tag(TAG_PREFIX + "tie")],
    Discriminator(
        _parameter_form,
        custom_error_type="parameter_form",
        custom_error_message="a parameter is [low, high] bounds or {same_as: PATH} (a tied field)",
    ),
]


class AboveLowest(_Strict):
    """Named points stay above the lowest point of a reference point's path (default: the end
    effector's), by `margin`, at every instant of every constraint run."""

    points: list[Word] = Field(min_length=1)
    margin: NonNegative = Field(0.0, description="in the mechanism file's length unit")
    of: Word | None = Field(None, description="the point whose lowest point counts (default: end_effector)")


def _floor(v: Any) -> float | str:
    """A conditioning floor: a number in [0, 1), or 'N%' of the start design's median conditioning."""
    return _number_or_percent(v, lambda x: 0 <= x < 1, lambda p: 0 <= p <= 100, "must be a number in [0, 1) or "
                              "a percentage such as '10%' of the start design's", "a relative floor is a percentage "
                              "between 0 and 100", "10%")


Floor = Annotated[
    float | str,
    PlainValidator(_floor),
    WithJsonSchema({"anyOf": [{"type": "number", "minimum": 0, "exclusiveMaximum": 1},
                              {"type": "string", "pattern": r"^\s*[0-9.eE+-]+\s*%\s*$"}]}),
]
DEFAULT_CONDITIONING = "10%"


class Constraints(_Strict):
    """fit's hard requirements: a candidate that misses one is rejected, never scored. Every
    candidate must assemble and turn its crank through a whole period (status ok) at every
    constraint level; the rest are optional floors."""

    drivers: dict[Word, list[str | Finite]] | None = Field(
        None, description="driver levels (or values) the requirements must hold at, all combinations "
        "(default: every declared level of every driver that has levels)",
    )
    conditioning: Floor | None = Field(
        DEFAULT_CONDITIONING,
        description="floor of the smallest reciprocal condition number (sigma_min / sigma_max of the "
        "scaled constraint Jacobian) over the cycle: a number, or 'N%' of the start design's median over "
        "its samples; null: off",
    )
    above_lowest: AboveLowest | None = None


Count = Annotated[int, Field(ge=1, le=1_000_000)]


class SearchSettings(_Strict):
    """How a stage searches. `global`: differential evolution, then a least-squares polish;
    `local`: the least-squares polish alone, from the current design."""

    method: Literal["global", "local"] = "global"
    dt: Positive | None = Field(None, description="time step of the search's runs, s (default: run.dt)")
    popsize: Count = Field(15, description="DE population = popsize x number of free parameters")
    maxiter: Annotated[int, Field(ge=0, le=1_000_000)] = Field(100, description="DE generations at most")
    tol: NonNegative = Field(0.01, description="DE stops when the population's spread of cost is this "
                                               "fraction of its mean")
    mutation: Annotated[float, Field(ge=0, le=2)] | tuple[Annotated[float, Field(ge=0, le=2)],
                                                           Annotated[float, Field(ge=0, le=2)]] = (0.5, 1.0)
    recombination: Annotated[float, Field(ge=0, le=1)] = 0.7
    strategy: Literal["best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp", "best2bin",
                      "best2exp", "currenttobest1bin", "currenttobest1exp", "randtobest1bin",
                      "randtobest1exp"] = "best1bin"
    init: Literal["latinhypercube", "sobol", "halton", "random"] = "latinhypercube"
    around: Positive | None = Field(
        None, description="DE's first population around the current design instead of over the bounds: "
        "normal, with this fraction of each parameter's range as its standard deviation")
    polish: bool = Field(True, description="global: polish the best candidate by least squares")
    polish_iterations: Count = Field(30, description="least-squares Jacobians at most (each costs "
                                                     "one evaluation per free parameter)")
    compass_steps: Annotated[int, Field(ge=0, le=1_000_000)] = Field(
        20, description="after least squares, compass-search batches at most (each costs two evaluations "
                        "per free parameter; 0: none). Least squares stops where a finite-difference "
                        "Jacobian points the wrong way (gait metrics jump when a sample enters or leaves "
                        "stance); the compass search moves one parameter at a time and needs no gradient")


class Stage(SearchSettings):
    """One step of a staged fit: some parameters against some targets; the others stay at the values
    the stages before left (the file's at first)."""

    name: Word | None = None
    parameters: list[Word] | None = Field(None, description="free parameters of this stage (default: all)")
    targets: list[Word] | None = Field(None, description="target names this stage minimises (default: all)")

    def settings(self, base: SearchSettings) -> SearchSettings:
        """The file's `search` settings with this stage's own on top."""
        own = {k: getattr(self, k) for k in self.model_fields_set if k in SearchSettings.model_fields}
        return base.model_copy(update=own)


class Expectations(_Strict):
    """Targets a mechanism must meet, and (for `fit`) the free parameters, constraints and search.
    Inline in a mechanism file under `expect:`, or a targets file (`schema_version: 1` added)."""

    run: RunSettings = RunSettings()
    parameters: dict[Word, Parameter] = Field(
        default_factory=dict,
        description="fit only: free fields as --set paths with [low, high] bounds, or tied {same_as: PATH}",
    )
    constraints: Constraints = Field(Constraints(), description="fit only: hard requirements")
    search: SearchSettings = Field(SearchSettings(), description="fit only: how to search")
    stages: list[Stage] | None = Field(None, min_length=1, description="fit only: a staged fit, run in order")
    targets: list[Target] = Field(min_length=1)

    def free_parameters(self) -> dict[str, tuple[float, float]]:
        return {p: v for p, v in self.parameters.items() if not isinstance(v, TiedParameter)}

    def tied_parameters(self) -> dict[str, TiedParameter]:
        return {p: v for p, v in self.parameters.items() if isinstance(v, TiedParameter)}


class TargetsFile(Expectations):
    """A targets file: `horseleg check FILE --targets T.yaml`, `horseleg fit FILE --targets T.yaml`."""

    schema_version: SchemaVersion


# ----------------------------------------------------------------------------------- loading
@dataclass(frozen=True)
class LoadedTargets:
    """Validated targets with where they were written: `prefix` is their path in the document
    (("expect",) inline), `base` the directory relative references start at."""

    spec: Expectations
    file: str
    source: SourceMap
    prefix: Path = ()
    base: FsPath = FsPath(".")

    def where(self, path: Path = ()) -> str:
        return self.source.where((*self.prefix, *path))

    def target_where(self, index: int, *path: str | int) -> str:
        return self.where(("targets", index, *path))


def parse_targets(text: str, file: str = "<targets>") -> LoadedTargets:
    """Validate a targets file's text; SpecError with file:line:column for every problem."""
    from horseleg_cli.errors import SpecError
    from horseleg_cli.spec.load import _locate_pydantic

    try:
        data, smap = load_yaml(text, file)
    except YamlProblem as exc:
        loc = f"{file}:{exc.line}:{exc.column}" if exc.line else file
        message = exc.message
        if exc.line is None and "holds no fields" in message:
            message = "the file holds no fields; a targets file has schema_version: 1 and targets: [...]"
        raise SpecError(file, [(loc, message)]) from None
    try:
        spec = TargetsFile.model_validate(data)
    except ValidationError as exc:
        raise SpecError(file, [_locate_pydantic(e, data, smap) for e in exc.errors()]) from None
    return LoadedTargets(spec, file, smap, (), FsPath(file).parent)


def load_targets(file: str | FsPath) -> LoadedTargets:
    from horseleg_cli.spec.load import read_text

    return parse_targets(read_text(file), str(file))


def inline_targets(loaded) -> LoadedTargets | None:
    """A loaded mechanism file's own `expect:` block (spec.load.LoadedSpec), or None."""
    expect = loaded.spec.expect
    if expect is None:
        return None
    return LoadedTargets(expect, loaded.file, loaded.source, ("expect",), FsPath(loaded.file).parent)


def looks_like_targets_file(data: Any) -> bool:
    """A YAML document that is a targets file rather than a mechanism file."""
    return isinstance(data, dict) and "targets" in data and "points" not in data and "bodies" not in data


# --------------------------------------------------------------------------------- name checks
def check_target_names(expect: Expectations, mechanism) -> list[tuple[Path, str]]:
    """Names the targets use that the mechanism (a spec.schema.MechanismSpec) must define: drivers
    and their levels, loops and their angles, points. Paths are relative to the targets' prefix."""
    from horseleg_cli.spec.load import suggest

    problems: list[tuple[Path, str]] = []
    points, loops, drivers = set(mechanism.points), mechanism.loops, mechanism.drivers
    for i, t in enumerate(expect.targets):
        base: Path = ("targets", i)
        for name, value in t.drivers.items():
            if name not in drivers:
                listed = ", ".join(drivers) or "none"
                problems.append(((*base, "drivers", name),
                                 f"no driver named '{name}'{suggest(name, drivers)}; drivers: {listed}"))
                continue
            levels = getattr(drivers[name], "levels", None) or {}
            if isinstance(value, str) and value not in levels and not is_number(value):
                declared = ", ".join(levels) or "none declared"
                problems.append(((*base, "drivers", name),
                                 f"driver '{name}': '{value}' is neither a number nor a level"
                                 f"{suggest(value, levels)} (levels: {declared})"))
        if isinstance(t, LoopTarget):
            if t.loop not in loops:
                listed = ", ".join(loops) or "none declared"
                problems.append(((*base, "loop"), f"no loop named '{t.loop}'{suggest(t.loop, loops)}; loops: {listed}"))
            elif getattr(loops[t.loop], t.angle) is None:
                problems.append(((*base, "angle"), f"loop '{t.loop}' declares no {t.angle} angle "
                                 f"(add `{t.angle}: [P, Q]` or `[P, Q, R]` to it under loops:)"))
        if isinstance(t, TrendTarget):
            problems += _over_problems(t, drivers, base)
        if isinstance(t, ClassifyTarget) and t.classify not in loops:
            listed = ", ".join(loops) or "none declared"
            problems.append(((*base, "classify"),
                             f"no loop named '{t.classify}'{suggest(t.classify, loops)}; loops: {listed}"))
        if isinstance(t, PathTarget) and t.path.point not in points:
            problems.append(((*base, "path", "point"),
                             f"no point named '{t.path.point}'{suggest(t.path.point, points)}"))
    return problems + _fit_block_problems(expect, mechanism)


def _over_problems(t: TrendTarget, drivers, base: Path) -> list[tuple[Path, str]]:
    """A trend's driver must exist, and each value it names by text be one of its levels or a number."""
    from horseleg_cli.spec.load import suggest

    name = t.driver
    where = (*base, "over", name)
    if name not in drivers:
        return [(where, f"no driver named '{name}'{suggest(name, drivers)}; drivers: {', '.join(drivers) or 'none'}")]
    levels = getattr(drivers[name], "levels", None) or {}
    return [(where, f"driver '{name}': '{v}' is neither a number nor a level{suggest(v, levels)} "
             f"(levels: {', '.join(levels) or 'none declared'})")
            for v in t.ends() if v not in levels and not is_number(v)]


def _fit_block_problems(expect: Expectations, mechanism) -> list[tuple[Path, str]]:
    """Names fit's blocks use: tied parameters' sources, constraint points and drivers, stage
    parameters. (Stage target names are the run layer's: a target's default name needs it.)"""
    from horseleg_cli.spec.load import suggest

    problems: list[tuple[Path, str]] = []
    free = list(expect.free_parameters())
    for path, tie in expect.tied_parameters().items():
        if tie.same_as not in free:
            listed = f" (free: {', '.join(free)})" if free else ""
            problems.append((("parameters", path, "same_as"), f"same_as '{tie.same_as}' must name a parameter "
                             f"with bounds{suggest(tie.same_as, free)}{listed}"))
    points, drivers = set(mechanism.points), mechanism.drivers
    above = expect.constraints.above_lowest
    if above is not None:
        for i, p in enumerate(above.points):
            if p not in points:
                problems.append((("constraints", "above_lowest", "points", i),
                                 f"no point named '{p}'{suggest(p, points)}"))
        if above.of is not None and above.of not in points:
            problems.append((("constraints", "above_lowest", "of"),
                             f"no point named '{above.of}'{suggest(above.of, points)}"))
        if above.of is None and mechanism.end_effector is None:
            problems.append((("constraints", "above_lowest"), "the mechanism names no end_effector: give `of: POINT`"))
    for name, values in (expect.constraints.drivers or {}).items():
        if name not in drivers:
            problems.append((("constraints", "drivers", name), f"no driver named '{name}'{suggest(name, drivers)}; "
                             f"drivers: {', '.join(drivers) or 'none'}"))
            continue
        levels = getattr(drivers[name], "levels", None) or {}
        for i, v in enumerate(values):
            if isinstance(v, str) and v not in levels and not is_number(v):
                problems.append((("constraints", "drivers", name, i), f"driver '{name}': '{v}' is neither a number "
                                 f"nor a level{suggest(v, levels)} (levels: {', '.join(levels) or 'none declared'})"))
    for i, stage in enumerate(expect.stages or []):
        for j, p in enumerate(stage.parameters or []):
            if p not in free:
                problems.append((("stages", i, "parameters", j), f"'{p}' is not a free parameter"
                                 f"{suggest(p, free)}" + (f" (free: {', '.join(free)})" if free else "")))
    return problems


def is_number(text: str) -> bool:
    """Text that reads as a finite number (a driver value rather than a level name)."""
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def targets_json_schema() -> dict:
    """The JSON Schema of targets files, for editors."""
    schema = TargetsFile.model_json_schema()
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema,
            "title": "horseleg targets file (schema_version 1)"}
