"""`horseleg check` and the targets vocabulary: every kind of target passing and failing on the
shipped four-bar and slider-crank (short runs, dt 4 ms), the residual conventions fit relies on,
run planning, errors with their lines, exit codes, JUnit, --jobs, and log-friendly output.

Expected values come from closed forms (the four-bar and slider-crank geometry of these two linkages), a
conservation law (a frictionless crank at constant rate does no net work per period) or a second,
independent run; never from what check printed before.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from horseleg_cli.check import evaluate as C
from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode, InputFileError, SpecError
from horseleg_cli.spec.targets import MetricTarget, parse_targets

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
FOURBAR = ROOT / "tests" / "data" / "fourbar_foot.yaml"  # the same, with `gait: {}`: B's path gets gait metrics
SLIDER = ROOT / "mechanisms" / "slider_crank.yaml"
runner = CliRunner()

# the four-bar: ground g = 0.40, crank a = 0.10, coupler h = 0.35, rocker b = 0.30 (m), B above O-Q
G, A, H, B = 0.40, 0.10, 0.35, 0.30


def rocker_deg(d: float, b: float = B) -> float:
    """The rocker angle [Q, B] from +x when |OB| = d (a toggle: d = h +- a)."""
    return 180.0 - math.degrees(math.acos((G * G + b * b - d * d) / (2 * G * b)))


ROCKER_LO, ROCKER_HI = rocker_deg(H + A), rocker_deg(H - A)
B_STRIDE = B * (math.cos(math.radians(ROCKER_LO)) - math.cos(math.radians(ROCKER_HI)))  # = 0.175


def coupler_point(theta: float, h: float = H) -> tuple[float, float]:
    """B at crank angle theta, from the circle intersection |AB| = h, |QB| = b, B left of A->Q."""
    ax, ay = A * math.cos(theta), A * math.sin(theta)
    dx, dy = G - ax, -ay
    d = math.hypot(dx, dy)
    x = (h * h - B * B + d * d) / (2 * d)
    y = math.sqrt(h * h - x * x)
    return ax + (x * dx - y * dy) / d, ay + (x * dy + y * dx) / d


def flat(text: str) -> str:
    return " ".join(text.split())


def invoke(*args, code: int = 0):
    res = runner.invoke(app, ["check", *map(str, args)])
    both = res.stdout + res.stderr
    assert res.exit_code == code, f"exit {res.exit_code}, wanted {code}: {both}"
    assert "Traceback" not in both and "internal error" not in both, both
    return res


QUICK_EXPECT = """
expect:
  run: {dt: 0.004}
  targets:
    - {status: ok}
    - {metric: stride_length, min: 0.1}
    - {metric: step_height, max: 0.2}
    - {metric: foot_speed_max, max: 1}
    - {metric: duty_factor, min: 0}
"""


def quick_copy(src: Path, dst: Path, text: str | None = None) -> Path:
    """A shipped mechanism without its own expect block (1 ms runs), its end effector read as a foot
    (a gait block), with five quick targets, gait metrics among them."""
    base = (text or src.read_text()).split("\nexpect:")[0]
    dst.write_text(base + ("" if "\ngait:" in base else "\ngait: {}\n") + QUICK_EXPECT)
    return dst


def targets_file(tmp_path: Path, body: str, name: str = "t.yaml", run: str = "run: {dt: 0.004}") -> Path:
    p = tmp_path / name
    p.write_text(f"schema_version: 1\n{run}\ntargets:\n{body}", encoding="utf-8")
    return p


def check_json(*args, code: int = 0) -> dict:
    return json.loads(invoke(*args, "--json", code=code).stdout)


def by_name(report: dict) -> dict[str, dict]:
    return {t["name"]: t for t in report["targets"]}


# ------------------------------------------------------------------------------ the vocabulary
def test_the_contracts_minimal_form_is_accepted():
    text = """schema_version: 1
parameters:                       # fit only
  bodies.crank.length: [12.0, 18.0]
targets:
  - name: stride
    metric: stride_length
    drivers: {L3: max}
    value: 0.06791
    tolerance: 0.0001
  - metric: duty_factor
    min: 0.3
  - status: ok
  - path: {point: foot, reference: foot.csv}
    tolerance: 0.05
"""
    lt = parse_targets(text, "t.yaml")
    kinds = [type(t).__name__ for t in lt.spec.targets]
    assert kinds == ["MetricTarget", "MetricTarget", "StatusTarget", "PathTarget"]
    assert lt.spec.parameters == {"bodies.crank.length": (12.0, 18.0)}
    assert lt.spec.targets[0].drivers == {"L3": "max"}
    assert lt.target_where(3).startswith("t.yaml:13:5")


@pytest.mark.parametrize(
    "body, line, words",
    [
        ("  - metric: stride_length\n    value: 0.1\n", 4, ["needs a tolerance"]),
        ("  - metric: stride_length\n    value: 0\n    tolerance: 5%\n", 4, ["non-zero value"]),
        ("  - metric: stride_length\n    min: 0.2\n    max: 0.1\n", 4, ["above max"]),
        ("  - metric: stride_length\n    value: 0.1\n    tolerence: 0.1\n", 6, ["unknown field 'tolerence'",
                                                                           "did you mean 'tolerance'"]),
        ("  - metric: stride_length\n    status: ok\n", 4, ["exactly one of the keys"]),
        ("  - loop: fourbar\n    angle: outptu\n    range: [1, 2]\n    tolerance: 1\n", 5, ["'input' or 'output'"]),
        ("  - loop: fourbar\n    angle: input\n    range: [1, 2]\n", 4, ["missing required field 'tolerance'"]),
        ("  - status: stuck\n", 4, ["'ok'", "'lockup'"]),
        ("  - path: {point: B}\n    tolerance: 1\n", 4, ["reference", "samples"]),
        ("  - status: ok\n  - status: lockup\n    time: 1\n", 5, ["time and time_tolerance"]),
        ("  - status: ok\n    weight: -1\n", 5, ["greater than or equal to 0"]),
        ("  - status: ok\n  bad: [\n", 5, ["YAML syntax error"]),
    ],
)
def test_a_broken_targets_file_is_one_clear_error_with_its_line(tmp_path, body, line, words):
    res = assert_spec_error(tmp_path, body, line, words)
    assert res.stdout == ""  # nothing ran, nothing printed as a result


def assert_spec_error(tmp_path: Path, body: str, line: int, words: list[str]):
    """check FOURBAR --targets (body) exits 4, naming the targets file's line and the words."""
    p = targets_file(tmp_path, body)
    res = invoke(FOURBAR, "--targets", p, code=ExitCode.SPEC)
    text = flat(res.stderr)
    assert f"{p}:{line}:" in text, text
    for w in words:
        assert w in text, text
    return res


