"""What the metrics of a file's runs read from the mechanism file besides the runs' datasets: the
ground rule, whether the end effector is a foot, the fraction of the cycle the straightest segment
spans, and the topology of the declared loops. Resolved once per file from the mechanism text as
written (what a results file stores), as the ground rule is (`analysis.ground`), so a run in memory
and the same run read back get the same metrics.

What the mechanism says, and what follows (docs/metrics.md):

* `gait:` present (even `gait: {}`): the end effector is a **foot**; its path gets the gait metrics
  (duty factor, step height, stance, ...) besides the path metrics. Absent: the path metrics only.
  A mechanism that cannot be read (a foreign results file) keeps the older reading: gait metrics for
  any end effector.
* `path_metrics.straight_fraction`: the straightest segment's share of the cycle (default 0.25).
* `loops:` declared: each gets its transmission angle over the window, when it is a four-bar.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from horseleg_cli.analysis.gait import GroundRule
from horseleg_cli.analysis.path import DEFAULT_STRAIGHT_FRACTION
from horseleg_cli.errors import HorselegError

__all__ = ["LoopTopology", "MetricSetup", "metric_setup"]


@dataclass(frozen=True)
class LoopTopology:
    """A declared loop as the metrics read it: its joints in order (open), the point giving each
    joint's position, the link of each side (None where none), whether every joint is a pin, and
    its declared input and output angles."""

    name: str
    joints: tuple[str, ...]
    points: tuple[str, ...]
    sides: tuple[str | None, ...]
    revolute: bool
    input: tuple[str, ...] | None
    output: tuple[str, ...] | None


@dataclass(frozen=True)
class MetricSetup:
    """Everything the metrics of a file's runs take from its mechanism (module docstring)."""

    rule: GroundRule = GroundRule()
    gait: bool | None = None  # None: not known (the mechanism cannot be read): any end effector is a foot
    straight_fraction: float = DEFAULT_STRAIGHT_FRACTION
    loops: tuple[LoopTopology, ...] = ()
    crank: tuple[tuple[str, str, str], ...] = ()  # (axle, driven body, body it turns relative to)
    straightest: bool = True  # seek the straightest segment (False: a caller that reads none of its metrics)

    def with_rule(self, rule: GroundRule) -> MetricSetup:
        return dataclasses.replace(self, rule=rule)

    def foot(self, end_effector: str) -> bool:
        """Does this end effector get the gait metrics?"""
        return bool(end_effector) and self.gait is not False


def metric_setup(mechanism, rule: GroundRule | None = None) -> MetricSetup:
    """The setup of a mechanism: a spec.schema.MechanismSpec, its YAML text as written, or None (a
    mechanism not known: the defaults). `rule`: the ground rule resolved for it (default 2 %)."""
    from horseleg_cli.analysis.ground import spec_of

    rule = rule or GroundRule()
    spec = spec_of(mechanism)
    if spec is None:
        return MetricSetup(rule)
    crank, loops = _loops(spec) if spec.loops else ((), ())
    return MetricSetup(rule, spec.gait is not None, float(spec.path_metrics.straight_fraction), loops, crank)


def _loops(spec) -> tuple[tuple, tuple[LoopTopology, ...]]:
    """(crank sides, declared loops) from the compiled mechanism's joint graph; none when it does
    not compile (its runs then have no loop to measure either)."""
    from horseleg_cli.model.compile import compile_model
    from horseleg_cli.model.graph import crank_sides, loop_definitions
    from horseleg_cli.spec.load import LoadedSpec
    from horseleg_cli.spec.source import SourceMap

    file = "<stored mechanism>"
    try:
        model = compile_model(LoadedSpec(spec, "", file, SourceMap(file)))
        crank = crank_sides(spec, model)
        defs, _, _ = loop_definitions(spec, model, crank)
    except HorselegError:
        return (), ()
    loops = tuple(LoopTopology(d.name, tuple(d.joints), tuple(d.points), tuple(d.sides), all(k == "R" for k in d.kinds),
                               tuple(d.input) if d.input else None, tuple(d.output) if d.output else None)
                  for d in defs if d.source == "declared")
    return tuple(tuple(c) for c in crank), loops
