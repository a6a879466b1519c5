"""Read a mechanism file: text -> YAML data (with lines) -> overrides -> pydantic spec -> name checks.

Every problem is reported as (location, message) with the file, line, column and field path, and
raised together as one `SpecError`, so the user fixes them in one pass.
"""

from __future__ import annotations

import difflib
import math
import os
import stat
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from horseleg_cli.errors import InputFileError, SpecError
from horseleg_cli.spec import schema
from horseleg_cli.spec.schema import GROUND, MechanismSpec
from horseleg_cli.spec.source import MAX_DOCUMENT_CHARS, Path, SourceMap, YamlProblem, format_path, load_yaml

MAX_FILE_BYTES = MAX_DOCUMENT_CHARS  # UTF-8 takes at least one byte a character


@dataclass(frozen=True)
class Override:
    """A `--set PATH=VALUE` given on the command line, PATH dotted into the file's fields."""

    path: str
    value: Any

    @property
    def parts(self) -> tuple[str | int, ...]:
        """The dotted path split into field names and list indices (`lengths.0` is the first
        side); a part of digits only is an index."""
        return tuple(int(p) if p.isdigit() else p for p in self.path.split("."))

    @classmethod
    def parse(cls, text: str) -> Override:
        if "=" not in text:
            raise SpecError("--set", [("", f"'{text}' is not PATH=VALUE (e.g. bodies.crank.length=0.03)")])
        path, raw = text.split("=", 1)
        if not raw.strip():
            raise SpecError("--set", [("", f"'{text}' gives {path.strip() or 'the field'} no value (e.g. "
                                          "bodies.crank.length=0.03)")])
        return cls.checked(path, parse_scalar(raw))

    @classmethod
    def checked(cls, path: str, value: Any) -> Override:
        """An override whose path is well formed: dotted names, list indices from 0."""
        path = path.strip()
        for part in path.split("."):
            if not part:
                raise SpecError("--set", [("", f"'{path}' has an empty part (e.g. bodies.crank.length)")])
            if part.startswith("-") and part[1:].isdigit():
                raise SpecError(
                    "--set",
                    [("", f"'{path}': list indices count from 0 (negative indices such as {part} are not allowed)")],
                )
        return cls(path, value)

    def label(self) -> str:
        return f"{self.path}={self.value}"

    def source(self) -> str:
        """Where a value set this way comes from, for messages."""
        return f"--set {self.path}={self.value}"


def parse_scalar(raw: str) -> Any:
    """A command-line value as YAML reads it: numbers, true/false, names."""
    try:
        return yaml.safe_load(raw)
    except yaml.YAMLError:
        return raw


@dataclass(frozen=True)
class LoadedSpec:
    """A validated spec with its original text (stored verbatim in results) and source map."""

    spec: MechanismSpec
    text: str
    file: str
    source: SourceMap
    overrides: tuple[Override, ...] = ()

    def where(self, path: Path) -> str:
        return where(self.source, self.overrides, path)


def where(smap: SourceMap, overrides: Sequence[Override], path: Path) -> str:
    """'file:line:col: path', or '--set PATH=VALUE: path' when a --set put the value there (the
    file's line would point at a value the file does not hold)."""
    path = tuple(path)
    for ov in reversed(overrides):  # the last --set of a path wins, as when applying them
        parts = ov.parts
        if path[: len(parts)] == parts:
            return f"{ov.source()}: {format_path(path)}"
        if path and parts[: len(path)] == path and all(isinstance(p, int) for p in parts[len(path) :]):
            # an element of the list at `path` was set: the list is part the file's, part the --set's
            loc = smap.where(path).rsplit(": ", 1)[0]
            return f"{ov.source()} (into {loc}): {format_path(path)}"
    return smap.where(path)