def test_parameters_are_validated_though_check_does_not_use_them(tmp_path):
    good = targets_file(tmp_path, "  - status: ok\n",
                        run="parameters: {bodies.crank.length: [0.08, 0.12]}\nrun: {dt: 0.004}")
    assert check_json(FOURBAR, "--targets", good)["passed"]
    bad = targets_file(tmp_path, "  - status: ok\n", name="b.yaml",
                       run="parameters: {bodies.crank.lenght: [0.08, 0.12]}\nrun: {dt: 0.004}")
    res = invoke(FOURBAR, "--targets", bad, code=ExitCode.SPEC)
    assert f"{bad}:2:" in flat(res.stderr) and "did you mean 'length'" in flat(res.stderr)
    neg = targets_file(tmp_path, "  - status: ok\n", name="n.yaml",
                       run="parameters: {bodies.crank.length: [-1, 0.12]}\nrun: {dt: 0.004}")
    res = invoke(FOURBAR, "--targets", neg, code=ExitCode.SPEC)
    assert f"{neg}:2:" in flat(res.stderr) and "greater than 0" in flat(res.stderr)


def test_the_foot_four_bar_is_the_shipped_one_with_a_gait_block():
    shipped = SHIPPED_FOURBAR.read_text()
    foot = FOURBAR.read_text()
    assert "\ngait:" not in shipped and foot.count("\ngait: {}") == 1
    assert "\n".join(line for line in foot.splitlines() if not line.startswith("gait:")) + "\n" == shipped


@pytest.mark.parametrize(
    "body, words",
    [
        ("  - {metric: stride_length, min: 0}\n", ["stride_length is a gait metric", "B is not a foot",
                                                    "no gait: block", "gait: {}", "stroke"]),
        ("  - {metric: depth_below_pivot, min: 0}\n", ["depth_below_pivot is a gait metric", "not a foot"]),
        ("  - {metric: path_length, min: 0, gait: {ground_tolerance: 1mm}}\n", ["ground rule", "not a foot",
                                                                               "no stance"]),
    ],
)
def test_a_gait_target_for_an_end_effector_that_is_no_foot_is_an_error_with_its_line(tmp_path, body, words):
    p = targets_file(tmp_path, body)
    text = flat(invoke(SHIPPED_FOURBAR, "--targets", p, code=ExitCode.SPEC).stderr)
    assert f"{p}:4:" in text, text
    for w in words:
        assert w in text, text


@pytest.mark.parametrize(
    "body, line, words",
    [
        ("  - {metric: stride_lenght, value: 0.1, tolerance: 0.1}\n", 4,
         ["unknown metric", "did you mean 'stride_length'"]),
        ("  - {metric: drivers.crank.effort_peek, max: 1}\n", 4, ["unknown driver metric", "effort_peak"]),
        ("  - {metric: drivers.motor.effort_peak, max: 1}\n", 4, ["no driver 'motor'", "crank"]),
        ("  - {metric: depth_below_pivot, min: 0}\n", 4, ["needs a reference_point"]),
        ("  - {metric: loops.four_bar.transmission_angle_min, min: 0}\n", 4, ["no declared loop 'four_bar'",
                                                                           "did you mean 'fourbar'"]),
        ("  - {metric: loops.fourbar.transmission_angle_minimum, min: 0}\n", 4, ["unknown loop metric",
                                                                              "transmission_angle_min"]),
        ("  - {metric: straightnes, max: 0}\n", 4, ["unknown metric", "did you mean 'straightness'"]),
        ("  - {loop: four_bar, angle: input, range: [0, 360], tolerance: 1}\n", 4, ["no loop named 'four_bar'",
                                                                                "did you mean 'fourbar'"]),
        ("  - {path: {point: C, samples: [[0, 0, 0]]}, tolerance: 1}\n", 4, ["no point named 'C'"]),
        ("  - {status: ok, drivers: {crank: fast}}\n", 4, ["'fast' is neither a number nor a level"]),
        ("  - {status: ok, drivers: {L3: max}}\n", 4, ["no driver named 'L3'"]),
        ("  - {status: ok, set: {bodies.crank.lenght: 0.1}}\n", 4, ["no field", "did you mean 'length'"]),
        ("  - {status: ok, set: {bodies.crank.length: -0.1}}\n", 4, ["greater than 0"]),
        ("  - {metric: drivers.crank.effort_peak, max: 1, analysis: kinematic}\n", 4, ["needs driver efforts"]),
    ],
)
def test_a_target_naming_what_the_mechanism_lacks_is_an_error_with_its_line(tmp_path, body, line, words):
    assert_spec_error(tmp_path, body, line, words)


def test_every_problem_of_a_targets_file_is_reported_at_once(tmp_path):
    body = """  - {metric: stride_lenght, min: 0}
  - {status: ok, set: {bodies.crank.length: -0.1}}
  - {status: ok, drivers: {crank: fast}}
  - {metric: drivers.crank.effort_peak, max: 1, analysis: kinematic}
"""
    res = invoke(FOURBAR, "--targets", targets_file(tmp_path, body), code=ExitCode.SPEC)
    text = flat(res.stderr)
    assert "4 problems" in text and all(f"t.yaml:{n}:" in text for n in (4, 5, 6, 7)), text


