"""What a figure reads from a results file: the runs (datasets, metrics, a label each), the
linkage's geometry from the stored mechanism YAML, the metric window and the stance intervals.

Conventions:

* **Window.** Figures against time, paths and loops show one crank cycle: the metric window
  [t_end − T, t_end] of `analysis.gait.metrics_window`, closed with its last sample so the path
  closes. A run shorter than one period, or without a rotational driver, shows all its samples.
* **Stance** intervals are the metrics' (`analysis.metrics.run_metrics` under the one ground rule of
  the file); a run whose metrics could not be taken has none.
* **Labels** name the parameters that vary across the file's runs (``L3 = 0.106 m (avg)``), with as
  many significant digits as it takes to tell the runs apart (at least three); a file of one run is
  labelled with all its parameters, or with the mechanism's name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from horseleg_cli.analysis.gait import GroundRule, metrics_window
from horseleg_cli.analysis.metrics import parameters, run_metrics
from horseleg_cli.errors import ResultsFileError, SpecError, UsageError
from horseleg_cli.io.results import ResultsFile
from horseleg_cli.spec.schema import GROUND, MechanismSpec
from horseleg_cli.spec.units import field_unit


class NotApplicable(ResultsFileError):
    """A figure kind that does not apply to this file (exit 8: the file lacks the data it needs)."""


# ------------------------------------------------------------------------------------ geometry
@dataclass(frozen=True)
class BodyShape:
    name: str
    kind: str  # bar | triangle | rigid
    points: tuple[str, ...]


@dataclass(frozen=True)
class Slider:
    point: str
    axis: tuple[float, float]  # unit vector, global frame at the reference pose
    grounded: bool


@dataclass(frozen=True)
class Geometry:
    """How to draw the linkage: taken from the stored mechanism file, never from the solver."""

    bodies: tuple[BodyShape, ...]
    ground: tuple[str, ...]  # fixed points
    pins: tuple[str, ...]  # points of revolute joints
    pivots: tuple[str, ...]  # revolute joints to the ground: drawn with the ground symbol
    sliders: tuple[Slider, ...]
    actuators: tuple[tuple[str, str, str], ...]  # distance drivers (name, P, Q)
    points: tuple[str, ...]  # every point a body or the ground carries, labelled in drawings
    end_effector: str | None
    reference_point: str | None
    loops: dict[str, tuple[tuple[str, ...], tuple[str, ...] | None, tuple[str, ...] | None]]

    @classmethod
    def from_spec(cls, spec: MechanismSpec) -> Geometry:
        bodies = tuple(BodyShape(n, b.type, tuple(b.points)) for n, b in spec.bodies.items())
        pins, pivots, sliders = [], [], []
        for name, j in spec.joints.items():
            point = j.point or name
            if j.type == "revolute":
                pins.append(point)
                if GROUND in j.bodies:
                    pivots.append(point)
            else:
                ax = np.asarray(j.axis, dtype=float)
                n = float(np.hypot(*ax)) or 1.0
                sliders.append(Slider(point, (ax[0] / n, ax[1] / n), GROUND in j.bodies))
        actuators = tuple((n, *d.points) for n, d in spec.drivers.items() if d.type == "distance")
        carried = dict.fromkeys([*spec.ground, *(p for b in bodies for p in b.points)])
        loops = {
            n: (tuple(lp.joints), tuple(lp.input) if lp.input else None, tuple(lp.output) if lp.output else None)
            for n, lp in spec.loops.items()
        }
        return cls(bodies, tuple(spec.ground), tuple(dict.fromkeys(pins)), tuple(dict.fromkeys(pivots)),
                   tuple(sliders), actuators, tuple(carried), spec.end_effector, spec.reference_point, loops)


# ----------------------------------------------------------------------------------------- runs
@dataclass
class RunView:
    """One run of the file, read lazily; datasets are cached."""

    rf: ResultsFile
    name: str
    attrs: dict[str, Any]
    rule: GroundRule
    label: str = ""
    _cache: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def has(self, relpath: str) -> bool:
        return relpath in self._cache or self.rf.has(self.name, relpath)

    def fetch(self, relpath: str) -> np.ndarray:
        """The dataset, checked as a figure needs it: finite numbers, one row per sample (a point's
        positions two columns); anything else is a damaged file (exit 8), not a figure to draw."""
        if relpath not in self._cache:
            arr = self.rf.dataset(self.name, relpath)
            where = f"{self.rf.path}: run {self.name!r}: dataset {relpath!r}"
            if arr.dtype.kind not in "biuf":
                raise ResultsFileError(f"{where} holds {arr.dtype} values, not numbers")
            rows = len(arr) if relpath == "time" else len(self.time)
            if arr.ndim == 0 or len(arr) != rows or (relpath.startswith("points/") and arr.shape[1:] != (2,)):
                raise ResultsFileError(f"{where} has shape {arr.shape}; expected {rows} rows"
                                       + (" of (x, y)" if relpath.startswith("points/") else ""))
            if not np.all(np.isfinite(arr)):
                raise ResultsFileError(f"{where} holds values that are not finite numbers")
            self._cache[relpath] = arr
        return self._cache[relpath]

    def unit(self, relpath: str) -> str | None:
        return self.rf.unit(self.name, relpath)

    @property
    def time(self) -> np.ndarray:
        return self.fetch("time")

    def position(self, point: str) -> np.ndarray:
        return self.fetch(f"points/{point}/position")

    @property
    def samples(self) -> int:
        return len(self.time) if self.has("time") else 0

    @property
    def status(self) -> str:
        return str(self.attrs.get("status", "ok"))

    @cached_property
    def _metrics(self) -> tuple[dict | None, str]:
        return run_metrics(self.attrs, self.fetch, self.has, self.rule, f"{self.rf.path}: run {self.name!r}")

    @property
    def metrics(self) -> dict | None:
        return self._metrics[0]

    @property
    def note(self) -> str:
        """Why the run has no metrics ("" when it has)."""
        return self._metrics[1]

    @property
    def period(self) -> float | None:
        T = self.attrs.get("period")
        return float(T) if T is not None and math.isfinite(float(T)) and float(T) > 0 else None

    @cached_property
    def window(self) -> slice:
        """One crank cycle [t_end − T, t_end] (the metric window and its closing sample), else all."""
        t = self.time
        if self.period is not None and len(t) >= 4:
            try:
                w = metrics_window(t, self.period)
            except ValueError:
                return slice(0, len(t))
            return slice(w.start, min(w.stop + 1, len(t)))
        return slice(0, len(t))

    def instants(self, count: int) -> list[int]:
        """Up to ``count`` sample indices spread evenly over the window without its closing sample
        (which repeats the first instant of a full cycle), in time order."""
        w = self.window
        n = w.stop - w.start - (1 if w.stop - w.start > 1 else 0)
        return sorted({w.start + int(round(k * n / count)) for k in range(count)} - {w.start + n} or {w.start})

    @property
    def window_text(self) -> str:
        """What `window` covers, for a caption."""
        t = self.time[self.window]
        if self.period is None:
            return "all samples (no rotational driver, so no crank cycle)"
        if len(t) == len(self.time) and t[-1] - t[0] < self.period * (1 - 1e-9):
            return f"all {t[-1] - t[0]:.4g} s of the run (shorter than one crank cycle, T = {self.period:.4g} s)"
        return f"last crank cycle [t_end − T, t_end], T = {self.period:.4g} s"

    @property
    def stance(self) -> list[list[float]]:
        return list((self.metrics or {}).get("stance") or [])

    @property
    def flat_path(self) -> bool:
        """The end effector's path has no height (a slider's pin): the gait rule then calls the whole
        cycle stance, which figures do not draw, since there is no ground to stand on."""
        m = self.metrics or {}
        height, stride = m.get("step_height"), m.get("stride_length")
        return height is not None and height <= 1e-6 * (height + (stride or 0.0))

    @property
    def ground(self) -> tuple[float, float] | None:
        """The gait rule's ground height and its stance threshold (m), None for a run without
        metrics or a `flat_path`."""
        m = self.metrics
        if not m or m.get("stance_threshold") is None or self.flat_path:
            return None
        threshold = float(m["stance_threshold"])
        return threshold - float(m["ground_tolerance"]), threshold

    def stance_spans(self) -> list[tuple[float, float]]:
        """Stance as [start, end] time spans inside the window; an interval that wraps the window
        edge (lift-off < touchdown) gives two spans. None for a `flat_path`. Over a full crank cycle
        the window is [t_end - T, t_end], which starts up to one step before its first sample: the
        wrapped span starts there too, so the shaded time is the duty factor times T exactly."""
        t = self.time[self.window]
        if not len(t) or self.flat_path:
            return []
        t0, t1 = float(t[0]), float(t[-1])
        if self.period is not None and t1 - t0 < self.period <= t1 - float(self.time[0]):
            t0 = t1 - self.period
        spans = []
        for td, lo in self.stance:
            if lo >= td:
                spans.append((td, lo))
            else:
                spans += [(td, t1), (t0, lo)]
        return sorted(spans)

    @property
    def parameters(self) -> dict[str, Any]:
        return parameters(self.attrs)

    @property
    def driver_names(self) -> list[str]:
        return list(self.attrs.get("driver_names") or [])

    @property
    def analysis(self) -> str:
        return str(self.attrs.get("analysis", ""))


# ------------------------------------------------------------------------------------ the file
class FigureData:
    """A results file as figures see it. ``runs`` (names, labels or positions) selects the runs a
    figure draws; the default is every run. Labels are made over all the file's runs, so a run has
    the same label whichever runs are selected."""

    def __init__(self, rf: ResultsFile, rule: GroundRule, runs: Sequence[str] | None = None):
        from horseleg_cli.spec.load import parse_spec

        self.rf = rf
        self.path = rf.path
        self.rule = rule
        names = rf.run_names
        if not names:
            raise ResultsFileError(f"{rf.path}: the file holds no runs")
        try:
            self.spec: MechanismSpec = parse_spec(rf.mechanism_text, f"{rf.path}:/input/mechanism").spec
        except SpecError as exc:
            raise ResultsFileError(f"{rf.path}: the stored mechanism cannot be read: {exc.message}",
                                   details=exc.details) from None
        self.geometry = Geometry.from_spec(self.spec)
        self.all_runs = [RunView(rf, n, rf.run_attrs(n), rule) for n in names]
        self.swept = self._varying_parameters()
        for r in self.all_runs:
            r.label = self._label(r)
        picked = [self.resolve(q) for q in runs or []]
        self.runs = [r for r in self.all_runs if r.name in picked] if picked else list(self.all_runs)
        self.explicit_runs = bool(picked)

    @property
    def name(self) -> str:
        return self.spec.name or self.path.stem

    def resolve(self, query: str) -> str:
        """A run given by its name (``0001_L3=avg``), its label after the number (``L3=avg``) or its
        position (``1``)."""
        names = [r.name for r in self.all_runs]
        if query in names:
            return query
        by_label = [n for n in names if n.split("_", 1)[-1] == query]
        if len(by_label) == 1:
            return by_label[0]
        if query.lstrip("-").isdigit() and -len(names) <= int(query) < len(names):
            return names[int(query)]
        listed = ", ".join(names[:6]) + (", ..." if len(names) > 6 else "")
        raise UsageError(f"--run {query}: no such run in {self.path} (runs: {listed})")

    # -- parameters and labels ------------------------------------------------------------------
    def _varying_parameters(self) -> list[str]:
        keys = list(dict.fromkeys(k for r in self.all_runs for k in r.parameters if not k.endswith("_level")))
        out = []
        for k in keys:
            values = {repr(r.parameters.get(k)) for r in self.all_runs}
            if len(values) > 1:
                out.append(k)
        return out

    def parameter_unit(self, key: str) -> str | None:
        """The unit a parameter is stored in: SI for drivers, the file's units for `--set` fields."""
        d = self.spec.drivers.get(key)
        if d is not None:
            return "m" if d.type == "distance" else "rad"
        return field_unit(self.spec, key)

    def parameter_text(self, key: str) -> str:
        """The axis label of a swept parameter, e.g. ``L3 (m)``."""
        unit = self.parameter_unit(key)
        return f"{key} ({unit})" if unit else key

    def _digits(self, key: str) -> int:
        values = sorted({float(v) for r in self.all_runs
                         if isinstance(v := r.parameters.get(key), int | float) and not isinstance(v, bool)})
        for digits in range(3, 10):
            if len({f"{v:.{digits}g}" for v in values}) == len(values):
                return digits
        return 10

    def _label(self, run: RunView) -> str:
        params = run.parameters
        keys = self.swept or ([k for k in params if not k.endswith("_level")] if len(self.all_runs) == 1 else [])
        parts = []
        for k in keys:
            v = params.get(k)
            if v is None:
                continue
            if isinstance(v, int | float) and not isinstance(v, bool):
                unit = self.parameter_unit(k)
                text = f"{k} = {float(v):.{self._digits(k)}g}" + (f" {unit}" if unit else "")
            else:
                text = f"{k} = {v}"
            level = params.get(f"{k}_level")
            parts.append(text + (f" ({level})" if level else ""))
        if not parts:
            return self.name if len(self.all_runs) == 1 else run.name
        return ", ".join(parts)

    @property
    def ground_text(self) -> str:
        """What the gait rule's ground is, for a legend."""
        what = f"lowest {self.geometry.end_effector}" if self.rule.ground_line is None else "ground line"
        return f"ground of the gait rule ({what})"

    # -- what applies ---------------------------------------------------------------------------
    def end_effector_lacks(self, *quantities: str) -> str:
        """"" when the mechanism declares an end effector and a selected run stores these quantities
        of it (``position``, ``velocity``, ``acceleration``), else why not."""
        ee = self.geometry.end_effector
        if not ee:
            return "the mechanism declares no end_effector"
        if not any(all(r.has(f"points/{ee}/{q}") for q in quantities) for r in self.runs):
            return f"the runs hold no {' or '.join(quantities)} of the end effector {ee}"
        return ""

    def drawable(self) -> list[RunView]:
        """The selected runs that hold samples (a run stopped at its first step holds none)."""
        out = [r for r in self.runs if r.samples > 0]
        if not out:
            raise NotApplicable(f"{self.path}: the selected runs hold no samples")
        return out
