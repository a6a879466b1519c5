"""The ground rule a file's runs are measured with, resolved in one place for every reader:
`summary`, `simulate`, `sweep`, `plot`, `animate`, `export`, `check`, `fit` and the Python API.

The layers, lowest first: the default (2 % of each run's step height); the mechanism file's `gait`
block; then either the options of a command (`--ground-tolerance`, `--ground-line`,
`--stance-direction`, or the API's keywords of the same names) or a target's own `gait:` fields.
The file's block and a target's fields are in the mechanism file's length unit, like every number
of the file (a string keeps its own unit: "1mm", "2%"); options are in m. The unit is applied
here, once. The rule comes from the mechanism text as written: `--set` changes the runs, not the
rule, so a results file (which stores that text) gives the same rule when read back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from horseleg_cli.analysis.gait import GroundRule
from horseleg_cli.errors import HorselegError, SpecError, UsageError
from horseleg_cli.spec.units import LENGTH

FIELDS = ("ground_tolerance", "ground_line", "stance_direction")
OPTIONS = {f: "--" + f.replace("_", "-") for f in FIELDS}  # the command-line names of the fields


@dataclass(frozen=True)
class GroundChoice:
    """A rule and where it came from, for reports: the fields given (`given`, in the names the
    caller used), else the file's gait block (`from_file`), else the default. `setup` is everything
    the metrics take from the mechanism, this rule included (`analysis.setup`)."""

    rule: GroundRule
    given: tuple[str, ...] = ()
    from_file: bool = False
    mechanism: Any = field(default=None, compare=False, repr=False)  # the spec the rule was read from

    @cached_property
    def setup(self):
        from horseleg_cli.analysis.setup import metric_setup

        return metric_setup(self.mechanism, self.rule)

    @property
    def source(self) -> str:
        if self.given:
            return "from " + ", ".join(self.given)
        return "the file's gait block" if self.from_file else "the default; the file has no gait block"

    def describe(self) -> str:
        """The rule and its source in one line, e.g. "y <= min y + 2 % of step height (the default; ...)"."""
        return f"{self.rule.describe()} ({self.source})"


def _in_metres(value: Any, scale: float) -> Any:
    """A gait field of the file in m: a number (or a string that is one) times the file's length
    unit; a percentage or a length with its own unit stays text for `GroundRule.parse`."""
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, int | float):
        return value * scale
    try:
        return float(value) * scale
    except (TypeError, ValueError):
        return value


def _fields(block: Any, scale: float) -> tuple:
    """(tolerance, line, direction) of a gait block or a target's gait fields, lengths in m."""
    if block is None:
        return (None, None, None)
    return (_in_metres(block.ground_tolerance, scale), _in_metres(block.ground_line, scale), block.stance_direction)


def _merged(*layers: tuple) -> GroundRule:
    """The rule of the layers (each (tolerance, line, direction), None where it gives nothing), the
    last layer that gives a field winning. ValueError when the result is no rule."""
    tol, line, direction = (next((layer[k] for layer in reversed(layers) if layer[k] is not None), None)
                            for k in range(3))
    return GroundRule.parse(tol, ground_line=line, stance_direction=direction)


def spec_of(mechanism):
    """The spec of a mechanism (a MechanismSpec, or its YAML text); None when the text does not
    parse (a foreign or damaged results file: its runs then get the default rule)."""
    if mechanism is None or not isinstance(mechanism, str):
        return mechanism
    from horseleg_cli.spec.load import parse_spec

    try:
        return parse_spec(mechanism, "<stored mechanism>").spec
    except HorselegError:
        return None


def target_rule(spec, override=None) -> GroundRule:
    """The rule of one target: the file's gait block with the target's `gait:` fields (a
    spec.targets.GroundSettings, or None) in their place, both in the file's length unit.
    ValueError when the fields make no rule."""
    scale = LENGTH[spec.units.length]
    return _merged(_fields(spec.gait, scale), _fields(override, scale))


def ground_rule(mechanism, ground_tolerance: str | float | None = None, ground_line: float | None = None,
                stance_direction: str | None = None, *, names: Mapping[str, str] | None = None) -> GroundChoice:
    """One rule for every run of a file: the given fields (a tolerance in m, "N%" or a length with
    its unit; a ground line in m; "+x" or "-x"), else the mechanism's gait block, else 2 %.

    `mechanism` is the mechanism's spec or its YAML text as written (None: the default rule);
    `names` the names the caller's user gave the fields, for messages (default: the keywords).
    A bad field given raises UsageError; a file gait block that makes no rule, SpecError."""
    names = {f: f for f in FIELDS} | dict(names or {})
    if stance_direction is not None and stance_direction not in ("+x", "-x"):
        raise UsageError(f"{names['stance_direction']} must be +x or -x (got '{stance_direction}')")
    if ground_line is not None and not (isinstance(ground_line, int | float) and math.isfinite(ground_line)):
        raise UsageError(f"{names['ground_line']} must be a finite height in m (got {ground_line})")
    if ground_tolerance is not None:
        try:
            GroundRule.parse(ground_tolerance)
        except ValueError as exc:
            raise UsageError(f"{names['ground_tolerance']}: {exc}") from None
    spec = spec_of(mechanism)
    block = spec.gait if spec is not None else None
    file_layer = _fields(block, LENGTH[spec.units.length] if block is not None else 1.0)
    given = (ground_tolerance, ground_line, stance_direction)
    try:
        rule = _merged(file_layer, given)
    except ValueError as exc:
        raise SpecError("<stored mechanism>", [("gait", str(exc))]) from None
    return GroundChoice(rule, tuple(names[f] for f, v in zip(FIELDS, given, strict=True) if v is not None),
                        block is not None, spec)