def test_a_target_for_an_undeclared_loop_angle_says_how_to_declare_it(tmp_path):
    mech = tmp_path / "m.yaml"
    # without its own expect: block, whose loop targets would name the removed angle (a file error)
    text = FOURBAR.read_text().split("\nexpect:")[0] + "\n"
    mech.write_text(text.replace("    output: [Q, B]    # rocker angle from +x\n", ""))
    p = targets_file(tmp_path, "  - {loop: fourbar, angle: output, range: [0, 1], tolerance: 1}\n")
    res = invoke(mech, "--targets", p, code=ExitCode.SPEC)
    assert "declares no output angle" in flat(res.stderr) and f"{p}:4:" in flat(res.stderr)


@pytest.mark.parametrize(
    "csv, words",
    [
        ("t,x,y\n0,0,0\n", ["no column time", "time, x, y"]),
        ("time [s],u [m],v [m]\n0,0,0\n", ["no columns x, y"]),
        ("time [s],x [in],y [m]\n0,0,0\n", ["unit 'in'", "m, cm, mm"]),
        ("time,x,y\n0,0,0\n0.1,zero,0\n", [":3:", "'zero' is not a finite number"]),
        ("time,x,y\n0.1,0,0\n0.1,0,0\n", [":3:", "time does not increase"]),
        ("", ["empty"]),
    ],
)
def test_a_reference_csv_with_the_wrong_columns_is_an_error_naming_both_lines(tmp_path, csv, words):
    (tmp_path / "ref.csv").write_text(csv)
    p = targets_file(tmp_path, "  - status: ok\n  - {path: {point: B, reference: ref.csv}, tolerance: 1}\n")
    res = invoke(FOURBAR, "--targets", p, code=ExitCode.SPEC)
    text = flat(res.stderr)
    assert f"{p}:5:" in text and "ref.csv" in text, text
    for w in words:
        assert w in text, text


def test_a_missing_reference_file_is_an_input_error_with_the_targets_line(tmp_path):
    p = targets_file(tmp_path, "  - {path: {point: B, reference: nowhere.csv}, tolerance: 1}\n")
    res = invoke(FOURBAR, "--targets", p, code=ExitCode.INPUT_FILE)
    assert f"{p}:4:" in flat(res.stderr) and "nowhere.csv: no such file" in flat(res.stderr)


# --------------------------------------------------------------------- every kind, pass and fail
def test_metric_targets_pass_and_fail_against_the_closed_form(tmp_path):
    h = 0.1068002  # B's y span: b (sin(lo) - sin(hi)), see ROCKER_LO/HI
    assert math.isclose(B * (math.sin(math.radians(ROCKER_LO)) - math.sin(math.radians(ROCKER_HI))), h, abs_tol=1e-7)
    body = f"""  - {{name: stride, metric: stride_length, value: {B_STRIDE!r}, tolerance: 1.0e-5}}
  - {{name: stride 1%, metric: stride_length, value: 0.1755, tolerance: 1%}}
  - {{name: stride off, metric: stride_length, value: 0.17, tolerance: 1.0e-3}}
  - {{name: height band, metric: step_height, min: 0.1067, max: 0.1069}}
  - {{name: height min, metric: step_height, min: 0.11}}
  - {{name: height max, metric: step_height, max: 0.1}}
  - {{name: no net work, metric: drivers.crank.power_mean, value: 0, tolerance: 1.0e-6}}
  - {{name: stiffer, metric: stride_length, set: {{bodies.crank.length: 0.09}}, min: 0.175}}
"""
    rep = by_name(check_json(FOURBAR, "--targets", targets_file(tmp_path, body), code=ExitCode.TARGET_FAILED))
    assert {k: v["pass"] for k, v in rep.items()} == {
        "stride": True, "stride 1%": True, "stride off": False, "height band": True, "height min": False,
        "height max": False, "no net work": True, "stiffer": False}
    assert rep["stride"]["got"] == pytest.approx(B_STRIDE, abs=1e-5)
    assert rep["stride off"]["margin"] == pytest.approx(1e-3 - (rep["stride off"]["got"] - 0.17))
    assert rep["stride off"]["r"] == pytest.approx((rep["stride off"]["got"] - 0.17) / 1e-3)
    # a shorter crank gives a smaller rocker swing: |OB| spans 2 a', so the stride is (2 h a') / g
    assert rep["stiffer"]["got"] == pytest.approx(2 * H * 0.09 / G, abs=1e-5)
    assert rep["no net work"]["run"] == "inverse"  # a driver metric needs torques: inverse, not kinematic
    assert rep["stride"]["unit"] == "m" and rep["no net work"]["unit"] == "W"


def test_status_targets_pin_an_expected_lockup_and_its_time(tmp_path):
    """With a 0.15 m coupler the four-bar is non-Grashof: the crank stops where |AQ| = h + b, i.e.
    cos(theta) = (a^2 + g^2 - (h + b)^2) / (2 a g), at t = theta / (2 rad/s)."""
    theta = math.acos((A * A + G * G - (0.15 + B) ** 2) / (2 * A * G))
    t_stop = theta / 2.0
    body = f"""  - {{name: locks, status: lockup, set: {{bodies.coupler.length: 0.15}}, time: {t_stop!r},
      time_tolerance: 0.01}}
  - {{name: locks early, status: lockup, set: {{bodies.coupler.length: 0.15}}, time: 0.5, time_tolerance: 0.01}}
  - {{name: turns, status: ok, set: {{bodies.coupler.length: 0.15}}}}
  - {{name: the original turns, status: ok}}
  - {{name: stride of a stopped run, metric: stride_length, set: {{bodies.coupler.length: 0.15}}, min: 0}}
"""
    p = targets_file(tmp_path, body)
    report = check_json(FOURBAR, "--targets", p, code=ExitCode.TARGET_FAILED)
    rep = by_name(report)
    assert {k: v["pass"] for k, v in rep.items()} == {
        "locks": True, "locks early": False, "turns": False, "the original turns": True,
        "stride of a stopped run": False}
    assert rep["locks"]["got"] <= t_stop and t_stop - rep["locks"]["got"] <= 0.004 + 1e-9  # the last sample before
    assert rep["turns"]["got"] == "lockup" and rep["turns"]["r"] == C.PENALTY
    assert "did not finish" in rep["stride of a stopped run"]["note"]
    assert len({t["run"] for t in report["targets"]}) == 2  # the four 0.15 m targets share one run