def read_regular_file(file: str | FsPath, what: str, limit: int) -> bytes:
    """The bytes of a regular file, at most `limit` of them. Devices, pipes and sockets are refused
    (they may never end), and a file longer than the limit is refused after reading limit + 1 bytes,
    so neither can make us read without end."""
    try:
        fd = os.open(file, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise InputFileError(f"{file}: no such file") from None
    except IsADirectoryError:
        raise InputFileError(f"{file}: is a directory, not a {what}") from None
    except OSError as exc:
        raise InputFileError(f"{file}: cannot be read ({exc.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise InputFileError(f"{file}: is a directory, not a {what}")
        if not stat.S_ISREG(mode):
            raise InputFileError(f"{file}: is not a regular file (a device, pipe or socket), not a {what}")
        chunks, size = [], 0
        while size <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise InputFileError(f"{file}: cannot be read ({exc.strerror})") from None
    finally:
        os.close(fd)
    if size > limit:  # readable, but not a file of this kind: a problem of its content (exit 4)
        raise SpecError(str(file), [("", f"is larger than {limit:,} bytes, too large for a {what}")])
    return b"".join(chunks)


def read_text(file: str | FsPath) -> str:
    data = read_regular_file(file, "mechanism file", MAX_FILE_BYTES)
    if b"\x00" in data:
        raise InputFileError(f"{file}: is a binary file, not a YAML mechanism file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{file}: is not UTF-8 text (byte {exc.start})") from None


def load_spec(file: str | FsPath, overrides: Sequence[Override] = ()) -> LoadedSpec:
    return parse_spec(read_text(file), str(file), overrides)


def parse_spec(text: str, file: str = "<text>", overrides: Sequence[Override] = ()) -> LoadedSpec:
    try:
        data, smap = load_yaml(text, file)
    except YamlProblem as exc:
        loc = f"{file}:{exc.line}:{exc.column}" if exc.line else file
        raise SpecError(file, [(loc, exc.message)]) from None
    return validate_data(data, smap, text, file, overrides)


def validate_data(data: Any, smap: SourceMap, text: str, file: str = "<text>",
                  overrides: Sequence[Override] = ()) -> LoadedSpec:
    """The second half of `parse_spec`, on YAML data already read (`load_yaml`): overrides, schema,
    names. `data` is modified in place by the overrides; give a copy to keep it (`fit` parses a
    file once and validates a copy per candidate)."""
    for ov in overrides:
        apply_override(data, ov, file)
    problems = []
    try:
        spec = MechanismSpec.model_validate(data)
    except ValidationError as exc:
        problems += [_locate_pydantic(e, data, smap, overrides) for e in exc.errors()]
    expect = data.get("expect") if isinstance(data, dict) else None
    if expect is not None:  # the block's own schema (schema.MechanismSpec.expect), its errors with the others
        try:
            expect = _expectations().model_validate(expect)
        except ValidationError as exc:
            problems += [_locate_pydantic({**e, "loc": ("expect", *e["loc"])}, data, smap, overrides)
                         for e in exc.errors()]
    if problems:
        raise SpecError(file, problems)
    if expect is not None:
        spec = spec.model_copy(update={"expect": expect})
    problems = [(where(smap, overrides, path), msg) for path, msg in check_names(spec)]
    if problems:
        raise SpecError(file, problems)
    return LoadedSpec(spec, text, file, smap, tuple(overrides))


# ------------------------------------------------------------------------------------ overrides
def apply_override(data: dict, ov: Override, file: str) -> None:
    """Set one field in the raw data, before validation, so the schema checks the new value too."""
    parts = ov.parts
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        node = _child(node, part, parts[: depth + 1], ov, file)
    last = parts[-1]
    if isinstance(node, dict):
        if last not in node and not _is_known_field(node, parts):
            _no_such_field(node, last, parts, ov, file)
        node[last] = ov.value
    elif isinstance(node, list) and isinstance(last, int) and 0 <= last < len(node):
        node[last] = ov.value
    else:
        _no_such_field(node, last, parts, ov, file)


def _child(node: Any, part: str | int, upto: tuple, ov: Override, file: str) -> Any:
    if isinstance(node, dict) and part in node:
        return node[part]
    if isinstance(node, dict) and part in _allowed_fields(upto[:-1], node):
        node[part] = {}  # an optional block the file leaves out, e.g. gait or analysis.baumgarte
        return node[part]
    if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
        return node[part]
    _no_such_field(node, part, upto, ov, file)


def _is_known_field(node: dict, parts: tuple) -> bool:
    """An optional field the file left out may still be set (e.g. analysis.dt)."""
    return parts[-1] in _allowed_fields(parts[:-1], node)


_UNIONS = {
    "bodies": schema.Body,
    "joints": schema.Joint,
    "drivers": schema.Driver,
    "forces": schema.Force,
    "function": schema.Function,
}


def _allowed_fields(parent: tuple, node: dict) -> set[str]:
    """The schema's field names at `parent` (a path of the file), so `--set` can reach fields the
    file leaves out. Inside bodies/joints/drivers/forces and `function`, the member of the union is
    the one the node's `type` names."""
    from typing import get_args

    model: Any = schema.MechanismSpec  # a pydantic class, or ("union", key, named)
    for depth, part in enumerate(parent):
        if isinstance(model, tuple):
            _, key, named = model
            model = ("union", key, True) if not named else (("union", "function", True) if part == "function" else None)
        elif isinstance(model, type) and issubclass(model, BaseModel):
            if depth == 0 and part in ("bodies", "joints", "drivers", "forces"):
                model = ("union", part, False)
            elif part == "function":
                model = ("union", "function", True)
            elif model is schema.MechanismSpec and part == "expect":
                model = _expectations()
            else:
                field = model.model_fields.get(str(part))
                ann = field.annotation if field is not None else None
                found = [a for a in (ann, *get_args(ann)) if isinstance(a, type) and issubclass(a, BaseModel)]
                model = found[0] if found else None
        else:
            return set()
    if isinstance(model, tuple):
        _, key, named = model
        if not named:
            return set()
        members = get_args(get_args(_UNIONS[key])[0])
        tag = node.get("type") if isinstance(node, dict) else None
        chosen = [m for m in members if get_args(m.model_fields["type"].annotation)[0] == tag]
        return set(chosen[0].model_fields) if chosen else set()
    return set(model.model_fields) if isinstance(model, type) and issubclass(model, BaseModel) else set()


def _no_such_field(node: Any, part: Any, upto: tuple, ov: Override, file: str) -> None:
    options = sorted({str(k) for k in node} | _allowed_fields(upto[:-1], node)) if isinstance(node, dict) else []
    if isinstance(node, list):
        options = [str(i) for i in range(len(node))]
    hint = suggest(str(part), options)
    allowed = f"; allowed here: {', '.join(options[:20])}" if options else ""
    raise SpecError(file, [(f"--set {ov.path}", f"no field '{format_path(upto)}'{hint}{allowed}")])


# ------------------------------------------------------------------------- pydantic -> locations
def _expectations() -> type[BaseModel]:
    """The schema of an `expect:` block (loaded where a file has one, or an error needs its fields)."""
    from horseleg_cli.spec.targets import Expectations

    return Expectations


def _field_model(model: type[BaseModel], part: Any) -> tuple[int, type[BaseModel] | None]:
    """(container levels, model) that field `part` of `model` leads to (`_field_target`), the
    mechanism's `expect:` block to its own schema."""
    if model is MechanismSpec and part == "expect":
        return 0, _expectations()
    return _field_target(model.model_fields[part].annotation)


def _all_field_names() -> set[str]:
    """Every field name of the mechanism schema and of the targets' (an `expect:` block, targets
    files): the candidates of a suggestion."""
    from horseleg_cli.spec import targets

    names: set[str] = set()
    for obj in [*vars(schema).values(), *vars(targets).values()]:
        if isinstance(obj, type) and issubclass(obj, BaseModel):
            names.update(obj.model_fields)
    return names

_UNION_WORD = {"bodies": "body", "joints": "joint", "drivers": "driver", "forces": "force", "function": "function"}


def _tag_of(member: type[BaseModel]) -> str:
    from typing import get_args

    return get_args(member.model_fields["type"].annotation)[0]


def _union_members(key: str) -> dict[str, type[BaseModel]]:
    """tag -> model class of one tagged union of the schema (bodies, joints, ... or function)."""
    from typing import get_args

    return {_tag_of(m): m for m in get_args(get_args(_UNIONS[key])[0])}


_TAGGED = {tag: cls for key in _UNIONS for tag, cls in _union_members(key).items()}  # tags are unique
_TAGGED.update({schema.POINT_TAG + "line": schema.PointOnLine, schema.POINT_TAG + "frame": schema.PointInFrame})


def _field_target(annotation: Any) -> tuple[int, type[BaseModel] | None]:
    """(container levels, model) a field leads to: `dict[Name, Loop]` is (1, Loop) (one level of
    user names before the Loop's fields), `Units` is (0, Units), a tagged union (0, None) (its tag
    comes next in a pydantic location)."""
    from types import UnionType
    from typing import Annotated, Union, get_args, get_origin

    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return _field_target(args[0])
    if origin in (dict, list):
        depth, model = _field_target(args[-1])
        return depth + 1, model
    if origin in (Union, UnionType):
        found = [_field_target(a) for a in args if a is not type(None)]
        return found[0] if len(found) == 1 else (0, None)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return 0, annotation
    return 0, None


def _model_at(loc: Sequence[Any]) -> type[BaseModel] | None:
    """The schema class whose fields sit at pydantic location `loc` (which names union tags)."""
    model: type[BaseModel] | None = MechanismSpec
    skip = 0
    for part in loc:
        if skip:
            skip -= 1
        elif model is not None and isinstance(part, str) and part in model.model_fields:
            skip, model = _field_model(model, part)
        elif isinstance(part, str) and part in _TAGGED:
            model = _TAGGED[part]
        else:
            return None
    return model if not skip else None


def _what(model: type[BaseModel] | None, path: Sequence[Any]) -> str:
    """'a triangle body', 'units', 'the top level': the thing whose fields are listed."""
    if model is MechanismSpec:
        return "the top level"
    if model is not None and "type" in model.model_fields:
        key = "function" if path and path[-1] == "function" else str(path[0]) if path else ""
        return f"a {_tag_of(model)} {_UNION_WORD.get(key, 'block')}"
    return format_path(tuple(path)) or "this block"


def _described(model: type[BaseModel] | None, field: str) -> str:
    """' (field: its description or allowed values)', or ''."""
    from typing import Literal, get_args, get_origin

    info = model.model_fields.get(field) if model is not None else None
    if info is None:
        return ""
    if info.description:
        return f" ({field}: {info.description})"
    if get_origin(info.annotation) is Literal:
        return f" (one of: {', '.join(map(str, get_args(info.annotation)))})"
    return ""


def _union_key(path: Sequence[Any]) -> str | None:
    if path and path[-1] == "function":
        return "function"
    if len(path) == 2 and path[0] in _UNION_WORD:
        return str(path[0])
    return None


def _locate_pydantic(
    err: dict, data: Any, smap: SourceMap, overrides: Sequence[Override] = ()
) -> tuple[str, str]:
    """Map a pydantic error location onto the data path (dropping union tags) and its line, and
    say what is wrong in the file's words: which fields or types are allowed there."""
    path: list[str | int] = []
    node = data
    for part in err["loc"]:
        if isinstance(node, dict) and part in node:
            node = node[part]
            path.append(part)
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
            path.append(part)
        elif isinstance(node, dict) and node.get("type") == part:
            continue  # the discriminator's tag, not a key of the file
        elif isinstance(part, str) and part.startswith(("function-", "tagged-union", "target:", schema.POINT_TAG)):
            continue
        else:
            path.append(part)
            node = None
    kind = err["type"]
    field = path[-1] if path else ""
    if kind == "extra_forbidden":
        model = _model_at(err["loc"][:-1])
        allowed = list(model.model_fields) if model is not None else []
        hint = suggest(str(field), allowed or _all_field_names())
        guess = hint.split("'")[1] if hint else ""
        msg = f"unknown field '{field}'{hint}{_described(model, guess)}"
        if allowed:
            msg += f"; {_what(model, path[:-1])} takes: {', '.join(allowed)}"
    elif kind == "missing":
        model = _model_at(err["loc"][:-1])
        msg = f"missing required field '{field}'{_described(model, str(field))}"
    elif kind in ("union_tag_not_found", "union_tag_invalid"):
        key = _union_key(path)
        tags = list(_union_members(key)) if key else []
        word = _UNION_WORD.get(key or "", "value")
        allowed = f"; a {word} is one of: {', '.join(tags)}" if tags else ""
        if kind == "union_tag_not_found":
            msg = f"missing field 'type'{allowed}"
        else:
            tag = str((err.get("ctx") or {}).get("tag", ""))
            hint = suggest(tag, tags)
            msg = f"unknown {word} type '{tag}'{allowed}" + (f" ({hint[2:]})" if hint else "")
    elif kind == "finite_number":
        msg = "must be a finite number (not NaN or infinity)"
    else:
        msg = err["msg"]
        if "input" in err and not isinstance(err["input"], dict | list):
            got = repr(err["input"])
            msg += f" (got {got if len(got) <= 60 else got[:40] + f'... ({len(got):,} characters)'})"
    return where(smap, overrides, tuple(path)), msg


# --------------------------------------------------------------------------------- name checks
def suggest(name: str, candidates: Iterable[str]) -> str:
    match = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f": did you mean '{match[0]}'?" if match else ""


def check_names(spec: MechanismSpec) -> list[tuple[Path, str]]:
    """Cross-references the schema cannot see: every name used must be defined, once."""
    problems: list[tuple[Path, str]] = []
    points = set(spec.points)
    bodies = set(spec.bodies)

    def need_point(path: Path, name: str, what: str) -> None:
        if name not in points:
            problems.append((path, f"{what} names point '{name}', which is not in points{suggest(name, points)}"))

    def need_body(path: Path, name: str, what: str, allow_ground: bool = True) -> None:
        if name == GROUND and allow_ground:
            return
        if name not in bodies:
            cands = bodies | ({GROUND} if allow_ground else set())
            problems.append((path, f"{what} names body '{name}', which is not in bodies{suggest(name, cands)}"))

    for pname, value in spec.points.items():  # constructions name the points they are built on
        if isinstance(value, schema.PointOnLine):
            refs = [(("points", pname, "line", i), p) for i, p in enumerate(value.line)]
        elif isinstance(value, schema.PointInFrame) and not isinstance(value.frame, str):
            refs = [(("points", pname, "frame", i), p) for i, p in enumerate(value.frame)]
        else:
            refs = []
        for path, p in refs:
            need_point(path, p, f"point '{pname}'")
    from horseleg_cli.spec.points import construction_problems

    problems += construction_problems(spec)
    carried: dict[str, set[str]] = {GROUND: set(spec.ground)}
    if GROUND in bodies:
        problems.append(
            (("bodies", GROUND), "'ground' is reserved for the fixed frame; list fixed points under ground")
        )
    for i, name in enumerate(spec.ground):
        need_point(("ground", i), name, "ground")
    _no_repeats(problems, ("ground",), spec.ground, "ground lists point")
    for bname, body in spec.bodies.items():
        carried[bname] = set(body.points)
        for i, p in enumerate(body.points):
            need_point(("bodies", bname, "points", i), p, f"body '{bname}'")
        _no_repeats(problems, ("bodies", bname, "points"), body.points, f"body '{bname}' lists point")
        if isinstance(body, schema.RigidBody) and isinstance(body.com, str):
            need_point(("bodies", bname, "com"), body.com, f"body '{bname}' com")
    for jname, joint in spec.joints.items():
        at = joint.point or jname
        if at not in points:
            need_point(("joints", jname, "point") if joint.point else ("joints", jname), at, f"joint '{jname}'")
            continue
        for i, b in enumerate(joint.bodies):
            need_body(("joints", jname, "bodies", i), b, f"joint '{jname}'")
            if b in carried and at not in carried[b] and isinstance(joint, schema.RevoluteJoint):
                problems.append(
                    (
                        ("joints", jname, "bodies", i),
                        f"joint '{jname}' pins point '{at}' on body '{b}', which does not carry it"
                        f" (add '{at}' to the points of '{b}')",
                    )
                )
        _no_repeats(problems, ("joints", jname, "bodies"), list(joint.bodies), f"joint '{jname}' lists body")
        if isinstance(joint, schema.TranslationalJoint) and math.hypot(*joint.axis) == 0:
            problems.append((("joints", jname, "axis"), "the sliding axis must not be zero"))
    for dname, drv in spec.drivers.items():
        base = ("drivers", dname)
        if isinstance(drv, schema.RotationalDriver):
            need_point((*base, "axle"), drv.axle, f"driver '{dname}' axle")
            need_point((*base, "pin"), drv.pin, f"driver '{dname}' pin")
            if drv.body:
                need_body((*base, "body"), drv.body, f"driver '{dname}'", allow_ground=False)
            if drv.relative_to:
                need_body((*base, "relative_to"), drv.relative_to, f"driver '{dname}'")
        else:
            for i, p in enumerate(drv.points):
                need_point((*base, "points", i), p, f"driver '{dname}'")
            for i, b in enumerate(drv.bodies or ()):
                need_body((*base, "bodies", i), b, f"driver '{dname}'")
            if drv.function is None and drv.level is None:
                problems.append((base, f"driver '{dname}' needs a function or a level"))
            if drv.level is not None and drv.level not in (drv.levels or {}):
                declared = ", ".join(drv.levels or {}) or "none declared"
                problems.append(
                    (
                        (*base, "level"),
                        f"level '{drv.level}' is not in levels"
                        f"{suggest(drv.level, drv.levels or {})} (levels: {declared})",
                    )
                )
            if drv.function is not None and drv.level is not None:
                problems.append(((*base, "level"), "give either function or level, not both"))
    for fname, force in spec.forces.items():
        base = ("forces", fname)
        if isinstance(force, schema.SpringDamper):
            for i, p in enumerate(force.points):
                need_point((*base, "points", i), p, f"force '{fname}'")
            for i, b in enumerate(force.bodies or ()):
                need_body((*base, "bodies", i), b, f"force '{fname}'")
        elif isinstance(force, schema.RotationalSpringDamper):
            for i, b in enumerate(force.bodies):
                need_body((*base, "bodies", i), b, f"force '{fname}'")
        else:
            need_body((*base, "body"), force.body, f"force '{fname}'", allow_ground=False)
            if force.point:
                need_point((*base, "point"), force.point, f"force '{fname}'")
    for bname in spec.initial_velocities:
        need_body(("initial_velocities", bname), bname, "initial_velocities", allow_ground=False)
    for key in ("end_effector", "reference_point"):
        value = getattr(spec, key)
        if value is not None:
            need_point((key,), value, key)
    for lname, loop in spec.loops.items():
        for i, p in enumerate(loop.joints):
            need_point(("loops", lname, "joints", i), p, f"loop '{lname}'")
        for side in ("input", "output"):
            for i, p in enumerate(getattr(loop, side) or ()):
                need_point(("loops", lname, side, i), p, f"loop '{lname}' {side}")
    if spec.expect is not None:  # the file's own regression targets name its drivers, loops and points
        from horseleg_cli.spec.targets import check_target_names

        problems += [(("expect", *path), msg) for path, msg in check_target_names(spec.expect, spec)]
    return problems


def _no_repeats(problems: list, path: Path, names: list[str], what: str) -> None:
    seen: set[str] = set()
    for i, n in enumerate(names):
        if n in seen:
            problems.append(((*path, i), f"{what} '{n}' twice"))
        seen.add(n)
