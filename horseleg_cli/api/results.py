"""Runs in Python: `Result` (one run, in memory or in a results file), `open` (a results file),
`summary`, `info` and `ground_rule`.

A `Result` reads like its run's group in the HDF5 file: the same dataset paths, units and
attributes (docs/results-format.md), SI throughout. Datasets of a run in a file are read when they
are asked for, never all at once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from horseleg_cli.analysis.ground import GroundChoice, spec_of
from horseleg_cli.analysis.ground import ground_rule as _resolve_rule
from horseleg_cli.errors import ResultsFileError, printable
from horseleg_cli.spec.load import suggest

# ------------------------------------------------------------------------------------ sources


class MemoryRun:
    """A run's datasets in memory: path -> (array, unit), as `simulation.run.datasets` makes them."""

    def __init__(self, datasets: Mapping[str, tuple[np.ndarray, str | None]]):
        self.datasets = datasets

    def fetch(self, path: str) -> np.ndarray:
        return self.datasets[path][0]

    def has(self, path: str) -> bool:
        return path in self.datasets

    def unit(self, path: str) -> str | None:
        return self.datasets[path][1]

    def paths(self) -> list[str]:
        return list(self.datasets)


class FileRun:
    """A run of an open results file (io.results.ResultsFile)."""

    def __init__(self, rf, name: str):
        self.rf, self.name = rf, name

    def fetch(self, path: str) -> np.ndarray:
        return self.rf.dataset(self.name, path)

    def has(self, path: str) -> bool:
        return self.rf.has(self.name, path)

    def unit(self, path: str) -> str | None:
        return self.rf.unit(self.name, path)

    def paths(self) -> list[str]:
        return [p for p, *_ in self.rf.list_datasets(self.name)]


class PathRun:
    """A run of a results file on disk, opened for each read (a run streamed to a file: its
    datasets stay on disk until asked for, and no file handle is left open)."""

    def __init__(self, path: Path, name: str):
        self.path, self.name = path, name

    def _with(self, read: Callable):
        from horseleg_cli.io.results import ResultsFile

        with ResultsFile(self.path) as rf:
            return read(FileRun(rf, self.name))

    def fetch(self, path: str) -> np.ndarray:
        return self._with(lambda s: s.fetch(path))

    def has(self, path: str) -> bool:
        return self._with(lambda s: s.has(path))

    def unit(self, path: str) -> str | None:
        return self._with(lambda s: s.unit(path))

    def paths(self) -> list[str]:
        return self._with(lambda s: s.paths())


# ---------------------------------------------------------------------------------- the views
class _Part:
    """The datasets under one prefix of a run (`points/foot/...`), by their last name."""

    _what = ""

    def __init__(self, result: Result, name: str):
        self._result, self.name = result, name

    def __getitem__(self, quantity: str) -> np.ndarray:
        return self._result[f"{self._what}/{self.name}/{quantity}"]

    def __repr__(self) -> str:
        return f"<{self._what[:-1]} {self.name!r} of run {self._result.name!r}>"


class PointData(_Part):
    """A named point: `position`, `velocity`, `acceleration`, each (N, 2) in m, m/s, m/s^2."""

    _what = "points"
    position = property(lambda self: self["position"])
    velocity = property(lambda self: self["velocity"])
    acceleration = property(lambda self: self["acceleration"])


class BodyData(_Part):
    """A moving body's coordinates [x, y, phi] at its centre of mass: `q`, `qd`, `qdd`, each (N, 3)."""

    _what = "bodies"
    q = property(lambda self: self["q"])
    qd = property(lambda self: self["qd"])
    qdd = property(lambda self: self["qdd"])


class DriverData(_Part):
    """A driver: `value` (N,) rad or m and `target` (its f(t)); for inverse and dynamic runs `effort`
    (N m or N: the effort delivered to the mechanism) and `power` (W)."""

    _what = "drivers"
    value = property(lambda self: self["value"])
    target = property(lambda self: self["target"])
    effort = property(lambda self: self["effort"])
    power = property(lambda self: self["power"])