def test_loop_targets_pass_and_fail_per_level_of_a_driver(tmp_path):
    body = f"""  - {{name: rocker, loop: fourbar, angle: output, range: [{ROCKER_LO!r}, {ROCKER_HI!r}],
      tolerance: 0.01}}
  - {{name: crank, loop: fourbar, angle: input, range: [0, 360], tolerance: 0.01}}
  - {{name: crank as -360..0 reads the same, loop: fourbar, angle: input, range: [-360, 0], tolerance: 0.01}}
  - {{name: rocker off, loop: fourbar, angle: output, range: [{ROCKER_LO!r}, 140], tolerance: 0.5}}
"""
    rep = by_name(check_json(FOURBAR, "--targets", targets_file(tmp_path, body), code=ExitCode.TARGET_FAILED))
    assert [v["pass"] for v in rep.values()] == [True, True, True, False]
    lo, hi = rep["rocker"]["range"]
    assert lo == pytest.approx(ROCKER_LO, abs=0.01) and hi == pytest.approx(ROCKER_HI, abs=0.01)
    assert rep["rocker off"]["r"] == pytest.approx((hi - 140) / 0.5)
    assert rep["rocker off"]["margin"] == pytest.approx(0.5 - (hi - 140))


def test_loop_ranges_follow_a_distance_driver_level(tmp_path):
    """A four-bar whose rocker is a distance driver Q-B with levels: at each level the rocker's
    extremes are the toggles of that four-bar."""
    mech = tmp_path / "dd.yaml"
    text = FOURBAR.read_text()
    text = text.replace("  rocker:  {type: bar, points: [Q, B], length: 0.30, density: 1.0}\n", "")
    for joint in ("B: {type: revolute, bodies: [coupler, rocker]}", "Q: {type: revolute, bodies: [ground, rocker]}"):
        text = text.replace(f"  {joint}\n", "")
    driver = "  rocker: {type: distance, points: [Q, B], levels: {short: 0.28, long: 0.30}, level: long}\n"
    text = text.replace("drivers:\n", "drivers:\n" + driver)
    mech.write_text(text)
    want = {level: (rocker_deg(H + A, b), rocker_deg(H - A, b)) for level, b in (("short", 0.28), ("long", 0.30))}
    body = "".join(f"  - {{name: {lv}, loop: fourbar, angle: output, drivers: {{rocker: {lv}}}, "
                   f"range: [{lo!r}, {hi!r}], tolerance: 0.01}}\n" for lv, (lo, hi) in want.items())
    report = check_json(mech, "--targets", targets_file(tmp_path, body))
    assert report["passed"] and report["files"][0]["runs"] == 2
    typo = targets_file(tmp_path, "  - {status: ok, drivers: {rocker: shortt}}\n", name="typo.yaml")
    res = invoke(mech, "--targets", typo, code=ExitCode.SPEC)
    assert f"{typo}:4:" in flat(res.stderr) and "did you mean 'short'" in flat(res.stderr)


def test_path_targets_against_csv_samples_and_a_results_file(tmp_path):
    times = [0.25, 0.5, 1.0, 2.0, 3.0]
    xy = [coupler_point(2 * t) for t in times]
    rows = "\n".join(f"{t!r},{x * 1000!r},{y * 1000!r}" for t, (x, y) in zip(times, xy, strict=True))
    (tmp_path / "b_mm.csv").write_text(f"time [s],x [mm],y [mm],vx [m/s]\n{rows}\n")  # export layout, in mm
    (tmp_path / "b_bare.csv").write_text("# B from the closed form\ntime,x,y\n" + "\n".join(
        f"{t!r},{x!r},{y!r}" for t, (x, y) in zip(times, xy, strict=True)) + "\n")  # bare: file units (m)
    shifted = [(x + 0.002, y) for x, y in xy]
    (tmp_path / "b_off.csv").write_text("time,x,y\n" + "\n".join(
        f"{t!r},{x!r},{y!r}" for t, (x, y) in zip(times, shifted, strict=True)) + "\n")
    sim = runner.invoke(app, ["simulate", str(FOURBAR), "--dt", "0.002", "-o", str(tmp_path / "ref.h5")])
    assert sim.exit_code == 0, sim.stderr
    bx, by = map(float, xy[1])
    body = f"""  - {{name: mm, path: {{point: B, reference: b_mm.csv}}, tolerance: 1.0e-5}}
  - {{name: bare, path: {{point: B, reference: b_bare.csv}}, tolerance: 1.0e-5}}
  - {{name: off by 2 mm, path: {{point: B, reference: b_off.csv}}, tolerance: 1.0e-3}}
  - {{name: inline, path: {{point: B, samples: [[0.5, {bx!r}, {by!r}]]}}, tolerance: 1.0e-5}}
  - {{name: another run, path: {{point: B, reference: ref.h5}}, tolerance: 1.0e-5}}
  - {{name: A vs B of another run, path: {{point: A, reference: ref.h5, run: 0, reference_point: B}}, tolerance: 0.01}}
"""
    rep = by_name(check_json(FOURBAR, "--targets", targets_file(tmp_path, body), code=ExitCode.TARGET_FAILED))
    assert {k: v["pass"] for k, v in rep.items()} == {
        "mm": True, "bare": True, "off by 2 mm": False, "inline": True, "another run": True,
        "A vs B of another run": False}
    assert rep["off by 2 mm"]["got"] == pytest.approx(0.002, abs=2e-5)
    assert rep["off by 2 mm"]["r"] == pytest.approx(rep["off by 2 mm"]["got"] / 1e-3)
    assert rep["mm"]["unit"] == "m"


