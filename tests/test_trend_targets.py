"""Trend targets: a metric that rises (or falls) over several runs of one driver. Each value is the
metric of its own run, simulated separately here; the range form's values are numpy.linspace's;
runs at a level are shared with the other targets at that level; fit's sub-plans keep a trend's runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import horseleg_cli as hl
from horseleg_cli.check import evaluate as C
from horseleg_cli.errors import SpecError
from horseleg_cli.fit.search import subplan
from horseleg_cli.simulation.run import execute
from horseleg_cli.spec.targets import parse_targets

ROOT = Path(__file__).resolve().parents[1]
HORSE = ROOT / "mechanisms" / "horse_leg.yaml"
RUN = {"analysis": "kinematic", "dt": 0.02, "t_end": 3.2}


def _targets(body: list[dict]) -> hl.Targets:
    return hl.loads_targets(yaml.safe_dump({"schema_version": 1, "run": RUN, "targets": body}), file="t.yaml")


def _own_run(value) -> dict:
    return hl.simulate(HORSE, drivers={"L3": value}, **RUN).metrics()


def test_each_value_is_its_own_runs_metric_and_the_range_is_linspace():
    t = _targets([{"name": "depth", "trend": "depth_below_pivot", "over": {"L3": "min:max:5"},
                   "direction": "decreasing"}])
    row = hl.check(HORSE, t)["targets"][0]
    levels = hl.load(HORSE).levels["L3"]
    between = np.linspace(levels["min"], levels["max"], 5)
    assert row["at"][0] == "min" and row["at"][-1] == "max"
    assert [float(a) for a in row["at"][1:-1]] == list(between[1:-1])
    want = [_own_run(v)["depth_below_pivot"] for v in ["min", *between[1:-1], "max"]]
    assert row["values"] == want
    steps = np.diff(want)
    assert row["got"] == row["margin"] == -steps.max()
    assert row["pass"] == bool(np.all(steps <= 0))


def test_direction_scale_and_residual():
    """On one set of runs: increasing and decreasing see the same steps with opposite signs; the
    residual is the hinge of a `min: 0` target on the smallest step."""
    body = [{"name": "up", "trend": "step_height", "over": {"L3": ["min", "avg", "max"]}, "scale": 0.01},
            {"name": "down", "trend": "step_height", "over": {"L3": ["min", "avg", "max"]},
             "direction": "decreasing", "scale": 0.01}]
    up, down = hl.check(HORSE, _targets(body))["targets"]
    h = [_own_run(lv)["step_height"] for lv in ("min", "avg", "max")]
    rise = min(h[1] - h[0], h[2] - h[1])
    assert up["got"] == pytest.approx(rise, abs=1e-15)
    assert down["got"] == pytest.approx(-max(h[1] - h[0], h[2] - h[1]), abs=1e-15)
    assert up["r"] == pytest.approx(-max(1 - rise / 0.01, 0.0), abs=1e-12)
    assert up["pass"] == (rise >= 0) and down["pass"] == (down["got"] >= 0)
    assert up["pass"] != down["pass"]  # the three lifts are not all equal


def test_a_trend_shares_the_level_runs_of_the_other_targets():
    body = """  - {metric: depth_below_pivot, drivers: {L3: min}, min: 0}
  - {trend: depth_below_pivot, over: {L3: "min:max:4"}}
  - {metric: depth_below_pivot, drivers: {L3: max}, min: 0}
"""
    text = "schema_version: 1\nrun: {analysis: kinematic, dt: 0.02, t_end: 3.2}\ntargets:\n" + body
    plan = C.plan_check(HORSE.read_text(), str(HORSE), [parse_targets(text, "t.yaml")])
    assert len(plan.requests) == 4  # min, two lengths between, max
    assert plan.targets[0].run == 0 and plan.targets[2].run == 3
    assert plan.targets[1].runs == (0, 1, 2, 3) and plan.targets[1].at[0] == "min"
    # fit's sub-plan of the trend alone renumbers its runs and evaluates as the whole plan does
    runs = [C.RunData.from_record(execute(r).record) for r in plan.requests]
    whole = plan.evaluate(runs)[1]
    sub = subplan(plan, [1], None)
    assert len(sub.requests) == 4 and sub.targets[0].runs == (0, 1, 2, 3)
    part = sub.evaluate(runs)[0]
    assert (part.got, part.r, part.extra) == (whole.got, whole.r, whole.extra)
    only_last = subplan(plan, [2], None)
    assert len(only_last.requests) == 1 and only_last.targets[0].run == 0


@pytest.mark.parametrize("target, message", [
    ({"trend": "depth_below_pivot", "over": {"L4": "min:max:3"}}, "no driver named 'L4'"),
    ({"trend": "depth_below_pivot", "over": {"L3": "min:mux:3"}}, "did you mean 'max'"),
    ({"trend": "depth_below_pivot", "over": {"L3": ["min"]}}, "at least 2 values"),
    ({"trend": "depth_below_pivot", "over": {"L3": "min:max"}}, "range 'A:B:N'"),
    ({"trend": "depth_below_pivot", "over": {"L3": [0.1, -0.1]}}, "not a length"),
    ({"trend": "depth_below_pivt", "over": {"L3": ["min", "max"]}}, "did you mean 'depth_below_pivot'"),
    ({"trend": "depth_below_pivot", "over": {"L3": ["min", "max"]}, "drivers": {"L3": "avg"}},
     "both in over and in drivers"),
    ({"trend": "depth_below_pivot", "over": {"L3": ["min", "max"]}, "direction": "up"}, "direction"),
])
def test_bad_trends_name_the_field(target, message):
    try:
        report = hl.check(HORSE, _targets([target]))
    except SpecError as exc:  # a bad shape: the targets file itself is invalid
        text = str(exc)
    else:  # a name the mechanism lacks: this file cannot be checked against them
        text = report["files"][0]["error"]
    assert message in text
