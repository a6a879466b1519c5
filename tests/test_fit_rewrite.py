"""Writing fitted numbers back into a YAML text in place (spec/rewrite.py): only the number tokens
change, every comment and the layout stay, what is written reads back as exactly the value, and a
refit replaces the header instead of stacking one."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from horseleg_cli.spec.load import parse_spec
from horseleg_cli.spec.rewrite import (
    HEADER_MARK,
    RewriteError,
    format_number,
    normalise,
    rewrite_numbers,
    with_header,
)
from horseleg_cli.spec.source import load_yaml

ROOT = Path(__file__).resolve().parents[1]
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_a_written_number_reads_back_exactly_as_yaml_1_1_reads_it(value):
    text = format_number(value)
    assert yaml.safe_load(text) == value and isinstance(yaml.safe_load(text), float)
    assert yaml.safe_load(f"a: [{text}, 1]")["a"][0] == value  # in flow context too


def test_small_and_large_numbers_get_a_dot_so_yaml_does_not_read_text():
    assert format_number(1e-5) == "1.0e-05"  # PyYAML reads 1e-05 as a string
    assert format_number(1e16) == "1.0e+16"
    assert format_number(0.1) == "0.1" and format_number(-38.0) == "-38.0"
    with pytest.raises(RewriteError):
        format_number(math.inf)


def test_only_the_numbers_change_and_every_other_byte_stays():
    text = JANSEN.read_text()
    values = {("bodies", "crank", "length"): 15.25, ("points", "P", 0): -38.125,
              ("bodies", "upper", "lengths", 2): 1e-5}
    out = rewrite_numbers(text, values)
    data, _ = load_yaml(out, "x")
    assert data["bodies"]["crank"]["length"] == 15.25 and data["points"]["P"] == [-38.125, -7.8]
    assert data["bodies"]["upper"]["lengths"] == [41.5, 55.8, 1e-5]
    original, _ = load_yaml(text, "x")
    for key in ("bodies", "points"):  # nothing else moved
        data[key] = original[key] = None
    assert data == original
    changed = [(a, b) for a, b in zip(text.splitlines(), out.splitlines(), strict=True) if a != b]
    assert len(changed) == 3 and len(text.splitlines()) == len(out.splitlines())
    for a, b in changed:  # a longer number takes padding before the trailing comment: it stays in its column
        if "#" in a and "  #" in a:
            assert a.index("#") == b.index("#"), (a, b)
    parse_spec(out, "x")  # still a valid mechanism


def test_block_style_values_and_negative_indexes():
    text = "a:\n  b: 1   # one\n  c:\n    - 2.5\n    - -3\n"
    data, _ = load_yaml(text, "x")
    key = normalise(data, ("a", "c", -1))
    assert key == ("a", "c", 1)
    out = rewrite_numbers(text, {("a", "b"): 10.5, key: 4.0})
    assert out == "a:\n  b: 10.5  # one\n  c:\n    - 2.5\n    - 4.0\n"  # two spaces kept before the comment


@pytest.mark.parametrize("text, path, words", [
    ("a: {b: 1}\n", ("a", "c"), "writes no value"),
    ("a: {b: '1'}\n", ("a", "b"), "not written as a plain number"),
    ("a: {b: 1e5}\n", ("a", "b"), "reads as text"),
    ("a: {b: x1}\n", ("a", "b"), "not written as a plain number"),
])
def test_a_value_that_is_not_a_written_number_is_refused(text, path, words):
    with pytest.raises(RewriteError, match=words):
        rewrite_numbers(text, {path: 2.0})
    if words == "writes no value":
        with pytest.raises(RewriteError, match=words):
            normalise(load_yaml(text, "x")[0], path)


def test_the_header_goes_after_the_modeline_and_a_refit_replaces_it():
    text = JANSEN.read_text()
    once = with_header(text, ["(first)", "command: one", "more"])
    lines = once.splitlines()
    assert lines[0].startswith("# yaml-language-server:") and lines[1] == f"{HEADER_MARK} (first)"
    assert lines[2:4] == ["#   command: one", "#   more"] and lines[4:] == text.splitlines()[1:]
    twice = with_header(once, ["(second)", "command: two"])
    assert twice.splitlines()[1:3] == [f"{HEADER_MARK} (second)", "#   command: two"]
    assert twice.splitlines()[3:] == text.splitlines()[1:]
    plain = with_header("a: 1\n", ["(x)"])
    assert plain == f"{HEADER_MARK} (x)\na: 1\n"