def test_path_tolerance_and_distance_are_in_the_mechanism_files_unit(tmp_path):
    """The same B path, the mechanism rewritten in mm: the distance reads 1000 times larger."""
    mm = tmp_path / "mm.yaml"
    text = FOURBAR.read_text().replace("units: {length: m,", "units: {length: mm,")
    for v in ("0.40", "0.10", "0.35", "0.30", "0.30417", "0.28428"):
        text = text.replace(v, repr(float(v) * 1000))
    text = text.replace("density: 1.0", "density: 0.001")
    mm.write_text(text.split("\nexpect:")[0])
    x, y = coupler_point(1.0)
    sample = f"[[0.5, {x * 1000 + 1.5!r}, {y * 1000!r}]]"
    body = f"  - {{name: shifted, path: {{point: B, samples: {sample}}}, tolerance: 1}}\n"
    rep = by_name(check_json(mm, "--targets", targets_file(tmp_path, body), code=ExitCode.TARGET_FAILED))
    assert rep["shifted"]["got"] == pytest.approx(1.5, abs=1e-3) and rep["shifted"]["unit"] == "mm"


def test_a_reference_beyond_the_run_fails_its_target_with_the_reason(tmp_path):
    body = "  - {path: {point: B, samples: [[10.0, 0, 0]]}, tolerance: 1}\n"
    rep = check_json(FOURBAR, "--targets", targets_file(tmp_path, body), code=ExitCode.TARGET_FAILED)["targets"][0]
    assert not rep["pass"] and "the reference spans" in rep["note"] and rep["r"] == C.PENALTY


# ------------------------------------------------------------------------------- residuals (fit)
def synthetic_run(radius: float = 0.05, n: int = 400) -> C.RunData:
    """A foot on a circle of the given radius at 2 rad/s over one period: stride = lift = 2 radius."""
    t = np.linspace(0.0, math.pi, n + 1)
    th = 2.0 * t
    pos = radius * np.column_stack([np.cos(th), np.sin(th)])
    vel = 2.0 * radius * np.column_stack([-np.sin(th), np.cos(th)])
    acc = -4.0 * pos
    attrs = {"status": "ok", "period": math.pi, "end_effector": "foot", "reference_point": "", "driver_names": []}
    return C.RunData(attrs, {"time": t, "points/foot/position": pos, "points/foot/velocity": vel,
                             "points/foot/acceleration": acc})


def planned(target, kind: str = "metric") -> C.PlannedTarget:
    from horseleg_cli.analysis.gait import GroundRule

    return C.PlannedTarget("t", kind, target, 0, "here", C.wanted_text(target), rule=GroundRule())


@pytest.mark.parametrize("value", [0.0995, 0.1, 0.1004, 0.1011, 0.13])
def test_value_residual_is_the_error_over_the_tolerance(value):
    t = MetricTarget(metric="stride_length", value=value, tolerance=0.001)
    ev = C.evaluate_target(planned(t), synthetic_run())
    assert ev.got == pytest.approx(0.1, abs=1e-12)
    assert ev.r == pytest.approx((0.1 - value) / 0.001)
    assert ev.passed == (abs(0.1 - value) <= 0.001) == (abs(ev.r) <= 1)
    assert ev.margin == pytest.approx(0.001 - abs(0.1 - value))


def test_min_max_residual_is_a_continuous_hinge_with_r_one_at_the_bound():
    got = 0.1
    grid = np.linspace(0.05, 0.15, 201)
    rs = []
    for bound in grid:
        ev = C.evaluate_target(planned(MetricTarget(metric="stride_length", min=float(bound), scale=0.01)),
                               synthetic_run())
        rs.append(ev.r)
        assert ev.passed == (got >= bound - 1e-12) == (abs(ev.r) <= 1 + 1e-12)
        assert ev.margin == pytest.approx(got - bound)
    rs = np.array(rs)
    assert np.max(np.abs(np.diff(rs))) <= (grid[1] - grid[0]) / 0.01 + 1e-9  # Lipschitz 1/scale: continuous
    assert rs[np.argmin(np.abs(grid - 0.1))] == pytest.approx(-1.0)  # at the bound
    assert np.all(rs[grid <= 0.09 - 1e-12] == 0)  # deep inside: no pull
    band = MetricTarget(metric="stride_length", min=0.08, max=0.12)
    assert C.evaluate_target(planned(band), synthetic_run()).r == pytest.approx(0.0)  # centre of the band
    above = MetricTarget(metric="stride_length", min=0.06, max=0.08)
    assert C.evaluate_target(planned(above), synthetic_run()).r == pytest.approx(1 + 0.02 / 0.01)


def test_cost_and_residual_vector_are_the_weighted_squares():
    run = synthetic_run()
    a = C.evaluate_target(planned(MetricTarget(metric="stride_length", value=0.102, tolerance=0.001, weight=4)), run)
    b = C.evaluate_target(planned(MetricTarget(metric="step_height", value=0.1, tolerance=0.01)), run)
    assert a.r == pytest.approx(-2.0) and b.r == pytest.approx(0.0, abs=1e-9)
    assert C.cost([a, b]) == pytest.approx(4 * a.r**2 + b.r**2)
    assert np.allclose(C.residual_vector([a, b]), [2 * a.r, b.r])


def test_driver_metric_names_are_those_the_summary_prints():
    from horseleg_cli.analysis.gait import driver_metrics

    t = np.linspace(0, 1, 11)
    assert tuple(driver_metrics(t, np.sin(t), np.cos(t), period=1.0)) == C.DRIVER_METRICS


