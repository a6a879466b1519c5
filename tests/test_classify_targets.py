"""Classify targets: a declared loop's type, label and transmission, from check's own runs at the
levels classify simulates. On the same cycles (one crank period from t = 0, the same step) they are
what `hl.classify` reports, linearity index included; a wrong class fails with its residual."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

import horseleg_cli as hl
from horseleg_cli.check import evaluate as C
from horseleg_cli.spec.targets import parse_targets

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
GAIT = ROOT / "mechanisms" / "horse_leg_gait.yaml"
DT = 0.01


def _targets(targets: list[dict]) -> hl.Targets:
    # one period from t = 0: the cycle classify simulates
    text = yaml.safe_dump({"schema_version": 1, "run": {"analysis": "kinematic", "dt": DT, "t_end": math.pi},
                           "targets": targets}, sort_keys=False)
    return hl.loads_targets(text, file="t.yaml")


@pytest.mark.parametrize("mechanism", [FOURBAR, GAIT])
def test_every_declared_loop_is_classified_as_classify_does(mechanism):
    classified = {lp["name"]: lp for lp in hl.classify(mechanism, dt=DT)["loops"]}
    declared = list(hl.load(mechanism).spec.loops)
    wants = []
    for name in declared:
        lp = classified[name]
        kind = "linear" if lp["transmission"]["linear"] else "non-linear"
        wants.append({"name": name, "classify": name, "type": lp["type"], "label": lp["label"], "transmission": kind})
    rows = hl.check(mechanism, _targets(wants))["targets"]
    assert [r["name"] for r in rows] == declared
    for r in rows:
        lp = classified[r["name"]]
        assert r["pass"] and r["r"] == 0.0, r
        assert (r["type"], r["label"]) == (lp["type"], lp["label"])
        assert r["linearity_index"] == lp["transmission"]["linearity_index"]


def test_a_wrong_class_fails_and_says_which_field():
    rows = hl.check(GAIT, _targets([{"classify": "foot", "type": "foot", "label": "biological"},
                                    {"classify": "five_bar", "transmission": "non-linear"}]))["targets"]
    foot, five = rows
    assert not foot["pass"] and foot["r"] == C.PENALTY
    assert foot["got"] == f"{foot['type']} / {foot['label']}" and "not foot" in foot["note"]
    assert five["pass"] and five["got"] == "non-linear"


def test_its_runs_are_the_declared_levels_shared_with_the_other_targets():
    text = """schema_version: 1
targets:
  - {metric: duty_factor, drivers: {L3: max}, min: 0}
  - {classify: foot, type: 3R}
"""
    plan = C.plan_check(GAIT.read_text(), str(GAIT), [parse_targets(text, "t.yaml")])
    assert [r.drivers for r in plan.requests] == [(("L3", "max"),), (("L3", "min"),), (("L3", "avg"),)]
    cls = plan.targets[1]
    assert cls.runs == (1, 2, 0) and cls.at == ("min", "avg", "max") and cls.reference == 1  # avg: the file's level


@pytest.mark.parametrize("target, message", [
    ({"classify": "foot"}, "type, label or transmission"),
    ({"classify": "fot", "type": "foot"}, "did you mean 'foot'"),
    ({"classify": "foot", "label": "organic"}, "biological"),
    ({"classify": "foot", "type": "foot", "drivers": {"L3": "min"}}, "takes no drivers"),
])
def test_bad_classify_targets_name_the_field(target, message):
    try:
        report = hl.check(GAIT, _targets([target]))
    except hl.SpecError as exc:
        text = str(exc)
    else:
        text = report["files"][0]["error"]
    assert message in text
