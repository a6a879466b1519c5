"""The shipped mechanisms' own expectations: `horseleg check mechanisms/` holds in this project's CI
(this test is how `make test` runs it), and each expected value is traced to where it comes from,
independently of the simulator:

* four-bar, Klann's drive four-bar, slider-crank: the closed forms the YAML comments give, recomputed
  here from the file's own lengths and coordinates (a changed length leaves a stale expectation);
* Jansen: the published figures (stride 67.91 mm, lift 22.46 mm, ...);
* horse leg: a regression pin, which the closed-form dyad chain of tests/oracles/horse_leg.py reproduces.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from oracles import horse_leg as oracle
from typer.testing import CliRunner

from horseleg_cli.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = ROOT / "mechanisms"
SHIPPED = sorted(MECHANISMS.glob("*.yaml"))


def expect_of(name: str) -> dict[str, dict]:
    doc = yaml.safe_load((MECHANISMS / name).read_text())
    return {t.get("name") or "": t for t in doc["expect"]["targets"]}, doc


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    """`horseleg check mechanisms/ --jobs 2 --junit ... --json`, once for the module."""
    junit = tmp_path_factory.mktemp("check") / "report.xml"
    res = CliRunner().invoke(app, ["check", str(MECHANISMS), "--jobs", "2", "--junit", str(junit), "--json"])
    return res, junit


def test_every_shipped_expectation_holds(checked):
    res, _ = checked
    report = json.loads(res.stdout)
    failed = [f"{t['file']}: {t['name']}: wanted {t['wanted']}, got {t['got']} {t.get('note', '')}"
              for t in report["targets"] if not t["pass"]]
    assert res.exit_code == 0 and report["passed"], "\n".join(failed) + res.stderr
    per_file = {Path(f["file"]).name: f["targets"] for f in report["files"]}
    assert set(per_file) == {p.name for p in SHIPPED}  # every shipped file carries expectations
    assert all(n >= 5 for n in per_file.values()), per_file


def test_the_junit_report_of_the_shipped_files(checked):
    _, junit = checked
    root = ET.parse(junit).getroot()
    assert [Path(s.get("name")).name for s in root] == [p.name for p in SHIPPED]
    assert root.get("failures") == "0" and root.get("errors") == "0"
    assert int(root.get("tests")) == sum(len(list(s)) for s in root) >= 5 * len(SHIPPED)


def test_fourbar_expectations_are_its_closed_form():
    targets, doc = expect_of("fourbar_crank_rocker.yaml")
    P, bodies = doc["points"], doc["bodies"]
    g = math.dist(P["O"], P["Q"])
    a, h, b = bodies["crank"]["length"], bodies["coupler"]["length"], bodies["rocker"]["length"]

    def rocker(d):  # angle [Q, B] from +x with B above O-Q, when |OB| = d
        return 180.0 - math.degrees(math.acos((g * g + b * b - d * d) / (2 * g * b)))

    lo, hi = rocker(h + a), rocker(h - a)
    t = targets["rocker range (toggles)"]
    assert t["range"] == pytest.approx([lo, hi], abs=0.1 * t["tolerance"])
    path = 2 * b * math.radians(hi - lo)  # B on the rocker's arc, there and back

    def crank_at_toggle(d):  # the crank angle from +x when crank and coupler are in line, |OB| = d
        return math.degrees(math.acos((g * g + d * d - b * b) / (2 * g * d)))

    stroke = crank_at_toggle(h - a) + 180.0 - crank_at_toggle(h + a)  # crank degrees of one stroke
    ratio = max(stroke, 360.0 - stroke) / min(stroke, 360.0 - stroke)

    def mu(theta):  # the transmission angle at B, crank angle theta from the ground line
        return math.acos((h * h + b * b - a * a - g * g + 2 * a * g * math.cos(theta)) / (2 * h * b))

    for name, value in (("B path 0.418460 m (the arc twice)", path), ("time ratio 1.089437 (toggles)", ratio),
                        ("transmission angle min 54.31 deg", mu(0.0)),
                        ("transmission angle max 100.29 deg", mu(math.pi))):
        assert targets[name]["value"] == pytest.approx(value, abs=0.1 * targets[name]["tolerance"]), name
    for t_, x, y in targets["B at crank 90, 180, 270 deg"]["path"]["samples"]:
        th = 2.0 * t_  # 2 rad/s from 0
        ax, ay = a * math.cos(th), a * math.sin(th)
        assert math.dist((x, y), (ax, ay)) == pytest.approx(h, abs=1e-12)
        assert math.dist((x, y), P["Q"]) == pytest.approx(b, abs=1e-12)
        assert (P["Q"][0] - ax) * (y - ay) - (0 - ay) * (x - ax) > 0  # B left of A->Q: the open branch


def test_klann_expectations_are_its_closed_form_and_the_patent_pose():
    targets, doc = expect_of("klann.yaml")
    P, bodies = doc["points"], doc["bodies"]
    g = math.dist(P["crank_axle"], P["rocker2_axle"])
    a, b = bodies["crank"]["length"], bodies["rocker2"]["length"]
    h = bodies["coupler"]["lengths"][0]  # crank_pin-elbow
    s, p, q, lng = sorted([g, a, b, h])
    assert s == a and s + lng < p + q  # Grashof with the crank shortest: a crank-rocker
    ground = math.degrees(math.atan2(P["crank_axle"][1] - P["rocker2_axle"][1],
                                     P["crank_axle"][0] - P["rocker2_axle"][0]))

    def rocker(d):
        return ground + math.degrees(math.acos((g * g + b * b - d * d) / (2 * g * b)))

    t = targets["drive rocker range (toggles)"]
    assert t["range"] == pytest.approx([rocker(h - a), rocker(h + a)], abs=0.1 * t["tolerance"])
    patent = {"elbow": (9.125, 11.807), "knee": (3.024, 13.099), "hip": (11.119, 19.200), "foot": (0.0, 0.0)}
    for name, xy in patent.items():
        (t_, x, y), = targets[f"patent pose: {name}"]["path"]["samples"]
        assert (x, y) == xy and 2.0 * t_ == pytest.approx(math.pi)  # crank at 180 deg


def test_slider_crank_expectations_are_its_closed_form():
    targets, doc = expect_of("slider_crank.yaml")
    r, rod = doc["bodies"]["crank"]["length"], doc["bodies"]["rod"]["length"]
    assert targets["stroke 2r"]["value"] == pytest.approx(2 * r)
    assert targets["path 4r a cycle"]["value"] == pytest.approx(4 * r)  # the stroke there and back
    assert targets["equal strokes"]["value"] == 1.0  # in-line: both strokes take half a turn
    assert targets["stays on the axis"]["max"] <= 1e-12
    for t_, x, y in targets["S at crank 90 and 180 deg"]["path"]["samples"]:
        th = 2.0 * t_
        assert x == pytest.approx(r * math.cos(th) + math.sqrt(rod * rod - (r * math.sin(th)) ** 2), abs=1e-15)
        assert y == 0.0


def test_jansen_expectations_are_the_published_figures():
    """Jansen's foot path (REFERENCE: x -71.52 .. -3.61 mm, y -91.83 .. -69.38 mm, P at y = -7.8 mm;
    43 % within 1 mm, 32 % within 0.25 mm of the lowest point): the targets quote them in SI."""
    targets, doc = expect_of("theo_jansen.yaml")
    assert doc["points"]["P"][1] == -7.8 and doc["reference_point"] == "P"
    for name, value in (("stride 67.91 mm", 0.06791), ("lift 22.46 mm", 0.02246),
                        ("depth below P 84.03 mm", (-7.8 + 91.83) / 1000)):
        assert targets[name]["value"] == pytest.approx(value, abs=1e-12)
        assert targets[name]["tolerance"] == pytest.approx(0.01e-3)  # two ends rounded to 0.005 mm
    assert targets["stride 67.91 mm"]["value"] == pytest.approx((71.52 - 3.61) / 1000)
    assert abs((-69.38 + 91.83) / 1000 - targets["lift 22.46 mm"]["value"]) <= targets["lift 22.46 mm"]["tolerance"]


@pytest.fixture(scope="module")
def horse_paths():
    """The closed-form chain's points over one crank turn (3600 angles) at each L3 level of horse_leg.yaml."""
    leg = oracle.read(MECHANISMS / "horse_leg.yaml")
    theta = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
    return {level: oracle.solve(leg, theta, L3)[0] for level, L3 in leg.levels.items()}