# ------------------------------------------------------------------------------------- planning
def test_each_distinct_run_is_planned_once(tmp_path):
    body = """  - {metric: stride_length, min: 0}
  - {metric: step_height, min: 0}
  - {status: ok}
  - {metric: drivers.crank.effort_peak, min: 0}
  - {loop: fourbar, angle: input, range: [0, 360], tolerance: 1}
  - {status: ok, set: {bodies.crank.length: 0.09}}
  - {metric: stride_length, set: {bodies.crank.length: 0.09}, min: 0}
  - {status: ok, analysis: kinematic}
"""
    lt = parse_targets(targets_file(tmp_path, body).read_text(), str(tmp_path / "t.yaml"))
    plan = C.plan_check(FOURBAR.read_text(), str(FOURBAR), [lt])
    # base targets share one run, upgraded to inverse by the effort target; the override is a second
    # run; an explicit kinematic analysis is a third
    assert [(r.options.analysis, r.overrides and r.overrides[0].label()) for r in plan.requests] == [
        ("inverse", ()), ("kinematic", "bodies.crank.length=0.09"), ("kinematic", ())]
    assert [pt.run for pt in plan.targets] == [0, 0, 0, 0, 0, 1, 1, 2]
    extra = plan.requests_with([C.Override("bodies.coupler.length", 0.36)], start=5)
    assert [r.index for r in extra] == [5, 6, 7]
    assert extra[1].overrides[0].path == "bodies.coupler.length" and extra[1].overrides[1].value == 0.09


def test_evaluation_is_a_pure_function_of_in_memory_runs(tmp_path):
    """What fit does: plan once, then run and evaluate candidates without files."""
    from horseleg_cli.simulation.run import execute

    body = f"  - {{metric: stride_length, value: {B_STRIDE!r}, tolerance: 1.0e-4}}\n"
    lt = parse_targets(targets_file(tmp_path, body).read_text(), "t.yaml")
    plan = C.plan_check(FOURBAR.read_text(), str(FOURBAR), [lt])
    base = [C.RunData.from_record(execute(r).record) for r in plan.requests]
    assert plan.evaluate(base)[0].passed
    longer = plan.requests_with([C.Override("bodies.crank.length", 0.11)])
    ev = plan.evaluate([C.RunData.from_record(execute(r).record) for r in longer])[0]
    assert not ev.passed and ev.got == pytest.approx(2 * H * 0.11 / G, abs=1e-4)
    assert plan.evaluate(base)[0].got == pytest.approx(B_STRIDE, abs=1e-4)  # the plan itself is unchanged


# ------------------------------------------------------------------------------ the command
def test_exit_codes(tmp_path):
    ok = targets_file(tmp_path, "  - {status: ok}\n", "ok.yaml")
    fail = targets_file(tmp_path, "  - {metric: stride_length, max: 0.1}\n", "fail.yaml")
    invoke(FOURBAR, "--targets", ok, code=0)
    invoke(FOURBAR, "--targets", fail, code=ExitCode.TARGET_FAILED)
    invoke(FOURBAR, "--targets", tmp_path / "none.yaml", code=ExitCode.INPUT_FILE)
    invoke(tmp_path / "none.yaml", "--targets", ok, code=ExitCode.INPUT_FILE)
    invoke(FOURBAR, "--targets", ok, "--jobs", "0", code=ExitCode.USAGE)
    (tmp_path / "report.xml").write_text("old")
    invoke(FOURBAR, "--targets", ok, "--junit", tmp_path / "report.xml", code=ExitCode.OUTPUT_EXISTS)
    invoke(FOURBAR, "--targets", ok, "--junit", tmp_path / "report.xml", "--force", code=0)
    bare = tmp_path / "bare.yaml"
    bare.write_text(FOURBAR.read_text().split("\nexpect:")[0])
    res = invoke(bare, code=ExitCode.SPEC)
    assert "no targets" in flat(res.stderr)
    broken = tmp_path / "broken.yaml"
    broken.write_text(FOURBAR.read_text().replace("length: 0.35", "length: 0.9"))  # does not assemble
    invoke(broken, code=ExitCode.MODEL)


def test_a_file_that_cannot_be_read_fails_its_own_targets_and_the_others_still_run(tmp_path):
    good = quick_copy(FOURBAR, tmp_path / "good.yaml")
    slider = quick_copy(SLIDER, tmp_path / "slider.yaml")
    text = FOURBAR.read_text()
    invalid = quick_copy(FOURBAR, tmp_path / "invalid.yaml", text.replace("density: 1.0}", "density: -1.0}", 1))
    stuck = quick_copy(FOURBAR, tmp_path / "stuck.yaml", text.replace("length: 0.35", "length: 0.9"))
    report = check_json(good, tmp_path / "missing.yaml", invalid, stuck, slider, code=ExitCode.INPUT_FILE)
    files = {Path(f["file"]).name: f for f in report["files"]}
    assert files["good.yaml"]["passed"] and files["slider.yaml"]["passed"]
    assert files["missing.yaml"]["exit_code"] == ExitCode.INPUT_FILE
    assert "no such file" in files["missing.yaml"]["error"]
    assert files["invalid.yaml"]["exit_code"] == ExitCode.SPEC and "greater than 0" in files["invalid.yaml"]["error"]
    assert files["stuck.yaml"]["exit_code"] == ExitCode.MODEL and "does not assemble" in files["stuck.yaml"]["error"]
    bad = [t for t in report["targets"] if not t["pass"]]
    assert all(t["error"] for t in bad) and not report["passed"]
    count = {n: sum(Path(t["file"]).name == n for t in bad) for n in ("missing.yaml", "invalid.yaml", "stuck.yaml")}
    # an unreadable or invalid file is one failed entry; a valid file that cannot run lists its five targets
    assert count == {"missing.yaml": 1, "invalid.yaml": 1, "stuck.yaml": 5}
    assert len(report["targets"]) == 5 + 1 + 1 + 5 + 5


def test_targets_replace_a_files_own_expect_block_and_a_directory_means_its_files(tmp_path):
    d = tmp_path / "designs"
    d.mkdir()
    quick_copy(FOURBAR, d / "a.yaml")
    quick_copy(SLIDER, d / "b.yml")
    (d / "t.yaml").write_text("schema_version: 1\nrun: {dt: 0.004}\ntargets:\n  - {status: ok}\n")
    res = invoke(d, "--json")
    report = json.loads(res.stdout)
    assert [Path(f["file"]).name for f in report["files"]] == ["a.yaml", "b.yml"]  # t.yaml: a targets file
    assert "t.yaml: a targets file" in flat(res.stderr)
    assert len(report["targets"]) == 10 and report["passed"]  # the two files' own expect blocks
    report = check_json(d / "a.yaml", d / "b.yml", "--targets", d / "t.yaml")
    assert [t["name"] for t in report["targets"]] == ["status", "status"]
    res = invoke(d / "t.yaml", code=ExitCode.SPEC)
    assert "is a targets file, not a mechanism file" in flat(res.stderr)


