"""Every kind of broken mechanism file, through the CLI (typer's CliRunner): its message, its
location (file:line:col and field path), its exit code, no traceback, and no output file.

The base file is written out here, so every line number asserted below is one this file built (the
`line_of` helper finds it in the text, so an edit of BASE cannot silently shift the expectations).
Messages are checked on their key words, not verbatim.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode

ROOT = Path(__file__).resolve().parents[1]
JANSEN = (ROOT / "mechanisms" / "theo_jansen.yaml").read_text(encoding="utf-8")
runner = CliRunner()

# A crank-rocker four-bar (the shipped one, in block style so each field has its own line).
BASE = """\
schema_version: 1
name: fourbar
units: {length: m, angle: deg, mass: kg}
points:
  O: [0.0, 0.0]
  Q: [0.40, 0.0]
  A: [0.10, 0.0]
  B: [0.30417, 0.28428]
ground: [O, Q]
bodies:
  crank:
    type: bar
    points: [O, A]
    length: 0.10
    density: 1.0
  coupler:
    type: bar
    points: [A, B]
    length: 0.35
    density: 1.0
  rocker:
    type: bar
    points: [Q, B]
    length: 0.30
    density: 1.0
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, coupler]}
  B: {type: revolute, bodies: [coupler, rocker]}
  Q: {type: revolute, bodies: [ground, rocker]}
drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}
end_effector: B
analysis:
  t_end: 0.05
  dt: 0.01
"""

# A distance driver with levels, appended to the drivers of BASE for the level checks.
LEVELS_DRIVER = """\
  lift:
    type: distance
    points: [Q, B]
    levels: {lo: 0.29, hi: 0.31}
"""

# BASE without the rocker: the coupler's far end B is held at a distance from Q by a driver with
# named levels, the default `mid`.
LEVELS_BASE = (
    BASE.replace("  rocker:\n    type: bar\n    points: [Q, B]\n    length: 0.30\n    density: 1.0\n", "")
    .replace("  B: {type: revolute, bodies: [coupler, rocker]}\n", "")
    .replace("  Q: {type: revolute, bodies: [ground, rocker]}\n", "")
    .replace(
        "drivers:\n",
        "drivers:\n"
        + LEVELS_DRIVER.replace("lo: 0.29, hi: 0.31", "lo: 0.29, mid: 0.30, hi: 0.31")
        + "    level: mid\n",
    )
)


# ----------------------------------------------------------------------------------- helpers
def edit(text: str, old: str, new: str) -> str:
    assert text.count(old) == 1, f"{old!r} must occur exactly once"
    return text.replace(old, new)


def line_of(text: str, needle: str, start: int = 1) -> int:
    """1-based number of the first line at or after `start` containing `needle`."""
    for i, line in enumerate(text.splitlines(), 1):
        if i >= start and needle in line:
            return i
    raise AssertionError(f"{needle!r} not in the text")


def col_of(text: str, line: int, needle: str) -> int:
    """1-based column of `needle` on line `line`."""
    return text.splitlines()[line - 1].index(needle) + 1


def flat(s: str) -> str:
    """Undo rich's line wrapping: one space for any run of whitespace."""
    return " ".join(s.split())


def assert_clean(res) -> None:
    """No traceback, no internal-error path, no stray exception."""
    both = res.stdout + res.stderr
    assert "Traceback" not in both, both
    assert "internal error" not in both, both
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)


def expect_error(
    tmp_path: Path,
    monkeypatch,
    content: str | bytes | None,
    code: int,
    words=(),
    at: str | None = None,
    command: str = "simulate",
    extra=(),
) -> str:
    """Write `content` to m.yaml (None: no file), run the command on it, check the exit code, the
    key words (case-insensitive), the location `m.yaml:<at>`, that nothing went to stdout, and that
    no output file appeared. Returns the flattened stderr."""
    monkeypatch.chdir(tmp_path)
    if isinstance(content, bytes):
        (tmp_path / "m.yaml").write_bytes(content)
    elif isinstance(content, str):
        (tmp_path / "m.yaml").write_text(content, encoding="utf-8", newline="")
    before = sorted(os.listdir(tmp_path))
    args = [command, "m.yaml", *(["-o", "out.h5"] if command == "simulate" else []), *extra]
    res = runner.invoke(app, args)
    text = flat(res.stderr)
    assert res.exit_code == code, f"exit {res.exit_code}, wanted {code}: {text}"
    assert_clean(res)
    assert res.stdout == "", res.stdout
    assert text.startswith("error:"), text
    for w in words:
        assert w.lower() in text.lower(), f"{w!r} not in: {text}"
    if at is not None:
        assert f"m.yaml:{at}" in text, f"location m.yaml:{at} not in: {text}"
    assert sorted(os.listdir(tmp_path)) == before, "an output (or temporary) file was left behind"
    return text