class JointData(_Part):
    """A joint: in every run `angle` (N, k - 1) rad, each further body's angle relative to the
    first, for a pin, or `travel` (N, 1) m along the axis for a slider, both zero at the reference
    pose; for inverse and dynamic runs `reaction` (N, k - 1, 2) N, the force on each body after the
    first, global frame, and `reaction_moment` (N, k - 1) N m for a slider."""

    _what = "joints"
    angle = property(lambda self: self["angle"])
    travel = property(lambda self: self["travel"])
    reaction = property(lambda self: self["reaction"])
    reaction_moment = property(lambda self: self["reaction_moment"])


class EnergyData:
    """`kinetic` and `potential` energy, (N,) J."""

    def __init__(self, result: Result):
        self._result = result

    kinetic = property(lambda self: self._result["energy/kinetic"])
    potential = property(lambda self: self._result["energy/potential"])


# ------------------------------------------------------------------------------------ one run
class Result:
    """One run: its attributes and datasets as the results file has them.

    `res.point("foot").position`, `res.body("crank").q`, `res.driver("crank").effort`,
    `res.joint("O").reaction`, `res.energy.kinetic`, or any dataset by its path,
    `res["points/foot/position"]`; `res.datasets` lists the paths. `metrics()` are those `summary`
    prints. A missing dataset raises ResultsFileError naming what the run has."""

    def __init__(self, name: str, attrs: Mapping[str, Any], source, *, mechanism_text: str | None = None,
                 spec=None, message: str | None = None, details: list[str] | None = None, exit_code: int = 0,
                 metrics_source=None, mechanism=None, command: str | None = None, file: Path | None = None):
        self.name = name
        self.attrs = dict(attrs)
        self._source = source
        self._metrics_source = metrics_source or source
        self._mechanism_text = mechanism_text
        self._spec = spec
        self._mechanism = mechanism
        self._message = message
        self.details = list(details or [])
        self.exit_code = exit_code  # the command line's exit code for this status (0: ok)
        self._command = command
        self.file = file  # the results file holding the run, if any

    @classmethod
    def from_record(cls, record, **kwargs) -> Result:
        """A run in memory, from its io.results.RunRecord; its attributes as its file would give
        them back."""
        from horseleg_cli.io.results import stored_attrs

        return cls(record.name, stored_attrs(record), MemoryRun(record.datasets), **kwargs)

    # ----------------------------------------------------------------------- what it is
    @property
    def status(self) -> str:
        """"ok", or why the run stopped: "lockup", "branch_jump", "failed", "diverged",
        "integrator_failed", "interrupted", "error"."""
        return str(self.attrs.get("status", "ok"))

    @property
    def message(self) -> str:
        return self._message if self._message is not None else str(self.attrs.get("message") or "")

    @property
    def analysis(self) -> str:
        return str(self.attrs.get("analysis", ""))

    @property
    def parameters(self) -> dict[str, Any]:
        """The driver values (SI, with `<driver>_level`) and `set` overrides (file units) of the run."""
        return dict(self.attrs.get("parameters") or {})

    @property
    def samples(self) -> int:
        return int(self.attrs.get("samples") or 0)

    @property
    def mechanism(self):
        """The Mechanism the run was made from (for a run read from a file, its stored text)."""
        if self._mechanism is None:
            from horseleg_cli.api.mechanism import loads

            if self._mechanism_text is None:
                raise ResultsFileError(f"run {self.name!r}: no mechanism is stored with it")
            self._mechanism = loads(self._mechanism_text, file=f"{self.file or '<results>'}:/input/mechanism")
        return self._mechanism

    # ----------------------------------------------------------------------- datasets
    @property
    def datasets(self) -> list[str]:
        """The run's dataset paths, in the order they were written."""
        return self._source.paths()

    def __contains__(self, path: str) -> bool:
        return self._source.has(path)

    def __getitem__(self, path: str) -> np.ndarray:
        if not self._source.has(path):
            raise ResultsFileError(self._missing(path))
        return self._source.fetch(path)

    def unit(self, path: str) -> str | None:
        if not self._source.has(path):
            raise ResultsFileError(self._missing(path))
        return self._source.unit(path)

    def _missing(self, path: str) -> str:
        paths = self.datasets
        parts = path.split("/")
        if len(parts) == 3 and parts[0] in ("points", "bodies", "drivers", "joints"):
            names = list(dict.fromkeys(p.split("/")[1] for p in paths if p.startswith(parts[0] + "/")))
            if parts[1] not in names:
                return (f"run {self.name!r} has no {parts[0][:-1]} named {parts[1]!r}{suggest(parts[1], names)} "
                        f"({parts[0]}: {', '.join(names) or 'none'})")
            if parts[0] in ("drivers", "joints") and parts[2] in ("effort", "power", "reaction", "reaction_moment"):
                return (f"run {self.name!r} ({self.analysis}) has no {path!r}: efforts and reactions come with "
                        "an inverse or dynamic run (analysis='inverse')")
        return f"run {self.name!r} has no dataset {path!r}{suggest(path, paths)}"

    @property
    def time(self) -> np.ndarray:
        return self["time"]

    def point(self, name: str) -> PointData:
        self._need("points", name, "position")
        return PointData(self, name)

    def body(self, name: str) -> BodyData:
        self._need("bodies", name, "q")
        return BodyData(self, name)

    def driver(self, name: str) -> DriverData:
        self._need("drivers", name, "value")
        return DriverData(self, name)

    def joint(self, name: str) -> JointData:
        if not any(p.startswith(f"joints/{name}/") for p in self.datasets):
            raise ResultsFileError(self._missing(f"joints/{name}/angle"))
        return JointData(self, name)

    def _need(self, what: str, name: str, quantity: str) -> None:
        if not self._source.has(f"{what}/{name}/{quantity}"):
            raise ResultsFileError(self._missing(f"{what}/{name}/{quantity}"))

    @property
    def energy(self) -> EnergyData:
        return EnergyData(self)

    # ----------------------------------------------------------------------- metrics
    def ground_rule(self, ground_tolerance: str | float | None = None, ground_line: float | None = None,
                    stance_direction: str | None = None) -> GroundChoice:
        """The ground rule the metrics use: the given fields, else the mechanism file's gait block,
        else 2 % of the step height (analysis.ground)."""
        return _resolve_rule(self._rule_spec(), ground_tolerance, ground_line, stance_direction)

    def _rule_spec(self):
        if self._spec is None and self._mechanism_text is not None:
            self._spec = spec_of(self._mechanism_text)
        return self._spec

    def summary(self, ground_tolerance: str | float | None = None, ground_line: float | None = None,
                stance_direction: str | None = None, *, rule: GroundChoice | None = None) -> dict[str, Any]:
        """The run as `summary --json` prints it: name, mechanism, status, analysis, samples,
        parameters, metrics (and `note`, why there are none)."""
        from horseleg_cli.analysis.metrics import run_entry

        rule = rule or self.ground_rule(ground_tolerance, ground_line, stance_direction)
        src = self._metrics_source
        return run_entry(self.name, self.attrs, src.fetch, src.has, rule.setup)

    def metrics(self, ground_tolerance: str | float | None = None, ground_line: float | None = None,
                stance_direction: str | None = None) -> dict[str, Any]:
        """The run's gait and driver metrics over the last crank period, as `summary --json` prints
        them (docs/metrics.md); {} where summary prints null: the run stopped, it has no crank, or it
        is shorter than one period (`summary()["note"]` says which)."""
        return self.summary(ground_tolerance, ground_line, stance_direction)["metrics"] or {}

    # ----------------------------------------------------------------------- writing
    @property
    def record(self):
        """The run as an io.results.RunRecord, every dataset in memory."""
        from horseleg_cli.io.results import RunRecord

        src = self._source
        if isinstance(src, MemoryRun):
            return RunRecord(self.name, dict(self.attrs), src.datasets)
        return RunRecord(self.name, dict(self.attrs), {p: (src.fetch(p), src.unit(p)) for p in src.paths()})

    def save(self, path: str | PathLike, *, force: bool = False, compression: str = "gzip") -> Path:
        """Write the run to a results file, the layout `simulate -o` writes (an existing file needs
        `force`). Returns the path."""
        from horseleg_cli.api.mechanism import Mechanism

        text = self._mechanism_text
        if text is None:
            raise ResultsFileError(f"run {self.name!r}: no mechanism is stored with it, so it cannot be saved")
        return write_runs(path, text, [self.record], command=self._command or f"horseleg_cli: {self.name}",
                          force=force, compression=compression,
                          inputs=[m.path for m in [self._mechanism] if isinstance(m, Mechanism) and m.path])

    def __repr__(self) -> str:
        return f"<Result {self.name!r}: {self.analysis}, {self.status}, {self.samples} samples>"