def test_a_file_of_a_directory_without_targets_is_skipped_with_a_note_or_with_strict_an_error(tmp_path):
    d = tmp_path / "designs"
    d.mkdir()
    quick_copy(FOURBAR, d / "a.yaml")
    (d / "bare.yaml").write_text(FOURBAR.read_text().split("\nexpect:")[0])  # a mechanism without targets
    xml = tmp_path / "report.xml"
    res = invoke(d, "--json", "--junit", xml)
    report = json.loads(res.stdout)
    assert report["passed"] and not report["stopped"]
    files = {Path(f["file"]).name: f for f in report["files"]}
    assert files["a.yaml"]["skipped"] is None and files["a.yaml"]["targets"] == 5
    assert "expect:" in files["bare.yaml"]["skipped"] and files["bare.yaml"]["targets"] == 0
    assert files["bare.yaml"]["passed"] and files["bare.yaml"]["error"] is None
    assert f"note: {d / 'bare.yaml'}: not checked: no `expect:` block" in flat(res.stderr)
    root = junit_of(xml)
    assert root.get("skipped") == "1" and root.get("failures") == "0" and root.get("errors") == "0"
    (suite,) = [s for s in root if s.get("name").endswith("bare.yaml")]
    (case,) = list(suite)
    assert suite.get("skipped") == "1" and "expect:" in case.find("skipped").get("message")
    table = invoke(d).stdout
    assert "bare.yaml: not checked" in table and "5 of 5 targets hold in 1 file(s); 1 file(s) without targets" in table
    # --strict: today's rule, as for a file named on its own
    res = invoke(d, "--strict", code=ExitCode.SPEC)
    assert "no targets" in flat(res.stderr)
    invoke(d / "bare.yaml", code=ExitCode.SPEC)
    # with --targets every file has targets: none is skipped
    t = targets_file(tmp_path, "  - status: ok\n")
    assert [f["skipped"] for f in check_json(d, "--targets", t)["files"]] == [None, None]


def test_the_table_goes_to_stdout_with_every_column(tmp_path):
    p = targets_file(tmp_path, "  - {name: stride, metric: stride_length, value: 0.175, tolerance: 1.0e-4}\n"
                               "  - {name: too short, metric: stride_length, max: 0.1}\n")
    res = invoke(FOURBAR, "--targets", p, code=ExitCode.TARGET_FAILED)
    out = res.stdout
    for word in ("target", "wanted", "got", "margin", "pass", "stride", "0.175 +/- 0.0001 m", "FAIL",
                 "<= 0.1 m", "1 of 2 targets hold"):
        assert word in out, out
    assert "error" not in flat(res.stderr)


def junit_of(path: Path) -> ET.Element:
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    for suite in root:
        assert suite.tag == "testsuite"
        assert set(suite.attrib) >= {"name", "tests", "failures", "errors", "time", "timestamp"}
        cases = list(suite)
        assert all(c.tag == "testcase" and set(c.attrib) == {"name", "classname", "time"} for c in cases)
        assert int(suite.get("tests")) == len(cases)
        assert int(suite.get("failures")) == sum(c.find("failure") is not None for c in cases)
        assert int(suite.get("errors")) == sum(c.find("error") is not None for c in cases)
        assert int(suite.get("skipped")) == sum(c.find("skipped") is not None for c in cases)
        assert float(suite.get("time")) >= 0 and all(float(c.get("time")) >= 0 for c in cases)
        for c in cases:
            assert len(c) <= 1 and all(k.tag in ("failure", "error", "skipped") and k.get("message") for k in c)
    assert int(root.get("tests")) == sum(int(s.get("tests")) for s in root)
    assert int(root.get("failures")) == sum(int(s.get("failures")) for s in root)
    assert int(root.get("errors")) == sum(int(s.get("errors")) for s in root)
    assert int(root.get("skipped")) == sum(int(s.get("skipped")) for s in root)
    return root


def test_junit_report_has_a_suite_per_file_a_case_per_target_and_the_numbers(tmp_path):
    body = """  - {name: path, metric: path_length, value: 0.4184602, tolerance: 1.0e-4}
  - {name: too short, metric: path_length, max: 0.1}
  - {name: turns, status: ok}
"""
    p = targets_file(tmp_path, body)
    xml = tmp_path / "out" / "report.xml"
    xml.parent.mkdir()
    invoke(FOURBAR, SLIDER, tmp_path / "missing.yaml", "--targets", p, "--junit", xml, code=ExitCode.INPUT_FILE)
    root = junit_of(xml)
    suites = list(root)
    assert [s.get("name") for s in suites] == [str(FOURBAR), str(SLIDER), str(tmp_path / "missing.yaml")]
    assert [(s.get("tests"), s.get("failures"), s.get("errors")) for s in suites] == [
        ("3", "1", "0"), ("3", "2", "0"), ("3", "0", "3")]  # slider: a path of 0.4 m misses both
    failure = suites[0].find("testcase[@name='too short']/failure")
    assert "wanted <= 0.1 m" in failure.get("message") and "got 0.4184" in failure.get("message")
    assert f"{p}:5:" in failure.text and "margin" in failure.text
    assert "no such file" in suites[2].find("testcase/error").get("message")
    assert os.listdir(xml.parent) == ["report.xml"]  # no temporary file left


