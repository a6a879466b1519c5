"""Path metrics of any end effector (stroke, time ratio, path length, straightness), against closed
forms and an independent exhaustive minimum zone; and which files get gait metrics: only those
whose end effector is a foot (a gait: block)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import horseleg_cli as hl
from horseleg_cli.analysis.path import path_metrics, principal_direction
from horseleg_cli.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = ROOT / "mechanisms"
runner = CliRunner()
GAIT_KEYS = ("duty_factor", "step_height", "stride_length", "depth_below_pivot", "foot_speed_max", "stance")
PATH_KEYS = ("stroke", "time_ratio", "path_length", "straightness", "straight_length")


def loop(n: int, period: float = math.pi) -> tuple[np.ndarray, np.ndarray]:
    """One period and its closing sample on an even grid, as a run gives it: (time (n + 1,), phase)."""
    t = np.linspace(0.0, period, n + 1)
    return t, 2 * math.pi * t / period


# ------------------------------------------------------------------------------ synthetic paths
def test_a_circle_by_its_closed_forms():
    r, n = 0.3, 400
    t, phi = loop(n)
    p = np.column_stack([0.1 + r * np.cos(phi), -0.2 + r * np.sin(phi)])
    m = path_metrics(t, p, period=math.pi, fraction=0.25)
    assert m.stroke == pytest.approx(2 * r, rel=1e-12)
    assert m.path_length == pytest.approx(2 * n * r * math.sin(math.pi / n), rel=1e-12)  # the polygon's
    assert m.time_ratio == pytest.approx(1.0, abs=1e-9)  # its x goes back and forth in equal halves
    # a quarter circle (101 samples, its ends and middle among them): the minimum zone lies between
    # its chord and the tangent at its middle, the sagitta r (1 - cos 45 deg) apart
    assert m.straightness == pytest.approx(0.5 * r * (1 - math.cos(math.pi / 4)), rel=1e-9)
    assert m.straight_length == pytest.approx(2 * r * math.sin(math.pi / 4), rel=1e-9)


def test_a_line_is_straight_and_its_longest_straight_run_is_reported():
    t, phi = loop(400)
    p = np.column_stack([0.05 * np.cos(phi), 0.02 * np.cos(phi)])  # back and forth on a line
    m = path_metrics(t, p, period=math.pi, fraction=0.5)
    assert m.straightness <= 1e-15
    assert m.stroke == pytest.approx(2 * math.hypot(0.05, 0.02), rel=1e-12)
    assert m.straight_length == pytest.approx(m.stroke, rel=1e-12)  # half a cycle: one whole stroke
    np.testing.assert_allclose(m.stroke_direction, np.array([0.05, 0.02]) / math.hypot(0.05, 0.02), atol=1e-12)


def test_a_path_that_does_not_go_back_and_forth_has_no_time_ratio():
    t, phi = loop(400)
    twice = np.column_stack([np.cos(2 * phi), 0.1 * np.sin(phi)])  # along x it turns back twice a cycle
    assert path_metrics(t, twice, period=math.pi).time_ratio is None
    still = np.tile([0.3, 0.4], (len(t), 1))
    m = path_metrics(t, still, period=math.pi)
    assert m.stroke == 0 and m.time_ratio is None and m.straightness == 0 and m.path_length == 0


def test_the_principal_direction_is_turned_to_positive_x():
    p = np.column_stack([-np.linspace(0, 1, 50), np.linspace(0, 1, 50)])
    np.testing.assert_allclose(principal_direction(p), [math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-15)
    np.testing.assert_allclose(principal_direction(np.column_stack([np.zeros(5), np.arange(5.0)])), [0.0, 1.0],
                               atol=1e-15)


# ------------------------------------------------------------------------------- the mechanisms
def metrics_of(name: str, **kw) -> tuple[hl.Result, dict]:
    res = hl.simulate(hl.load(MECHANISMS / name), **kw)
    assert res.status == "ok"
    return res, res.metrics()


def test_the_slotted_lever_quick_return_ratio_is_its_closed_form():
    mech = hl.load(MECHANISMS / "quick_return_shaper.yaml")
    r = mech.spec.bodies["crank"].length
    d = math.dist(mech.spec.points["O"], mech.spec.points["Q"])
    alpha = math.asin(r / d)  # the lever's extremes: Q->A tangent to the crank circle
    res, m = metrics_of("quick_return_shaper.yaml")
    assert m["time_ratio"] == pytest.approx((math.pi + 2 * alpha) / (math.pi - 2 * alpha), rel=5e-6)
    assert m["time_ratio"] == pytest.approx(2.0, rel=5e-6)  # r / d = 1/2
    # the ram's stroke is the lever end's, 2 L sin(alpha): B is as high at both ends of the swing
    lever = 0.5
    assert m["stroke"] == pytest.approx(2 * lever * math.sin(alpha), abs=2e-7)
    assert m["straightness"] <= 1e-12 and m["stroke_direction"] == pytest.approx([1.0, 0.0], abs=1e-12)


def test_the_peaucellier_point_runs_on_its_line():
    res, m = metrics_of("peaucellier_lipkin.yaml")
    arm, side, crank = 0.30, 0.12, 0.10
    k = (arm * arm - side * side) / (2 * crank)
    p = res.point("P").position
    assert np.abs(p[:, 0] - k).max() <= 1e-12  # on x = (L^2 - s^2) / (2 a) at every sample
    theta = res.driver("crank").value
    np.testing.assert_allclose(p[:, 1], k * np.tan(theta / 2), rtol=0, atol=1e-12)
    assert m["straightness"] <= 1e-12
    assert m["stroke"] == pytest.approx(2 * k * math.tan(math.radians(20)), abs=2e-7)


def hoekens_point(theta: np.ndarray) -> np.ndarray:
    """Hoekens' coupler point P = A + 2 (B - A) in closed form: crank 0.1 about O, rocker 0.25 about
    Q = (0.2, 0), coupler 0.25, B the circle intersection on the left of A->Q."""
    g, a, h, b = 0.2, 0.1, 0.25, 0.25
    ax, ay = a * np.cos(theta), a * np.sin(theta)
    dx, dy = g - ax, -ay
    d = np.hypot(dx, dy)
    x = (h * h - b * b + d * d) / (2 * d)
    y = np.sqrt(h * h - x * x)
    bx, by = ax + (x * dx - y * dy) / d, ay + (x * dy + y * dx) / d
    return np.column_stack([ax + 2 * (bx - ax), ay + 2 * (by - ay)])


def least_zone(points: np.ndarray) -> float:
    """Half the least width of a point set, exactly: the least width of its convex hull is reached
    with one line along a hull edge, so it is the smallest, over the edges, of the largest distance
    of a hull vertex from the edge's line."""
    from scipy.spatial import ConvexHull

    v = points[ConvexHull(points).vertices]
    e = np.roll(v, -1, axis=0) - v
    normal = np.column_stack([-e[:, 1], e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
    heights = np.abs(np.einsum("evj,ej->ev", v[None, :, :] - v[:, None, :], normal))  # edge e's line, vertex v
    return 0.5 * float(heights.max(axis=1).min())


def test_hoekens_straightness_is_the_exhaustive_minimum_zone():
    """Every half-cycle segment of the closed-form path, its exact least zone (convex hull), the
    least of them: the metric, which searches only round the best least-squares segments, finds it
    to 1e-6 of itself."""
    res, m = metrics_of("hoekens_straight_line.yaml", dt=0.01)
    t = res.time
    n = len(t) - 1  # the window: every sample but the last (it repeats the first)
    p = hoekens_point(2.0 * t[:n])
    np.testing.assert_allclose(res.point("P").position[:n], p, rtol=0, atol=1e-12)
    steps = round(0.5 * n)
    zones = [least_zone(p[(i + np.arange(steps + 1)) % n]) for i in range(n)]
    assert m["straightness"] == pytest.approx(min(zones), rel=1e-6)
    assert m["straightness"] == pytest.approx(0.4877e-3, abs=2e-7)  # Hoekens at a 0.1 m crank: +-0.49 mm
    assert m["straight_length"] == pytest.approx(0.400, abs=2e-3)


def test_the_four_bar_transmission_angle_is_its_closed_form():
    g, a, h, b = 0.40, 0.10, 0.35, 0.30
    _, m = metrics_of("fourbar_crank_rocker.yaml")
    loop_metrics = m["loops"]["fourbar"]
    assert loop_metrics["transmission_at"] == ["A", "B", "Q"]  # at B, between the coupler and the rocker

    def mu(theta: float) -> float:
        return math.acos((h * h + b * b - a * a - g * g + 2 * a * g * math.cos(theta)) / (2 * h * b))

    assert loop_metrics["transmission_angle_min"] == pytest.approx(mu(0.0), abs=1e-12)  # crank 0 is sampled
    assert loop_metrics["transmission_angle_max"] == pytest.approx(mu(math.pi), abs=1e-6)


def test_loops_that_are_no_four_bar_have_no_transmission_angle():
    res = hl.simulate(hl.load(MECHANISMS / "horse_leg.yaml"), analysis="kinematic", dt=0.005)
    loops = res.metrics()["loops"]
    assert loops["five_bar"] == {"transmission_angle_min": None, "transmission_angle_max": None,
                                 "transmission_at": None}
    assert loops["foot"]["transmission_angle_min"] is None  # a triangle
    assert 0 < loops["three_bar"]["transmission_angle_min"] < loops["three_bar"]["transmission_angle_max"] < math.pi


# ----------------------------------------------------------------------------- foot or not
def cli_json(*args) -> dict:
    res = runner.invoke(app, [*map(str, args), "--json"])
    assert res.exit_code == 0, res.stderr
    return json.loads(res.stdout)


@pytest.mark.parametrize("name, foot", [("theo_jansen.yaml", True), ("klann.yaml", True), ("horse_leg.yaml", True),
                                        ("horse_leg_gait.yaml", True), ("fourbar_crank_rocker.yaml", False),
                                        ("slider_crank.yaml", False), ("hoekens_straight_line.yaml", False)])
def test_gait_metrics_only_for_a_foot_and_path_metrics_for_every_end_effector(name, foot):
    m = hl.simulate(hl.load(MECHANISMS / name), analysis="kinematic", dt=0.01).metrics()
    assert all((k in m) == foot for k in GAIT_KEYS), sorted(m)
    assert all(k in m for k in PATH_KEYS)


def test_no_gait_metric_of_a_file_without_gait_in_summary_sweep_and_simulate(tmp_path):
    mech = MECHANISMS / "slider_crank.yaml"
    sim = cli_json("simulate", mech, "-o", tmp_path / "s.h5", "--dt", "0.01")["runs"][0]["metrics"]
    summary = cli_json("summary", tmp_path / "s.h5")["runs"][0]["metrics"]
    sweep = cli_json("sweep", mech, "--set", "bodies.crank.length=0.08,0.1", "--dt", "0.01",
                     "-o", tmp_path / "w.h5")["runs"]
    for metrics in (sim, summary, *(r["metrics"] for r in sweep)):
        assert not any(k in metrics for k in GAIT_KEYS) and metrics["stroke"] > 0
    assert sim == summary
    with hl.open(tmp_path / "w.h5") as f:
        columns = list(f.sweep_table)
    assert "stroke" in columns and not any(k in columns for k in GAIT_KEYS)
    assert [r["metrics"]["stroke"] for r in sweep] == pytest.approx([0.16, 0.2], abs=1e-6)  # 2 r each


def test_check_seeks_the_straightest_segment_only_for_a_target_that_reads_it():
    from horseleg_cli.check import evaluate as C
    from horseleg_cli.spec.targets import parse_targets

    text = (MECHANISMS / "slider_crank.yaml").read_text()
    for metric, seeks in (("stroke", False), ("straight_length", True)):
        lt = parse_targets(f"schema_version: 1\nrun: {{dt: 0.01}}\ntargets:\n  - {{metric: {metric}, min: 0}}\n",
                           "t.yaml")
        plan = C.plan_check(text, "slider_crank.yaml", [lt])
        assert plan.targets[0].setup.straightest is seeks