def write_runs(path, text: str, records, *, command: str, force: bool = False, compression: str = "gzip",
               sweep: Mapping[str, Any] | None = None, inputs=()) -> Path:
    """A results file of these runs (io.results.RunRecord), and a sweep table if given."""
    from horseleg_cli import __version__
    from horseleg_cli.io.outputs import check_output
    from horseleg_cli.io.results import ResultsWriter

    out = check_output(path, force, inputs=inputs, what="results")
    with ResultsWriter(out, mechanism_text=text, command=command, software_version=__version__, force=force,
                       compression=compression, inputs=inputs) as writer:
        for record in records:
            writer.add_run(record)
        if sweep is not None:
            writer.set_sweep_table(sweep)
    return out


# ------------------------------------------------------------------------------- a results file
class ResultsFile:
    """A results file opened for reading (`open(path)`); a context manager. `runs` reads each run's
    datasets when asked for, through this file's handle: use them before `close()`."""

    def __init__(self, path: str | PathLike):
        from horseleg_cli.io.results import ResultsFile as _File

        self.path = Path(path)
        self._rf = _File(path)
        self._spec = None
        self._spec_read = False
        self._runs: list[Result] | None = None

    def close(self) -> None:
        self._rf.close()

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    @property
    def attrs(self) -> dict[str, Any]:
        """The root attributes: format, format_version, software_version, created, command."""
        return dict(self._rf.attrs)

    @property
    def mechanism_text(self) -> str:
        return self._rf.mechanism_text

    @property
    def mechanism(self):
        """The stored mechanism as a Mechanism (its text as the run's command read it)."""
        from horseleg_cli.api.mechanism import loads

        return loads(self.mechanism_text, file=f"{self.path}:/input/mechanism")

    @property
    def run_names(self) -> list[str]:
        return self._rf.run_names

    def _written_spec(self):
        if not self._spec_read:
            self._spec, self._spec_read = spec_of(self.mechanism_text), True
        return self._spec

    @property
    def runs(self) -> list[Result]:
        """The runs, in run order."""
        if self._runs is None:
            text = self.mechanism_text
            self._runs = [Result(n, self._rf.run_attrs(n), FileRun(self._rf, n), mechanism_text=text,
                                 spec=self._written_spec(), file=self.path) for n in self._rf.run_names]
        return list(self._runs)

    def run(self, key: str | int) -> Result:
        """A run by its name (0001_L3=avg), its label (L3=avg) or its position (1, -1)."""
        runs = self.runs
        names = [r.name for r in runs]
        if isinstance(key, int) and not isinstance(key, bool):
            if -len(runs) <= key < len(runs):
                return runs[key]
            raise ResultsFileError(f"{self.path}: no run number {key} (the file has {len(runs)} runs)")
        if key in names:
            return runs[names.index(key)]
        labelled = [r for r in runs if r.name.split("_", 1)[-1] == key]
        if len(labelled) == 1:
            return labelled[0]
        raise ResultsFileError(f"{self.path}: no run {key!r}{suggest(str(key), names)} "
                               f"(runs: {', '.join(names[:6])}{', ...' if len(names) > 6 else ''})")

    def __iter__(self) -> Iterator[Result]:
        return iter(self.runs)

    def __len__(self) -> int:
        return len(self._rf.run_names)

    def __getitem__(self, key: str | int) -> Result:
        return self.run(key)

    @property
    def sweep_table(self) -> dict[str, np.ndarray] | None:
        """The /sweep table's columns (run, status, parameters, metrics), or None."""
        return self._rf.sweep_table()

    def ground_rule(self, ground_tolerance: str | float | None = None, ground_line: float | None = None,
                    stance_direction: str | None = None, *, names: Mapping[str, str] | None = None) -> GroundChoice:
        """The one ground rule of the file's runs (analysis.ground)."""
        return _resolve_rule(self._written_spec(), ground_tolerance, ground_line, stance_direction, names=names)

    @property
    def io(self):
        """The underlying io.results.ResultsFile."""
        return self._rf

    def __repr__(self) -> str:
        return f"<ResultsFile {str(self.path)!r}: {len(self)} runs>"