def test_jobs_2_gives_the_serial_result(tmp_path):
    body = """  - {metric: stride_length, min: 0.1}
  - {metric: foot_speed_max, max: 1}
  - {metric: drivers.crank.effort_peak, min: 0}
  - {status: ok, set: {bodies.crank.length: 0.09}}
  - {loop: fourbar, angle: output, range: [100, 140], tolerance: 2}
"""
    p = targets_file(tmp_path, body)
    mech = tmp_path / "m.yaml"
    mech.write_text(FOURBAR.read_text().split("\nexpect:")[0])
    serial = check_json(FOURBAR, mech, SLIDER, "--targets", p, code=ExitCode.SPEC)  # the slider: no loop, no foot
    parallel = check_json(FOURBAR, mech, SLIDER, "--targets", p, "--jobs", "2", code=ExitCode.SPEC)
    assert parallel == serial
    # per four-bar file: the base run (inverse, for the effort) and the override's; the slider fails to plan
    assert [f["runs"] for f in serial["files"]] == [2, 2, 0]


def test_a_dask_scheduler_gives_the_serial_result(tmp_path):
    distributed = pytest.importorskip("distributed")
    body = "  - {metric: path_length, min: 0.1}\n  - {status: ok, set: {bodies.crank.length: 0.09}}\n"
    p = targets_file(tmp_path, body)
    serial = check_json(FOURBAR, SLIDER, "--targets", p)
    # workers in this process, but over tcp: every request and result is serialised as to a remote
    # worker (process workers, which take seconds to start, are tests/test_sweep.py's)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        remote = check_json(FOURBAR, SLIDER, "--targets", p, "--scheduler", cluster.scheduler_address)
    assert remote == serial and serial["passed"]


# ---------------------------------------------------------------------------- log-friendly output
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
COLOUR = re.compile(r"\x1b\[(?:[0-9;]*;)?(?:3[0-9]|9[0-7]|38;[0-9;]+)m")


def horseleg_exe() -> list[str]:
    exe = Path(sys.executable).with_name("horseleg")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "horseleg_cli"]


def test_off_a_terminal_the_output_has_no_escape_codes_and_no_progress_bar(tmp_path):
    p = targets_file(tmp_path, "  - {metric: stride_length, max: 0.1}\n  - {status: ok}\n")
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "NO_COLOR", "HORSELEG_DEBUG")}
    res = subprocess.run([*horseleg_exe(), "check", str(FOURBAR), "--targets", str(p)], capture_output=True,
                         text=True, env=env, timeout=120)
    assert res.returncode == ExitCode.TARGET_FAILED
    assert "FAIL" in res.stdout and "status" in res.stdout
    assert not ANSI.search(res.stdout + res.stderr), repr(res.stdout + res.stderr)
    assert "%" not in flat(res.stderr)  # no progress bar


@pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")
@pytest.mark.parametrize("no_color", [False, True])
def test_on_a_terminal_no_color_turns_colour_off(tmp_path, no_color):
    import pty

    p = targets_file(tmp_path, "  - {metric: stride_length, max: 0.1}\n  - {status: ok}\n")
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "NO_COLOR", "TERM", "COLUMNS")}
    env["TERM"] = "xterm-256color"
    if no_color:
        env["NO_COLOR"] = "1"
    leader, follower = pty.openpty()
    proc = subprocess.Popen([*horseleg_exe(), "check", str(FOURBAR), "--targets", str(p)], stdin=follower,
                            stdout=follower, stderr=follower, env=env, close_fds=True)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    proc.wait(timeout=120)
    os.close(leader)
    text = b"".join(chunks).decode("utf-8", "replace")
    assert proc.returncode == ExitCode.TARGET_FAILED and "FAIL" in text
    assert bool(COLOUR.search(text)) is (not no_color), repr(text[:400])


# ------------------------------------------------------------------------------ inline expect
def test_an_inline_expect_block_is_checked_and_validated_with_its_lines(tmp_path):
    mech = tmp_path / "m.yaml"
    base = FOURBAR.read_text().split("\nexpect:")[0]
    mech.write_text(base + "\nexpect:\n  run: {dt: 0.004}\n  targets:\n    - {status: ok}\n"
                    f"    - {{metric: stride_length, value: {B_STRIDE!r}, tolerance: 1.0e-4}}\n")
    assert check_json(mech)["passed"]
    line = base.count("\n") + 5
    mech.write_text(base + "\nexpect:\n  targets:\n    - {status: ok}\n    - {metric: stride_lenght, min: 0}\n")
    res = invoke(mech, code=ExitCode.SPEC)
    assert f"{mech}:{line}:" in flat(res.stderr) and "did you mean 'stride_length'" in flat(res.stderr)
    mech.write_text(base + "\nexpect:\n  targets:\n    - {status: ok, tolerence: 1}\n")
    res = runner.invoke(app, ["validate", str(mech)])  # the schema sees the block everywhere
    assert res.exit_code == ExitCode.SPEC
    assert f"{mech}:{line - 1}:" in flat(res.stderr) and "tolerence" in flat(res.stderr)


def test_check_plan_errors_are_spec_errors_with_the_targets_file():
    lt = parse_targets("schema_version: 1\ntargets:\n  - {loop: nope, angle: input, range: [0, 1], tolerance: 1}\n",
                       "x.yaml")
    with pytest.raises(SpecError) as exc:
        C.plan_check(FOURBAR.read_text(), str(FOURBAR), [lt])
    assert exc.value.file == "x.yaml" and exc.value.problems[0][0].startswith("x.yaml:3:")
    missing = "schema_version: 1\ntargets:\n  - {path: {point: B, reference: /nonexistent.csv}, tolerance: 1}\n"
    with pytest.raises(InputFileError):
        C.plan_check(FOURBAR.read_text(), str(FOURBAR), [parse_targets(missing, "x.yaml")])


def test_json_is_printed_when_something_was_checked_and_only_then(tmp_path):
    """The one rule of every command: stdout holds the report whenever there is a result, even a
    failing one, and nothing when the command stopped before producing any (README)."""
    missing = tmp_path / "nope.yaml"
    res = runner.invoke(app, ["check", str(missing), "--json"])
    assert res.exit_code == ExitCode.INPUT_FILE and res.stdout == "" and "nope.yaml" in res.stderr
    res = runner.invoke(app, ["check", str(FOURBAR), str(missing), "--json"])
    assert res.exit_code == ExitCode.INPUT_FILE
    files = [f["file"] for f in json.loads(res.stdout)["files"]]
    assert files == [str(FOURBAR), str(missing)]