def test_horse_leg_pins_agree_with_the_closed_form_chain(horse_paths):
    """The regression pins are the current figures, as an independent solver sees them (the dyad
    chain at 3600 crank angles, its own duty factor, depth and loop-angle ranges), within their
    tolerances."""
    targets, doc = expect_of("horse_leg.yaml")
    percent = float(doc["gait"]["ground_tolerance"].rstrip("%"))
    o2_y = doc["points"][doc["reference_point"]][1]
    seen = 0
    for t in doc["expect"]["targets"]:
        P = horse_paths[t["drivers"]["L3"]]
        toe_y = P[doc["end_effector"]][:, 1]
        if t.get("metric") == "duty_factor":
            assert t["value"] == pytest.approx(oracle.duty_factor(toe_y, percent), abs=t["tolerance"]), t
        elif t.get("metric") == "depth_below_pivot":
            assert t["value"] == pytest.approx(o2_y - toe_y.min(), abs=t["tolerance"]), t
        else:
            spec = doc["loops"][t["loop"]][t["angle"]]
            got = oracle.angle_range_deg(oracle.loop_angle(P, spec))
            assert t["range"] == pytest.approx(got, abs=t["tolerance"]), t
        seen += 1
    assert seen == 24  # 3 duty factors, 3 depths, the 18 angle ranges of the paper's Table 2


def test_horse_leg_pins_say_the_papers_numbers_beside_them():
    text = (MECHANISMS / "horse_leg.yaml").read_text()
    block = text[text.index("\nexpect:"):]
    lines = [ln for ln in block.splitlines() if ln.strip().startswith("- {")]
    assert len(lines) == 24 and all("# paper " in ln for ln in lines)
    for paper in ("0.1782", "0.227", "0.3267", "0.073", "0.1924", "0.281", "94-124", "7.0-69.33"):
        assert f"paper {paper}" in block