def open(path: str | PathLike) -> ResultsFile:  # noqa: A001 (hl.open reads a results file)
    """Open a results file for reading: `with hl.open("j.h5") as f: f.runs[0].point("foot").position`.
    InputFileError when it cannot be read, ResultsFileError when it is no horseleg results file."""
    return ResultsFile(path)


def _opened(source) -> tuple[ResultsFile, bool]:
    """(the file, whether we opened it and must close it)."""
    if isinstance(source, ResultsFile):
        return source, False
    return ResultsFile(source), True


def ground_rule(source, ground_tolerance: str | float | None = None, ground_line: float | None = None,
                stance_direction: str | None = None, *, names: Mapping[str, str] | None = None) -> GroundChoice:
    """The ground rule of a mechanism (a Mechanism) or of a results file (a path
    or an open file): the given fields, else the file's gait block, else 2 % of each run's step
    height. `.rule` is the rule, `.describe()` says it and where it came from."""
    from horseleg_cli.api.mechanism import Mechanism

    if isinstance(source, Mechanism):
        return _resolve_rule(source.written_spec, ground_tolerance, ground_line, stance_direction, names=names)
    f, mine = _opened(source)
    try:
        return f.ground_rule(ground_tolerance, ground_line, stance_direction, names=names)
    finally:
        if mine:
            f.close()


