"""Numbers written back into a YAML text in place: each value's token is found through the source map
(the line and column `load_yaml` records for every value) and replaced by the new number, so every
comment, blank line, key order and flow/block style of the file stays as it was.

`fit` writes its fitted parameters this way, and marks the file with a header comment saying how it
was made (`with_header`); a refit replaces that header rather than stacking a second one.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import yaml

from horseleg_cli.spec.source import Path, format_path, load_yaml

# A plain YAML number token (PyYAML reads YAML 1.1: ints, floats with a dot, exponents with a sign;
# also the forms without them, which it reads as text: those are refused by `number_at`).
_NUMBER = re.compile(r"[-+]?(?:[0-9][0-9_]*)?\.?[0-9_]*(?:[eE][-+]?[0-9]+)?")
HEADER_MARK = "# Fitted by `horseleg fit`"


class RewriteError(ValueError):
    """A value that cannot be rewritten in place (absent, not a plain number, written twice)."""


def format_number(value: float) -> str:
    """The shortest text that reads back as exactly `value` under YAML 1.1 (which reads `1e-05`,
    without a dot, as text): Python's repr with a '.0' added to a bare mantissa."""
    value = float(value)
    if not math.isfinite(value):
        raise RewriteError(f"cannot write {value!r} as a YAML number")
    text = repr(value)
    mantissa, _, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    text = mantissa + (f"e{exponent if exponent[0] in '+-' else '+' + exponent}" if exponent else "")
    if yaml.safe_load(text) != value:  # a guard: what we write must read back exactly
        raise RewriteError(f"{text} does not read back as {value!r}")
    return text


def normalise(data: Any, parts: Sequence[str | int]) -> Path:
    """The path of `parts` in `data` with negative list indexes made positive; RewriteError when the
    file writes no value there."""
    node, out = data, []
    for depth, part in enumerate(parts):
        if isinstance(node, dict) and part in node:
            node = node[part]
            out.append(part)
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            part = part % len(node)
            node = node[part]
            out.append(part)
        else:
            raise RewriteError(f"the file writes no value at {format_path(tuple(parts[: depth + 1]))}")
    return tuple(out)


def value_at(data: Any, path: Path) -> Any:
    node = data
    for part in path:
        node = node[part]
    return node


def _line_starts(text: str) -> list[int]:
    starts = [0]
    for m in re.finditer("\n", text):
        starts.append(m.end())
    return starts


def number_span(text: str, marks: Mapping[Path, tuple[int, int]], path: Path,
                starts: list[int] | None = None) -> tuple[int, int]:
    """(start, end) offsets of the number token written at `path`."""
    if path not in marks:
        raise RewriteError(f"the file writes no value at {format_path(path)}")
    line, col = marks[path]
    starts = starts or _line_starts(text)
    at = starts[line - 1] + col - 1
    m = _NUMBER.match(text, at)
    token = m.group(0) if m else ""
    end = at + len(token)
    stop = text[end:end + 1]
    if not token or (stop and stop not in " \t\r\n,]}#"):
        shown = text[at:at + 20].split("\n")[0]
        raise RewriteError(f"{format_path(path)} is not written as a plain number (found '{shown}')")
    value = yaml.safe_load(token)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RewriteError(f"{format_path(path)} is written '{token}', which YAML reads as text, not a number")
    return at, end


def rewrite_numbers(text: str, values: Mapping[Path, float], file: str = "<text>") -> str:
    """`text` with the number at each path (normalised, as `normalise` gives) replaced by its new
    value. Everything else is kept byte for byte."""
    _, smap = load_yaml(text, file)
    starts = _line_starts(text)
    spans = []
    for path, value in values.items():
        a, b = number_span(text, smap.marks, tuple(path), starts)
        spans.append((a, b, format_number(value), path))
    spans.sort()
    for (_, b0, _, p0), (a1, _, _, p1) in zip(spans, spans[1:], strict=False):
        if a1 < b0:
            raise RewriteError(f"{format_path(p0)} and {format_path(p1)} are the same token (a YAML alias?)")
    out = text
    for a, b, new, _ in reversed(spans):
        out = out[:a] + new + _aligned(out[b:], len(new) - (b - a))
    expected, _ = load_yaml(text, file)
    for path, value in values.items():
        _set(expected, tuple(path), float(value))
    if load_yaml(out, file)[0] != expected:  # the alignment touched something it should not have
        out = text
        for a, b, new, _ in reversed(spans):
            out = out[:a] + new + out[b:]
    return out


_PADDED_COMMENT = re.compile(r"^([^\n#]*?)( {2,})#")


def _aligned(rest: str, grown: int) -> str:
    """The rest of a line after a token that grew by `grown` characters, with the padding before a
    trailing comment taken in or let out so the comment stays in its column (two spaces at least,
    as the padding it found had)."""
    if grown == 0:
        return rest
    m = _PADDED_COMMENT.match(rest)
    if not m:
        return rest
    pad = max(len(m.group(2)) - grown, 2)
    return m.group(1) + " " * pad + rest[m.end(2):]


def _set(data: Any, path: Path, value: float) -> None:
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


def with_header(text: str, lines: Sequence[str]) -> str:
    """`text` with a header comment (lines without the '# ') at the top, after a first-line editor
    modeline (`# yaml-language-server: ...`) if there is one. A header an earlier fit wrote (it
    starts with HEADER_MARK, continued by lines starting '#   ') is replaced."""
    newline = "\r\n" if "\r\n" in text else "\n"
    body = text.split(newline)
    head: list[str] = []
    if body and body[0].startswith("# yaml-language-server:"):
        head, body = body[:1], body[1:]
    if body and body[0].startswith(HEADER_MARK):
        k = 1
        while k < len(body) and body[k].startswith("#   "):
            k += 1
        body = body[k:]
    header = [HEADER_MARK + (" " + lines[0] if lines else "")] + [f"#   {line}" for line in lines[1:]]
    return newline.join([*head, *header, *body])
