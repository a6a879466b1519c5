"""A mechanism file in Python: `load`, `loads`, `Mechanism` and `validate`.

A `Mechanism` is a mechanism file's text, parsed and validated, with its `set` overrides applied
(the `--set PATH=VALUE` of the command line). It is immutable: `with_set` returns a new one. Its
compiled model, what the solvers read, is made the first time it is asked for.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import cached_property
from os import PathLike
from pathlib import Path
from typing import Any

from horseleg_cli.errors import NumericalError, UsageError, printable
from horseleg_cli.spec.load import LoadedSpec, Override, parse_spec, read_text

Overrides = Mapping[str, Any] | Iterable["str | Override"] | None


def as_overrides(values: Overrides) -> tuple[Override, ...]:
    """`set` as the loader takes it: a mapping of field paths to values ({"bodies.crank.length":
    15.0}), or "PATH=VALUE" texts (read as YAML reads a value, as `--set` does), or Overrides."""
    if values is None:
        return ()
    if isinstance(values, Mapping):
        return tuple(Override.checked(str(path), value) for path, value in values.items())
    if isinstance(values, str):
        raise UsageError(f"set: give a mapping of field paths to values, or a list of 'PATH=VALUE' (got {values!r})")
    return tuple(v if isinstance(v, Override) else Override.parse(str(v)) for v in values)


class Mechanism:
    """A parsed and validated mechanism file, with its overrides applied.

    `text` is the file as written (what a results file stores), `overrides` the `set` fields on top
    of it; `spec` the validated file (pydantic, in the file's units), `model` the compiled model (SI,
    made on demand; ModelError if the file compiles to no mechanism)."""

    def __init__(self, loaded: LoadedSpec, path: Path | None = None):
        self._loaded = loaded
        self.path = path  # the file it was read from, None for text

    # ------------------------------------------------------------------------- what it is
    @property
    def text(self) -> str:
        return self._loaded.text

    @property
    def file(self) -> str:
        """The name messages and results use: the path as given, or "<text>"."""
        return self._loaded.file

    @property
    def overrides(self) -> tuple[Override, ...]:
        return self._loaded.overrides

    @property
    def spec(self):
        """The validated file (spec.schema.MechanismSpec), overrides applied."""
        return self._loaded.spec

    @property
    def loaded(self) -> LoadedSpec:
        return self._loaded

    @property
    def name(self) -> str:
        """The file's `name`, else its file name's stem (the name results store)."""
        return self.spec.name or Path(self.file).stem

    @property
    def label(self) -> str:
        """The label of a single run of it (`simulate`'s run is named 0000_<label>)."""
        return self.path.stem if self.path is not None else self.name

    @cached_property
    def model(self):
        """The compiled model (model.compile.Model), made once."""
        from horseleg_cli.model.compile import compile_model

        return compile_model(self._loaded)

    @property
    def points(self) -> tuple[str, ...]:
        return tuple(self.spec.points)

    @property
    def bodies(self) -> tuple[str, ...]:
        return tuple(self.spec.bodies)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(self.spec.joints)

    @property
    def drivers(self) -> tuple[str, ...]:
        return tuple(self.spec.drivers)

    @property
    def levels(self) -> dict[str, dict[str, float]]:
        """The named levels of each driver that declares them, in the file's units as written
        (what `sweep` and `simulate(drivers=...)` take by name)."""
        return {name: dict(d.levels) for name, d in self.spec.drivers.items() if getattr(d, "levels", None)}

    @property
    def end_effector(self) -> str | None:
        return self.spec.end_effector

    @property
    def reference_point(self) -> str | None:
        return self.spec.reference_point

    @property
    def units(self) -> dict[str, str]:
        """The file's units, e.g. {"length": "mm", "angle": "deg", "mass": "kg"}."""
        return self.spec.units.model_dump()

    @cached_property
    def written_spec(self):
        """The spec of the text as written, without the overrides: what a results file stores, so
        the ground rule of the metrics comes from it (analysis.ground)."""
        if not self.overrides:
            return self.spec
        return parse_spec(self.text, self.file).spec

    def text_with_overrides(self) -> str:
        """The text with the overrides written into it, each number in place (comments and layout
        kept), for what works on a file as written (`fit` rewrites its numbers, `check` plans its
        targets' runs): UsageError for an override that sets no number the file writes."""
        if not self.overrides:
            return self.text
        from horseleg_cli.spec.rewrite import RewriteError, normalise, rewrite_numbers
        from horseleg_cli.spec.source import load_yaml

        data, _ = load_yaml(self.text, self.file)
        values = {}
        try:
            for o in self.overrides:
                if isinstance(o.value, bool) or not isinstance(o.value, int | float):
                    raise RewriteError(f"{o.value!r} is not a number")
                values[normalise(data, o.parts)] = float(o.value)
            return rewrite_numbers(self.text, values, self.file)
        except RewriteError as exc:
            raise UsageError(f"{self.file}: set {o.path}: {exc}; write it into the file instead") from None

    # ------------------------------------------------------------------------- new ones
    def with_set(self, values: Overrides) -> Mechanism:
        """A new Mechanism with more overrides on top of these (a later one of a path wins)."""
        return Mechanism(parse_spec(self.text, self.file, (*self.overrides, *as_overrides(values))), self.path)

    def __repr__(self) -> str:
        extra = f", set={{{', '.join(f'{o.path!r}: {o.value!r}' for o in self.overrides)}}}" if self.overrides else ""
        return f"Mechanism({self.name!r}, file={self.file!r}{extra})"


def load(path: str | PathLike, set: Overrides = None) -> Mechanism:  # noqa: A002 (the CLI's --set)
    """Read and validate a mechanism file, with `set` overrides ({"bodies.crank.length": 15.0}, in
    the file's units). Raises InputFileError (unreadable) or SpecError (invalid, with file:line)."""
    p = Path(path)
    return Mechanism(parse_spec(read_text(p), str(path), as_overrides(set)), p)


def loads(text: str, set: Overrides = None, *, file: str = "<text>") -> Mechanism:  # noqa: A002
    """A mechanism from YAML text; `file` names it in messages."""
    if not isinstance(text, str):
        raise UsageError(f"loads takes the YAML text (str), got {type(text).__name__}")
    return Mechanism(parse_spec(text, file, as_overrides(set)))


def mechanism_of(source: Mechanism | str | PathLike) -> Mechanism:
    """A Mechanism, or the path of a file to load."""
    if isinstance(source, Mechanism):
        return source
    if isinstance(source, str | PathLike):
        return load(source)
    raise UsageError(f"expected a Mechanism or the path of a mechanism file, got {type(source).__name__}")


def source_text(source: Mechanism | str | PathLike, *, written: bool = False
                ) -> tuple[str, str, Path | None, tuple[Override, ...]]:
    """(text, file name, path, overrides) of a Mechanism, or of a mechanism file read but not
    parsed (its parse is the caller's, once). `written`: a Mechanism's overrides written into its
    text (`Mechanism.text_with_overrides`), none left over."""
    if isinstance(source, Mechanism):
        if written:
            return source.text_with_overrides(), source.file, source.path, ()
        return source.text, source.file, source.path, source.overrides
    if isinstance(source, str | PathLike):
        return read_text(source), str(source), Path(source), ()
    raise UsageError(f"expected a Mechanism or the path of a mechanism file, got {type(source).__name__}")


# ------------------------------------------------------------------------------------ validate
SHIFT_WARNING = 1e-9  # of the mechanism's size (m), or rad: more than round-off moved the drawn pose


def reference_shift(model, q) -> dict[str, Any]:
    """How far the assembled pose q is from the pose the file draws: the largest move of a point (m)
    and of a body's angle (rad, zero at the drawn pose), with the point and the body that moved most."""
    import numpy as np

    from horseleg_cli.core.constraints import point_kinematics

    zero = np.zeros((1, model.n_coords))
    pos, _, _ = point_kinematics(model, q[None], zero, zero, model.point_body, model.point_local)
    moved = np.hypot(*(pos[0] - model.point_ref).T)
    angles = np.abs(q[2::3])
    k, b = int(np.argmax(moved)) if moved.size else 0, int(np.argmax(angles)) if angles.size else 0
    return {"m": float(moved[k]) if moved.size else 0.0, "point": model.point_names[k] if moved.size else None,
            "rad": float(angles[b]) if angles.size else 0.0, "body": model.body_names[b] if angles.size else None}


def validate(mechanism: Mechanism | str | PathLike, *, pose_only: bool = False) -> dict[str, Any]:
    """What `validate --json` prints: schema, names, assembly, mobility and the constraints' rank at
    the reference pose, then (unless `pose_only`) a whole crank cycle at every combination of the
    drivers' named levels. A mechanism that stops in its cycle is reported (`valid` False, the
    stops under `cycle`), not raised; `validation_error(report)` makes the error of such a report.
    Raises SpecError, ModelError (no assembly) or LockupError (a singular reference pose)."""
    from horseleg_cli.core.diagnostics import rank_report
    from horseleg_cli.simulation import budget
    from horseleg_cli.simulation.cycle_check import check_full_cycle
    from horseleg_cli.simulation.run import assemble

    mech = mechanism_of(mechanism)
    budget.check_bodies(len(mech.spec.bodies), mech.file)
    model = mech.model
    q, f_ref = assemble(model, mech.file, validating=True)  # a toggle says so, naming its joints
    report = rank_report(model, q, f_ref)
    cycles = None if pose_only else check_full_cycle(model, mech.text, mech.file, mech.overrides)
    stopped = [c for c in cycles or [] if c.status != "ok"]
    warnings = []
    if report.redundant:
        warnings.append(f"redundant constraints (rank {report.rank} < {report.rows} rows): "
                        f"{', '.join(report.redundant)}")
    if report.dof_after_drivers > 0 and model.drivers:
        warnings.append(f"{report.dof_after_drivers} degree(s) of freedom remain after the drivers; "
                        f"free bodies: {', '.join(report.free_bodies)} (fine for --analysis dynamic only)")
    shift = reference_shift(model, q)
    moved = shift["m"] > SHIFT_WARNING * model.length_scale or shift["rad"] > SHIFT_WARNING
    if moved and model.mobility_after_drivers > 0:  # a free mechanism starts where it assembles
        warnings.append(
            f"the points as written do not quite close the loops: assembling moved them by up to "
            f"{shift['m']:.2g} m (point {shift['point']}) and turned a body by up to {shift['rad']:.2g} rad "
            f"({shift['body']}); a dynamic run starts from the assembled pose, not the drawn one. Write the "
            "coordinates to more digits, or declare the points on their bodies, to start where they are drawn")
    return {
        "file": printable(mech.file),
        "valid": not stopped,
        "name": model.name,
        "bodies": model.n_bodies,
        "joints": len(model.joint_names),
        "pairwise_pins": model.pins.count,
        "translational_joints": model.sliders.count,
        "drivers": [d.name for d in model.drivers],
        "mobility": model.mobility,
        "mobility_after_drivers": model.mobility_after_drivers,
        "rank": report.rank,
        "constraint_rows": report.rows,
        "coordinates": report.coords,
        "redundant_constraints": report.redundant,
        "free_bodies": report.free_bodies,
        "end_effector": model.end_effector,
        "loops": list(model.loops),
        "cycle": None if cycles is None else [
            {"levels": dict(c.levels), "status": c.status, "message": c.message, "details": c.details,
             "t_end": c.t_end, "samples": c.samples} for c in cycles],
        "reference_shift": shift,
        "warnings": warnings,
    }


def validation_error(report: dict[str, Any]) -> NumericalError | None:
    """The error of a `validate` report whose cycle stops (exit code 6), naming the first stop and
    listing the others; None for a valid one."""
    from horseleg_cli.simulation.cycle_check import levels_label

    stopped = [c for c in report.get("cycle") or [] if c["status"] != "ok"]
    if not stopped:
        return None
    c = stopped[0]
    return NumericalError(
        f"{report['file']}: the mechanism does not complete its cycle at {levels_label(c['levels'])}: {c['message']}",
        status=c["status"],
        details=[*c["details"], *(f"also stops at {levels_label(o['levels'])}: {o['message']}" for o in stopped[1:])],
    )


def schema() -> dict[str, Any]:
    """The JSON Schema of mechanism files (`horseleg schema`), for editors and validators."""
    from horseleg_cli.spec.jsonschema import mechanism_json_schema

    return mechanism_json_schema()