def summary(source, ground_tolerance: str | float | None = None, ground_line: float | None = None,
            stance_direction: str | None = None, *, rule: GroundChoice | None = None) -> dict[str, Any]:
    """What `summary --json` prints for a results file (a path or an open file): `{"ground_rule",
    "runs": [{"name", "mechanism", "status", "analysis", "samples", "parameters", "metrics"}]}`, one
    rule for every run (the given fields, else the file's gait block, else 2 %)."""
    f, mine = _opened(source)
    try:
        choice = rule or f.ground_rule(ground_tolerance, ground_line, stance_direction)
        try:
            entries = [r.summary(rule=choice) for r in f.runs]
        except ResultsFileError as exc:
            if not exc.message.startswith(str(f.path)):
                exc.message = f"{f.path}: {exc.message}"
            raise
        return {"ground_rule": choice.rule.describe(), "runs": entries}
    finally:
        if mine:
            f.close()


def info(source) -> dict[str, Any]:
    """What `info --json` prints: the file's attributes and, per run, its attributes, its datasets
    (path, shape, dtype, unit) and the length of its last time step."""
    f, mine = _opened(source)
    rf = f.io
    try:
        runs = []
        for name in rf.run_names:
            listed = rf.list_datasets(name)
            runs.append({
                "name": name,
                "attrs": rf.run_attrs(name),
                "datasets": [{"path": p, "shape": list(s), "dtype": str(d), "unit": u} for p, s, d, u in listed],
                "last_step": _last_step(rf, name, listed),
            })
        return {"file": printable(str(f.path)), "attrs": rf.attrs, "runs": runs,
                "sweep": rf.sweep_table() is not None}
    finally:
        if mine:
            f.close()


def _last_step(rf, run: str, listed) -> float | None:
    """The last step of a run's time grid, from its `time` dataset (None with fewer than two
    numeric samples)."""
    shapes = {p: (s, d) for p, s, d, _ in listed}
    shape, dtype = shapes.get("time", ((), None))
    if len(shape) != 1 or shape[0] < 2 or dtype is None or dtype.kind not in "iuf":
        return None
    t = rf.dataset(run, "time")
    return float(t[-1] - t[-2])


def short_last_step(step: float | None, dt: Any) -> bool:
    """The last step is shorter than dt (t_end is not a whole number of steps)."""
    return step is not None and isinstance(dt, int | float) and step < dt * (1 - 1e-9)
