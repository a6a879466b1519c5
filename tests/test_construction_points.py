"""Points declared by their place on other points (`{line: [A, B], ratio: r}`, `{frame: [A, B],
local: [u, v]}`), flat triangles, and the joints' own coordinates (a pin's relative angles, a
slider's travel) that every run stores: each against the hand-computed closed form."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import horseleg_cli as hl
from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode

ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = ROOT / "mechanisms"
HOEKENS = MECHANISMS / "hoekens_straight_line.yaml"
runner = CliRunner()


def flat(text: str) -> str:
    return " ".join(text.split())


# ------------------------------------------------------------------------- construction points
def test_a_point_on_the_extension_of_a_bar_is_exactly_there_at_every_sample():
    res = hl.simulate(hl.load(HOEKENS))
    a, b, p = (res.point(n).position for n in "ABP")
    assert len(p) == 3143
    assert np.abs(p - (a + 2.0 * (b - a))).max() <= 1e-15  # P = A + 2 (B - A), to round-off
    a_ref, b_ref = np.array([0.10, 0.0]), np.array([0.15, 0.2449489742783178])  # as written
    model = res.mechanism.model
    np.testing.assert_array_equal(model.point_ref[model.point_index("P")], a_ref + 2.0 * (b_ref - a_ref))


def test_a_flat_triangle_carries_the_same_point():
    """The coupler as a triangle [A, B, P] whose sides 0.25 + 0.25 = 0.5 make it flat: refused once,
    now the same rigid line of three points as the bar with its construction point."""
    text = HOEKENS.read_text()
    flat_triangle = text.replace(
        "coupler: {type: bar, points: [A, B, P], length: 0.25, density: 1.0}",
        "coupler: {type: triangle, points: [A, B, P], lengths: [0.25, 0.25, 0.5], density: 1.0}").replace(
        "P: {line: [A, B], ratio: 2.0}", "P: [0.2, 0.4898979485566356]")
    assert flat_triangle != text
    res = hl.simulate(hl.loads(flat_triangle), dt=0.01)
    a, b, p = (res.point(n).position for n in "ABP")
    assert np.abs(p - (a + 2.0 * (b - a))).max() <= 1e-15


def test_a_point_in_a_frame_and_by_distance_along_a_line():
    text = HOEKENS.read_text().replace(
        "  P: {line: [A, B], ratio: 2.0}        # the coupler point, 2 |AB| from A along A->B\n",
        "  P: {line: [A, B], ratio: 2.0}\n"
        "  D: {line: [A, B], distance: 0.1, offset: 0.02}\n"
        "  F: {frame: coupler, local: [0.3, -0.05]}\n"
        "  G: {frame: [Q, B], local: [0.1, 0.0]}\n").replace(
        "points: [A, B, P], length: 0.25", "points: [A, B, P, D, F], length: 0.25").replace(
        "rocker:  {type: bar, points: [Q, B]", "rocker:  {type: bar, points: [Q, B, G]")
    res = hl.simulate(hl.loads(text), dt=0.01)
    a, b, q = res.point("A").position, res.point("B").position, res.point("Q").position
    u = (b - a) / np.hypot(*(b - a).T)[:, None]
    n = np.column_stack([-u[:, 1], u[:, 0]])  # to the left of A->B
    assert np.abs(res.point("D").position - (a + 0.1 * u + 0.02 * n)).max() <= 1e-15
    assert np.abs(res.point("F").position - (a + 0.3 * u - 0.05 * n)).max() <= 1e-15
    w = (b - q) / np.hypot(*(b - q).T)[:, None]
    assert np.abs(res.point("G").position - (q + 0.1 * w)).max() <= 1e-15


@pytest.mark.parametrize(
    "point, words",
    [
        ("{line: [A, Z], ratio: 2}", ["points.P.line[1]", "names point 'Z', which is not in points"]),
        ("{line: [A, B]}", ["points.P", "give either ratio", "or distance"]),
        ("{line: [A, B], ratio: 2, distance: 0.5}", ["points.P", "give either ratio"]),
        ("{line: [A, A], ratio: 2}", ["points.P.line", "two different points"]),
        ("{line: [A, P], ratio: 2}", ["points.P", "built on each other in a circle: P -> P"]),
        ("{frame: coupling, local: [0, 1]}", ["points.P.frame", "body 'coupling'", "did you mean 'coupler'"]),
        ("{frame: [A, B], local: [0]}", ["points.P.local"]),
        ("{line: [A, B], ratoi: 2}", ["unknown field 'ratoi'", "did you mean 'ratio'"]),
        ("{along: [A, B]}", ["a point is [x, y], or a construction"]),
    ],
)
def test_a_bad_construction_is_a_spec_error_naming_its_line(tmp_path, point, words):
    text = HOEKENS.read_text().replace("{line: [A, B], ratio: 2.0}", point, 1)
    (tmp_path / "m.yaml").write_text(text)
    res = runner.invoke(app, ["validate", str(tmp_path / "m.yaml")])
    assert res.exit_code == ExitCode.SPEC, res.stdout + res.stderr
    msg = flat(res.stderr)
    line = text.splitlines().index(next(s for s in text.splitlines() if s.startswith("  P: "))) + 1
    assert f"m.yaml:{line}:" in msg, msg
    for w in words:
        assert w in msg, msg
    assert "Traceback" not in res.stderr


def test_points_built_on_each_other_and_on_coinciding_points(tmp_path):
    text = HOEKENS.read_text().replace("  P: {line: [A, B], ratio: 2.0}",
                                       "  P: {line: [A, E], ratio: 2.0}\n  E: {line: [P, B], ratio: 0.5}")
    text = text.replace("points: [A, B, P], length", "points: [A, B, P, E], length")
    (tmp_path / "c.yaml").write_text(text)
    msg = flat(runner.invoke(app, ["validate", str(tmp_path / "c.yaml")]).stderr)
    assert "built on each other in a circle" in msg and ("P -> E -> P" in msg or "E -> P -> E" in msg), msg
    same = HOEKENS.read_text().replace("  Q: [0.20, 0.0]", "  Q: [0.20, 0.0]\n  Z: [0.10, 0.0]").replace(
        "{line: [A, B], ratio: 2.0}", "{line: [A, Z], ratio: 2.0}")
    (tmp_path / "z.yaml").write_text(same)
    res = runner.invoke(app, ["validate", str(tmp_path / "z.yaml")])
    assert res.exit_code == ExitCode.SPEC and "points 'A' and 'Z' coincide" in flat(res.stderr), res.stderr


# ----------------------------------------------------------------------------- joint coordinates
def test_a_slider_travels_by_its_crank_angle():
    res = hl.simulate(hl.load(MECHANISMS / "slider_crank.yaml"))
    r, rod = 0.10, 0.30
    theta = res.driver("crank").value
    x = r * np.cos(theta) + np.sqrt(rod * rod - (r * np.sin(theta)) ** 2)
    travel = res["joints/slide/travel"]
    assert travel.shape == (len(theta), 1) and res.unit("joints/slide/travel") == "m"
    np.testing.assert_allclose(travel[:, 0], x - 0.40, rtol=0, atol=1e-12)  # from S at 0.40, the reference pose


def test_a_joint_angle_is_the_relative_angle_of_its_bodies_from_the_reference_pose():
    g, a, h, b = 0.40, 0.10, 0.35, 0.30
    res = hl.simulate(hl.load(MECHANISMS / "fourbar_crank_rocker.yaml"))
    theta = res.driver("crank").value
    ax, ay = a * np.cos(theta), a * np.sin(theta)
    dx, dy = g - ax, -ay
    d = np.hypot(dx, dy)
    x = (h * h - b * b + d * d) / (2 * d)
    y = np.sqrt(h * h - x * x)
    bx, by = ax + (x * dx - y * dy) / d, ay + (x * dy + y * dx) / d  # B on the open branch
    rocker = np.unwrap(np.arctan2(by, bx - g))
    coupler = np.unwrap(np.arctan2(by - ay, bx - ax))
    ref_rocker = math.atan2(0.28428, 0.30417 - 0.40)  # the file's pose: B as written, the lengths applied
    ref_coupler = math.atan2(0.28428, 0.30417 - 0.10)
    for joint, want in (("O", theta), ("Q", rocker - ref_rocker), ("A", (coupler - ref_coupler) - theta),
                        ("B", (rocker - ref_rocker) - (coupler - ref_coupler))):
        got = res[f"joints/{joint}/angle"]
        assert got.shape == (len(theta), 1) and res.unit(f"joints/{joint}/angle") == "rad"
        np.testing.assert_allclose(got[:, 0], want, rtol=0, atol=1e-10, err_msg=joint)


def test_a_pin_of_three_bodies_has_two_relative_angles_and_info_and_export_show_them(tmp_path):
    out = tmp_path / "j.h5"
    res = runner.invoke(app, ["simulate", str(MECHANISMS / "theo_jansen.yaml"), "-o", str(out), "--dt", "0.01"])
    assert res.exit_code == 0, res.stderr
    with hl.open(out) as f:
        run = f.runs[0]
        angle = run["joints/C/angle"]  # C joins crank, bar_j and bar_k
        q = {b: run.body(b).q[:, 2] for b in ("crank", "bar_j", "bar_k")}
        np.testing.assert_allclose(angle, np.column_stack([q["bar_j"] - q["crank"], q["bar_k"] - q["crank"]]),
                                   rtol=0, atol=1e-15)
    info = runner.invoke(app, ["info", str(out)])
    assert "joints/C/angle" in info.stdout and "joints/O/angle" in info.stdout
    csv = tmp_path / "csv"
    assert runner.invoke(app, ["export", str(out), "--csv", str(csv)]).exit_code == 0
    header = (next(csv.iterdir()) / "joints.csv").read_text().splitlines()[0]
    assert "C.angle.bar_j [rad]" in header and "C.angle.bar_k [rad]" in header and "O.angle.crank [rad]" in header