SPEC, FILE, MODEL = int(ExitCode.SPEC), int(ExitCode.INPUT_FILE), int(ExitCode.MODEL)


def test_base_is_valid(tmp_path, monkeypatch):
    """The base file itself is fine, so each error below is the one edit's doing."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.yaml").write_text(BASE)
    res = runner.invoke(app, ["validate", "m.yaml"])
    assert res.exit_code == 0, res.stderr
    res = runner.invoke(app, ["simulate", "m.yaml", "-o", "out.h5"])
    assert res.exit_code == 0, res.stderr
    assert (tmp_path / "out.h5").exists()


# ------------------------------------------------------------------ one edit, one error: the table
def line_at(needle: str, col: str | int | None = None, field: str | None = None, after: str | None = None):
    """The location `LINE:[COL][: FIELD]` the error must name, found in the built text: LINE holds
    `needle` (the first such line past the one holding `after`, if given); `col` is a column number
    or the text that starts at it."""

    def where(text: str) -> str:
        line = line_of(text, needle, line_of(text, after) + 1 if after is not None else 1)
        loc = f"{line}:"
        if col is not None:
            loc += str(col if isinstance(col, int) else col_of(text, line, col))
        if field is not None:
            loc += f": {field}"
        return loc

    return where


def line_word(prefix: str, needle: str):
    """A key word that names a line of the built text: `prefix` and the number of the line holding `needle`."""
    return lambda text: f"{prefix}{line_of(text, needle)}"


def case(name, content, code, words=(), at=None, command="simulate", extra=()):
    """A table row: the file's `content` (text, bytes, None for no file, or a function making one of
    them), the exit code, the key words and location (each text, or a function of the built text)."""
    return pytest.param(content, code, words, at, command, extra, id=name)


def _non_finite(field: str, value: str):
    old = "    density: 1.0\n  rocker:" if field == "density" else "    length: 0.35\n"
    new = old.replace("1.0" if field == "density" else "0.35", value)
    return case(f"nan_and_infinite_values-{field}-{value}", edit(BASE, old, new), SPEC, ["finite number"],
                at=line_at(f"{field}: {value}", value, f"bodies.coupler.{field}"))


def _defined_twice(what: str, old: str, new: str, first: str, key: str):
    section = "bodies" if what == "body" else "points"
    return case(f"name_defined_twice_is_a_duplicate_key_naming_both_lines-{what}", edit(BASE, old, new), SPEC,
                [f"duplicate key '{key}'", f"in {section}", line_word("line ", first)],
                at=line_at(f"  {key}:", 3, after=first))


def _duplicate_key(name: str, old: str, new: str, first: str, second: str, where: str):
    return case(f"duplicate_key_anywhere-{name}", edit(BASE, old, new), SPEC,
                ["duplicate key", where, line_word("first given at line ", first)], at=line_at(second))


MID_MAPPING_CUT = "joints:\n  O: {type: revolute, bod"
TRUNCATED_MID_MAPPING = BASE[: BASE.index(MID_MAPPING_CUT) + len(MID_MAPPING_CUT)]
PNG_HEADER = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x00\x10\x00\x00\x00\x10\x08\x06\x00\x00\x00"

CASES = [
    # schema problems
    case("unknown_field_with_suggestion", edit(BASE, "    density: 1.0\n  coupler:", "    densty: 1.0\n  coupler:"),
         SPEC, ["unknown field 'densty'", "did you mean 'density'"],
         at=line_at("densty", "1.0", "bodies.crank.densty")),
    case("unknown_top_level_field", BASE + "end_efector: B\n",
         SPEC, ["unknown field 'end_efector'", "did you mean 'end_effector'"], at=line_at("end_efector")),
    case("unknown_body_with_suggestion", edit(BASE, "bodies: [crank, coupler]", "bodies: [crank, couplr]"),
         SPEC, ["joint 'A'", "body 'couplr'", "not in bodies", "did you mean 'coupler'"],
         at=line_at("couplr", "couplr", "joints.A.bodies[1]")),
    case("unknown_point_with_suggestion", edit(BASE, "    points: [Q, B]", "    points: [Q, BB]"),
         SPEC, ["body 'rocker'", "point 'BB'", "not in points", "did you mean 'B'"],
         at=line_at("[Q, BB]", "BB", "bodies.rocker.points[1]")),
    case("unknown_point_in_driver", edit(BASE, "    pin: A", "    pin: AA"),
         SPEC, ["driver 'crank' pin", "point 'AA'", "did you mean 'A'"],
         at=line_at("pin: AA", "AA", "drivers.crank.pin")),
    _defined_twice("body", "  rocker:\n", "  crank:\n    type: bar\n    points: [O, A]\n    density: 1.0\n  rocker:\n",
                   "  crank:", "crank"),
    _defined_twice("point", "  B: [0.30417, 0.28428]\n", "  B: [0.30417, 0.28428]\n  A: [0.2, 0.0]\n",
                   "  A: [0.10", "A"),
    _duplicate_key("units", "units: {length: m, angle: deg, mass: kg}", "units: {length: m, angle: deg, length: mm}",
                   "units:", "units:", "in units"),
    _duplicate_key("body", "    length: 0.35\n", "    length: 0.35\n    length: 0.36\n",
                   "length: 0.35", "length: 0.36", "in bodies.coupler"),
    _duplicate_key("analysis", "analysis:\n", "analysis:\n  dt: 0.02\n", "dt: 0.02", "dt: 0.01", "in analysis"),
    _duplicate_key("top_level", "end_effector: B\n", "end_effector: B\nend_effector: A\n",
                   "end_effector: B", "end_effector: A", "the top level"),
    case("missing_required_field", edit(BASE, "    axle: O\n", ""),
         SPEC, ["missing required field 'axle'", "drivers.crank"], at=line_at("type: rotational")),
    case("negative_mass", edit(BASE, "    density: 1.0\n  rocker:", "    density: -1.0\n  rocker:"),
         SPEC, ["greater than 0", "-1.0"], at=line_at("density: -1.0", "-1.0", "bodies.coupler.density")),
    *(_non_finite(field, value) for field, value in [
        ("density", ".nan"), ("density", ".NaN"), ("length", ".nan"),
        ("density", ".inf"), ("length", "-.inf"), ("density", "1e400"),
    ]),
    case("nan_point_coordinate", edit(BASE, "  A: [0.10, 0.0]", "  A: [.nan, 0.0]"),
         SPEC, ["finite number", "points.A"], at=line_at(".nan")),
    case("wrong_type_string_for_number", edit(BASE, "    length: 0.30\n", "    length: long\n"),
         SPEC, ["valid number", "'long'"], at=line_at("length: long", "long", "bodies.rocker.length")),
    case("wrong_type_number_for_list", edit(BASE, "ground: [O, Q]", "ground: 7"),
         SPEC, ["ground", "list"], at=line_at("ground: 7")),
    case("unknown_body_type", edit(BASE, "    type: bar\n    points: [Q, B]", "    type: rod\n    points: [Q, B]"),
         SPEC, ["rod", "bar", "triangle", "rigid"], at=line_at("type: rod")),
    case("schema_version_2", edit(BASE, "schema_version: 1", "schema_version: 2"),
         SPEC, ["schema_version", "1", "got 2"], at="1:17"),
    case("schema_version_missing", edit(BASE, "schema_version: 1\n", ""),
         SPEC, ["missing required field 'schema_version'"]),
    case("triangle_inequality", edit(JANSEN, "lengths: [41.5, 55.8, 40.1]", "lengths: [41.5, 155.8, 40.1]"),
         SPEC, ["triangle 'upper'", "triangle inequality"], at=line_at("155.8", "[41.5", "bodies.upper.lengths")),
    case("revolute_joint_on_a_body_that_does_not_carry_the_point",
         edit(BASE, "bodies: [crank, coupler]", "bodies: [crank, rocker]"),
         SPEC, ["joint 'A'", "point 'A'", "body 'rocker'", "does not carry it"],
         at=line_at("bodies: [crank, rocker]", "rocker", "joints.A.bodies[1]")),
    case("driver_with_both_function_and_level",
         edit(BASE, "drivers:\n",
              "drivers:\n" + LEVELS_DRIVER + "    level: lo\n    function: {type: constant, value: 0.3}\n"),
         SPEC, ["either function or level", "not both"], at=line_at("level: lo", 12, "drivers.lift.level"),
         command="validate"),
    case("level_not_in_levels", edit(BASE, "drivers:\n", "drivers:\n" + LEVELS_DRIVER + "    level: high\n"),
         SPEC, ["level 'high'", "not in levels", "did you mean 'hi'"],
         at=line_at("level: high", 12, "drivers.lift.level"), command="validate"),
    case("distance_driver_without_function_or_level", edit(BASE, "drivers:\n", "drivers:\n" + LEVELS_DRIVER),
         SPEC, ["driver 'lift'", "needs a function or a level"], at=line_at("type: distance"), command="validate"),
    # model problems
    case("validate_reports_the_same_assembly_failure", edit(BASE, "    length: 0.35\n", "    length: 0.9\n"),
         MODEL, ["does not assemble", "look at"], command="validate"),
    # YAML problems
    *(case(f"empty_or_comments_only-{name}", content, SPEC, ["m.yaml", "empty or only comments", "expected a mapping"])
      for name, content in [("empty", ""), ("blank_lines", "\n\n"), ("comments", "# only a comment\n# and another\n"),
                            ("spaces", "   \n  \n")]),
    *(case(f"empty_document-{name}", content, SPEC, ["m.yaml", "mapping"])
      for name, content in [("dashes", "---\n"), ("tilde", "~\n"), ("dashes_comment_dots", "--- # nothing\n...\n")]),
    case("bad_indentation", edit(BASE, "    length: 0.30\n", "      length: 0.30\n"),
         SPEC, ["YAML syntax error"], at=line_at("length: 0.30")),
    case("tab_indentation", edit(BASE, "  Q: [0.40, 0.0]\n", "\tQ: [0.40, 0.0]\n"),
         SPEC, ["YAML syntax error"], at=line_at("Q: [0.40")),
    *(case(f"file_that_is_not_a_mapping-{name}", content, SPEC, [kind, "not a mapping"], at="1:1")
      for name, content, kind in [("block_list", "- a\n- b\n", "a list"), ("flow_list", "[1, 2, 3]\n", "a list"),
                                  ("number", "42\n", "a single value"), ("words", "just words\n", "a single value")]),
    case("truncated_mid_mapping_reports_end_of_stream", TRUNCATED_MID_MAPPING,
         SPEC, ["YAML syntax error", "stream end"], at=lambda text: f"{len(text.splitlines())}:"),
    case("control_character", edit(BASE, "name: fourbar", "name: four\x07bar"),
         SPEC, ["not a readable YAML text", "#x0007"]),
    case("merge_keys_rejected",
         edit(BASE, "units: {length: m, angle: deg, mass: kg}", "u: &u {length: m}\nunits: {<<: *u}"),
         SPEC, ["merge keys"], at=line_at("units:")),
    case("undefined_alias", edit(BASE, "    length: 0.30\n", "    length: *nope\n"),
         SPEC, ["undefined alias"], at=line_at("*nope")),
    case("non_plain_mapping_key", edit(BASE, "  Q: [0.40, 0.0]\n", "  ? [1, 2]\n  : [0.40, 0.0]\n"),
         SPEC, ["plain names"], at=line_at("? [1, 2]")),
    case("unknown_yaml_tag", edit(BASE, "name: fourbar", "name: !foo x"), SPEC, ["tag"], at="2:"),
    case("bad_explicit_tag_value", edit(BASE, "    length: 0.30\n", "    length: !!int x\n"),
         SPEC, [], at=line_at("!!int")),
    case("recursive_alias", BASE + "description: &a [*a]\n", SPEC, []),
    case("deeply_nested_value", BASE + "description: " + "[" * 2000 + "]" * 2000 + "\n", SPEC, []),
    # file problems
    case("binary_garbage", lambda: bytes(range(256)) * 3 + os.urandom(200), FILE, ["m.yaml", "binary"]),
    case("png_header", lambda: PNG_HEADER + os.urandom(64), FILE, ["m.yaml", "binary"]),
    case("random_bytes_without_nul", lambda: bytes(b for b in os.urandom(600) if b) + b"\xff\xfe",
         FILE, ["m.yaml", "not UTF-8"]),
    case("missing_file", None, FILE, ["m.yaml", "no such file"]),
    case("missing_file_validate", None, FILE, ["m.yaml", "no such file"], command="validate"),
    # --set / --driver
    case("set_without_equals", BASE, SPEC, ["'bodies.crank.length'", "PATH=VALUE"],
         extra=["--set", "bodies.crank.length"]),
    *(case(f"bad_set_value_is_a_schema_error-{value}", BASE, SPEC, [*words, "bodies.crank.length"],
           extra=["--set", f"bodies.crank.length={value}"])
      for value, words in [("-0.2", ["greater than 0"]), ("abc", ["valid number", "'abc'"]),
                           (".nan", ["finite number"])]),
    case("set_value_that_breaks_assembly", BASE, MODEL, ["does not assemble"],
         extra=["--set", "bodies.coupler.length=0.9"]),
    case("set_value_validate", BASE, SPEC, ["schema_version", "got 2"], command="validate",
         extra=["--set", "schema_version=2"]),
    *(case(f"bad_driver_values-{setting}", BASE, SPEC, words, extra=["--driver", setting]) for setting, words in [
        ("crank", ["'crank'", "NAME=VALUE"]),
        ("crnk=1", ["no driver named 'crnk'", "did you mean 'crank'", "drivers: crank"]),
        ("crank=fast", ["driver 'crank'", "'fast'", "neither a number nor a level", "none declared"]),
        ("=3", ["no driver named ''"]),
    ]),
    case("driver_value_nan", BASE, SPEC, ["crank"], extra=["--driver", "crank=nan"]),
    case("driver_value_inf", BASE, SPEC, ["crank"], extra=["--driver", "crank=inf"]),
    # messages that guide
    case("unknown_function_type_lists_the_types", edit(BASE, "function: {type: linear,", "function: {type: lineer,"),
         SPEC, ["unknown function type 'lineer'", "constant, linear, harmonic, table", "did you mean 'linear'"]),
    # values no design can have
    case("values_no_design_can_have-NUL in the name", edit(BASE, "name: fourbar", 'name: "a\\0b"'),
         SPEC, ["name", "control characters"], at="2:7"),
    case("values_no_design_can_have-escape codes in the name", edit(BASE, "name: fourbar", 'name: "x\\e]0;owned\\a"'),
         SPEC, ["name", "control characters"], at="2:7"),
    case("values_no_design_can_have-schema_version true", edit(BASE, "schema_version: 1", "schema_version: true"),
         SPEC, ["schema_version", "integer 1"], at="1:17"),
    case("values_no_design_can_have-a coordinate of 1e308", edit(BASE, "  Q: [0.40, 0.0]", "  Q: [1e308, 0.0]"),
         SPEC, ["points.Q", "1000000000000"], at="6:"),
    case("overrides_without_a_usable_value-empty --set value", BASE, SPEC, ["--set", "no value"],
         extra=["--set", "bodies.crank.length="]),
    case("overrides_without_a_usable_value---set 1e308", BASE, SPEC, ["bodies.crank.length", "1000000000000"],
         extra=["--set", "bodies.crank.length=1e308"]),
]


@pytest.mark.parametrize("content, code, words, at, command, extra", CASES)
def test_a_broken_file_gives_its_error(tmp_path, monkeypatch, content, code, words, at, command, extra):
    """The edit's error: its exit code, key words and location (both found in the built text), no
    traceback, nothing on stdout, no output file (expect_error)."""
    if callable(content):
        content = content()
    text = content if isinstance(content, str) else ""
    expect_error(tmp_path, monkeypatch, content, code, [w(text) if callable(w) else w for w in words],
                 at=at(text) if callable(at) else at, command=command, extra=extra)


# ---------------------------------------------------------- cases that check more than the table does
def test_missing_point_reported_at_every_use(tmp_path, monkeypatch):
    text = edit(BASE, "  B: [0.30417, 0.28428]\n", "")
    msg = expect_error(tmp_path, monkeypatch, text, SPEC, ["point 'B'", "not in points"])
    for needle, path in [
        ("[A, B]", "bodies.coupler.points[1]"),
        ("[Q, B]", "bodies.rocker.points[1]"),
        ("end_effector", "end_effector"),
    ]:
        assert f"m.yaml:{line_of(text, needle)}:" in msg and path in msg, (needle, msg)


def test_negative_rigid_mass(tmp_path, monkeypatch):
    text = edit(
        BASE,
        "  rocker:\n    type: bar\n    points: [Q, B]\n    length: 0.30\n    density: 1.0\n",
        "  rocker:\n    type: rigid\n    points: [Q, B]\n    mass: -0.3\n    com: [0.35, 0.14]\n"
        "    inertia: 0.002\n",
    )
    line = line_of(text, "mass: -0.3")
    expect_error(tmp_path, monkeypatch, text, SPEC, ["greater than 0"], at=f"{line}:")
    assert "bodies.rocker.mass" in flat(runner.invoke(app, ["validate", "m.yaml"]).stderr)


def test_geometry_that_does_not_assemble_names_joints(tmp_path, monkeypatch):
    text = edit(BASE, "    length: 0.35\n", "    length: 0.9\n")  # coupler far too long
    msg = expect_error(tmp_path, monkeypatch, text, MODEL, ["m.yaml", "does not assemble"])
    joints = re.search(r"look at: (.*)", msg)
    assert joints and {"A", "B"} & set(re.split(r"[,\s]+", joints.group(1))), msg


def test_yaml_syntax_error_has_line(tmp_path, monkeypatch):
    text = edit(BASE, "  A: [0.10, 0.0]\n", "  A: [0.10, 0.0\n")
    line = line_of(text, "  A: [0.10")
    msg = expect_error(tmp_path, monkeypatch, text, SPEC, ["YAML syntax error"])
    m = re.search(r"m\.yaml:(\d+):(\d+)", msg)
    assert m and line <= int(m.group(1)) <= line + 1, msg


@pytest.mark.parametrize(
    "cut",
    [
        "  coupler:\n    type: bar\n    points: [A,",
        "joints:\n  O: {type: revolute, bod",
        "  B: [0.30417, 0.2",
    ],
)
def test_truncated_file(tmp_path, monkeypatch, cut):
    text = BASE[: BASE.index(cut) + len(cut)]
    msg = expect_error(tmp_path, monkeypatch, text, SPEC, [])
    assert "m.yaml" in msg


def test_non_utf8_text(tmp_path, monkeypatch):
    data = BASE.replace("name: fourbar", "name: caf\u00e9").encode("latin-1")
    msg = expect_error(tmp_path, monkeypatch, data, FILE, ["m.yaml", "not UTF-8"])
    assert f"byte {data.index(bytes([0xE9]))}" in msg


def test_utf8_bom_is_accepted(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.yaml").write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    res = runner.invoke(app, ["validate", "m.yaml"])
    assert res.exit_code == 0, res.stderr


def test_directory_given_as_file(tmp_path, monkeypatch):
    (tmp_path / "m.yaml").mkdir()
    expect_error(tmp_path, monkeypatch, None, FILE, ["m.yaml", "directory"])


def test_bad_set_path_names_the_allowed_fields(tmp_path, monkeypatch):
    msg = expect_error(
        tmp_path,
        monkeypatch,
        BASE,
        SPEC,
        ["--set bodies.crank.lenght", "no field", "did you mean 'length'", "allowed here"],
        extra=["--set", "bodies.crank.lenght=0.2"],
    )
    allowed = msg.split("allowed here:", 1)[1]
    for f in ("density", "length", "points", "type"):
        assert f in allowed, msg


def test_bad_set_path_unknown_body(tmp_path, monkeypatch):
    msg = expect_error(
        tmp_path,
        monkeypatch,
        BASE,
        SPEC,
        ["no field 'bodies.crnk'", "did you mean 'crank'"],
        extra=["--set", "bodies.crnk.length=0.2"],
    )
    assert all(b in msg.split("allowed here:", 1)[1] for b in ("coupler", "crank", "rocker")), msg


def test_set_inside_a_block_the_file_omits(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.yaml").write_text(BASE)
    res = runner.invoke(app, ["validate", "m.yaml", "--set", "gait.ground_line=0"])
    assert res.exit_code == 0, flat(res.stderr)


def test_bad_driver_level_lists_the_levels(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ok.yaml").write_text(LEVELS_BASE)
    assert runner.invoke(app, ["validate", "ok.yaml"]).exit_code == 0
    expect_error(
        tmp_path,
        monkeypatch,
        LEVELS_BASE,
        SPEC,
        ["driver 'lift'", "'top'", "levels: lo, mid, hi"],
        extra=["--driver", "lift=top"],
    )



# ---------------------------------------------------------------------------------- fuzzing
# Junk that mutations insert, YAML tags ('!') included.
JUNK = st.sampled_from(
    list(":-[]{},#&*|>'\"%@`?\t 0123456789.eE+xyz~!")
    + ["\n", "  ", "\n  ", ": ", "- ", ".nan", ".inf", "null", "\x00", "\u00e9", "\x07", "\ufeff"]
)
MUTATION = st.tuples(st.sampled_from(["delete_line", "swap", "insert"]), st.floats(0, 1), JUNK)
FUZZ_SOURCES = [BASE, JANSEN]


def mutate(text: str, mutations) -> str:
    for op, where, junk in mutations:
        if op == "delete_line":
            lines = text.split("\n")
            if len(lines) > 1:
                del lines[min(int(where * len(lines)), len(lines) - 1)]
            text = "\n".join(lines)
        elif op == "swap" and len(text) > 2:
            k = min(int(where * (len(text) - 1)), len(text) - 2)
            text = text[:k] + text[k + 1] + text[k] + text[k + 2 :]
        else:
            k = int(where * len(text))
            text = text[:k] + junk + text[k:]
    return text


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(source=st.sampled_from(range(len(FUZZ_SOURCES))), mutations=st.lists(MUTATION, min_size=1, max_size=4))
def test_mutations_never_crash(tmp_path, source, mutations):
    text = mutate(FUZZ_SOURCES[source], mutations)
    path = tmp_path / "fuzz.yaml"
    path.write_text(text, encoding="utf-8", newline="")
    res = runner.invoke(app, ["validate", str(path)])
    assert res.exit_code in (0, 3, 4, 5, 6), (res.exit_code, res.stderr, text)
    assert_clean(res)
    if res.exit_code:
        assert flat(res.stderr).startswith("error:"), res.stderr


# ------------------------------------------------------------------------ messages that guide
def test_triangle_given_length_is_told_it_takes_lengths(tmp_path, monkeypatch):
    text = edit(JANSEN, "lengths: [41.5, 55.8, 40.1]", "length: [41.5, 55.8, 40.1]")
    msg = expect_error(tmp_path, monkeypatch, text, SPEC, ["unknown field 'length'", "did you mean 'lengths'",
                                                           "side lengths [PQ, QR, RP]", "a triangle body takes:"],
                       at=f"{line_of(text, 'length: [41.5')}:")
    assert "did you mean 'length'?" not in msg, msg


def test_body_without_type_lists_the_types(tmp_path, monkeypatch):
    text = edit(BASE, "    type: bar\n    points: [Q, B]", "    points: [Q, B]")
    msg = expect_error(tmp_path, monkeypatch, text, SPEC, ["missing field 'type'", "bar, triangle, rigid"],
                       at=f"{line_of(text, 'points: [Q, B]')}:5: bodies.rocker")
    assert "discriminator" not in msg, msg


def test_units_block_must_name_its_angle_unit(tmp_path, monkeypatch):
    """The choice (docs/mechanism-files.md): require `angle` in a units block, rather than guess from
    the numbers whether a rate is in deg/s."""
    text = edit(BASE, "units: {length: m, angle: deg, mass: kg}", "units: {length: m, mass: kg}")
    expect_error(tmp_path, monkeypatch, text, SPEC, ["missing required field 'angle'", "rad or deg"],
                 at=f"{line_of(text, 'units:')}:")
    # without a units block the file is in m, rad, kg
    monkeypatch.chdir(tmp_path)
    (tmp_path / "si.yaml").write_text(edit(BASE, "units: {length: m, angle: deg, mass: kg}\n", "").replace(
        "rate: 114.59155902616465", "rate: 2.0"))
    assert runner.invoke(app, ["validate", "si.yaml", "--pose-only"]).exit_code == 0


def test_set_error_is_located_at_the_set_not_the_file(tmp_path, monkeypatch):
    msg = expect_error(tmp_path, monkeypatch, JANSEN, SPEC, ["--set bodies.upper.lengths.1=155.8", "triangle"],
                       extra=["--set", "bodies.upper.lengths.1=155.8"])
    assert msg.split("problem", 1)[1].strip().startswith("--set bodies.upper.lengths.1=155.8 (into m.yaml:"), msg
