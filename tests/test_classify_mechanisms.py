"""Tests of horseleg_cli.classification.run: loops found in the joint graph, four-bar classes of shipped and
synthetic mechanisms over a simulated cycle, levels of a distance driver, and the bare four-bar path."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from horseleg_cli.classification.fourbar import MULLER_NOTE, classify_fourbar, grashof, muller_code
from horseleg_cli.classification.run import classify_bare_fourbar, classify_mechanism
from horseleg_cli.errors import ModelError, SpecError

MECH = Path(__file__).resolve().parent.parent / "mechanisms"
DT = 0.004  # a coarse step keeps every cycle fast; the checks below allow for it


def _run(name_or_text: str, file: str | None = None, **kw) -> dict:
    if file is None:
        path = MECH / name_or_text
        return classify_mechanism(path.read_text(), str(path), dt=kw.pop("dt", DT), **kw)
    return classify_mechanism(name_or_text, file, dt=kw.pop("dt", DT), **kw)


def _loop(result: dict, name: str) -> dict:
    for lp in result["loops"]:
        if lp["name"] == name:
            return lp
    raise AssertionError(f"no loop {name!r} in {[lp['name'] for lp in result['loops']]}")


def _by_joints(result: dict, joints: set[str]) -> dict:
    hits = [lp for lp in result["loops"] if set(lp["joints"]) == joints]
    assert len(hits) == 1, [lp["joints"] for lp in result["loops"]]
    return hits[0]


CONTRACT_KEYS = {"name", "joints", "type", "label", "grashof", "muller_code", "transmission", "ranges",
                 "transmission_angle_deg"}


def _check_contract(result: dict) -> None:
    json.dumps(result, allow_nan=False)  # JSON-ready, no NaN
    assert set(result) >= {"loops", "notes", "levels"}
    for lp in result["loops"]:
        assert CONTRACT_KEYS <= set(lp)
        if lp["grashof"] is not None:
            assert set(lp["grashof"]) == {"class", "T", "input_full_turn"}
            assert lp["muller_note"] == MULLER_NOTE
        if lp["transmission"] is not None:
            assert set(lp["transmission"]) == {"sign", "linear", "linearity_index", "k"}
        for rng in (lp["ranges"] or {}).values():
            for key in ("alpha_deg", "beta_deg"):
                lo, hi = rng[key]
                assert 0.0 <= 0.5 * (lo + hi) < 360.0 and hi >= lo  # the range's middle in [0, 360)


# ------------------------------------------------------------------------------------ shipped files


@pytest.fixture(scope="module")
def crank_rocker() -> dict:
    return _run("fourbar_crank_rocker.yaml")


def test_fourbar_crank_rocker_declared_loop(crank_rocker):
    _check_contract(crank_rocker)
    assert crank_rocker["cycle_rank"] == 1
    assert [lp["name"] for lp in crank_rocker["loops"]] == ["fourbar"]  # the auto loop is the declared one
    lp = _loop(crank_rocker, "fourbar")
    assert lp["joints"] == ["O", "A", "B", "Q"]
    assert lp["type"] == "crank-rocker" and lp["grashof"]["class"] == "crank-rocker"
    assert lp["grashof"]["input_full_turn"] is True
    assert lp["label"] == "engineering"
    assert lp["transmission"]["sign"] == "reversing" and lp["transmission"]["linear"] is False
    assert lp["fourbar"]["ground"] == ["O", "Q"] and lp["fourbar"]["input"] == ["O", "A"]
    assert lp["lengths"] == pytest.approx({"ground": 0.40, "input": 0.10, "output": 0.30, "coupler": 0.35},
                                          abs=1e-9)
    # β (the absolute angle of Q→B; the ground line is +x) against the closed form
    closed = classify_fourbar(0.40, 0.10, 0.30, 0.35)
    rng = lp["ranges"]["base"]
    assert rng["alpha_deg"] == [0.0, 360.0]
    assert rng["beta_deg"] == pytest.approx(closed["ranges"]["cycle"]["beta_deg"], abs=0.05)
    assert lp["transmission_angle_deg"] == pytest.approx(closed["transmission_angle_deg"], abs=0.05)
    assert lp["muller_code"] == closed["muller_code"]
    assert lp["toggle_angles_deg"]["coupler_input"] == pytest.approx(
        closed["toggle_angles_deg"]["coupler_input"], abs=1e-6)
    assert lp["toggle_angles_deg"]["coupler_output"] == []  # a crank never meets μ = 0 or 180°


@pytest.fixture(scope="module")
def jansen() -> dict:
    return _run("theo_jansen.yaml")


def test_jansen_three_independent_loops(jansen):
    _check_contract(jansen)
    # 7 bodies + ground, 10 pairwise pins: 10 - 7 = 3 loops; the triangles are bodies, not loops
    assert jansen["cycle_rank"] == 3
    autos = [lp for lp in jansen["loops"] if lp["source"] == "auto"]
    assert [lp["name"] for lp in autos] == ["auto_1", "auto_2", "auto_3"]
    assert len(jansen["loops"]) == 3
    for lp in autos:  # four-bars, each closed by four different links
        assert len(lp["joints"]) == 4 and len(set(lp["sides"])) == 4


def test_jansen_crank_fourbar_O_C_U_P(jansen):
    lp = _by_joints(jansen, {"O", "C", "U", "P"})
    assert lp["joints"] == ["O", "C", "U", "P"]  # starts at the crank axle, ends with the ground side
    assert lp["sides"] == ["crank", "bar_j", "upper", "ground"]
    assert lp["fourbar"]["input"] == ["O", "C"] and lp["fourbar"]["ground"] == ["O", "P"]
    g, a, b, h = math.hypot(38.0, 7.8) * 1e-3, 15e-3, 41.5e-3, 50e-3  # |OP|, m, b, j in m
    expect = grashof(g, a, b, h)
    assert expect.class_name == "crank-rocker"
    assert lp["grashof"]["class"] == "crank-rocker" and lp["type"] == "crank-rocker"
    assert lp["grashof"]["T"] == pytest.approx(list(expect.T), abs=1e-9)
    assert lp["grashof"]["input_full_turn"] is True
    assert lp["ranges"]["base"]["alpha_deg"] == [0.0, 360.0]  # derived α = [P, O, C] turns fully
    assert lp["label"] == "engineering"
    assert lp["muller_code"] == muller_code(a, h, b, g)


def test_jansen_other_loops(jansen):
    # O-C-L-P: T2 = b + g - a - h = 39.3 + 38.79 - 15 - 61.9 = 1.19 mm, inside ε = 1 % of 155 mm
    lp = _by_joints(jansen, {"O", "C", "L", "P"})
    assert lp["grashof"]["class"] == "change-point"
    assert lp["grashof"]["T"][1] == pytest.approx(
        (39.3 + math.hypot(38.0, 7.8) - 15.0 - 61.9) * 1e-3, abs=1e-9)
    # the knee loop P-L-K-T, rocking on the upper triangle: no full turn, so a Muller code
    lp = _by_joints(jansen, {"P", "L", "K", "T"})
    assert lp["sides"] == ["bar_c", "lower", "bar_f", "upper"]
    assert lp["type"] == lp["muller_code"] and lp["crank_driven"] is False


def test_klann_drive_loop():
    res = _run("klann.yaml")
    _check_contract(res)
    assert res["cycle_rank"] == 2
    lp = _loop(res, "drive")
    assert lp["type"] == "crank-rocker" and lp["label"] == "engineering"
    assert lp["transmission"]["sign"] == "reversing" and not lp["transmission"]["linear"]
    # closed form: ground crank_axle–rocker2_axle; β is absolute, θ₄ is from the ground line
    ca, r2 = np.array([17.607, 11.807]), np.array([12.101, 10.186])
    g = float(np.hypot(*(r2 - ca))) * 1e-2
    closed = classify_fourbar(g, 2.976e-2, 3.390e-2, 5.506e-2, branch=lp["branch"])
    lo, hi = closed["ranges"]["cycle"]["beta_deg"]
    frame = math.degrees(math.atan2(*(r2 - ca)[::-1]))
    blo, bhi = lp["ranges"]["base"]["beta_deg"]
    assert bhi - blo == pytest.approx(hi - lo, abs=0.1)
    assert (blo - (lo + frame)) % 360.0 == pytest.approx(0.0, abs=0.1)
    # the other loop (crank, coupler, leg, rocker1, ground) is found automatically: a 5R
    auto = _loop(res, "auto_1")
    assert set(auto["joints"]) == {"crank_axle", "crank_pin", "knee", "hip", "rocker1_axle"}
    assert auto["type"] == "5R"


# ------------------------------------------------------------------------------------ synthetic files

HEAD = """schema_version: 1
name: {name}
units: {{length: m, angle: deg, mass: kg}}
"""

PARALLELOGRAM_ROCKER = HEAD.format(name="parallelogram_rocker") + """
points:
  O: [0.0, 0.0]
  Q: [0.1, 0.0]
  A: [0.0, 0.3]
  B: [0.1, 0.3]
ground: [O, Q]
bodies:
  input:   {type: bar, points: [O, A], density: 1.0}
  coupler: {type: bar, points: [A, B], density: 1.0}
  output:  {type: bar, points: [Q, B], density: 1.0}
joints:
  O: {type: revolute, bodies: [ground, input]}
  A: {type: revolute, bodies: [input, coupler]}
  B: {type: revolute, bodies: [coupler, output]}
  Q: {type: revolute, bodies: [ground, output]}
drivers:
  rocker:
    type: rotational
    axle: O
    pin: A
    function: {type: harmonic, mean: 90.0, amplitude: 40.0, omega: 2.0}
loops:
  para: {joints: [O, A, B, Q], input: [O, A], output: [Q, B]}
analysis: {type: kinematic, t_end: 3.14159, dt: 0.001}
"""

PARALLELOGRAM_DISTANCE = HEAD.format(name="parallelogram_distance") + """
points:
  O: [0.0, 0.0]
  Q: [0.1, 0.0]
  A: [0.0, 0.3]
  B: [0.1, 0.3]
  E: [0.0, 0.15]
  D: [0.2, 0.0]
ground: [O, Q, D]
bodies:
  input:   {type: bar, points: [O, A, E], density: 1.0}
  coupler: {type: bar, points: [A, B], density: 1.0}
  output:  {type: bar, points: [Q, B], density: 1.0}
joints:
  O: {type: revolute, bodies: [ground, input]}
  A: {type: revolute, bodies: [input, coupler]}
  B: {type: revolute, bodies: [coupler, output]}
  Q: {type: revolute, bodies: [ground, output]}
drivers:
  push:
    type: distance
    points: [D, E]
    function: {type: harmonic, mean: 0.25, amplitude: 0.04, omega: 2.0}
loops:
  para: {joints: [O, A, B, Q], input: [O, A], output: [Q, B]}
analysis: {type: kinematic, t_end: 3.14159, dt: 0.001}
"""


@pytest.mark.parametrize("text", [PARALLELOGRAM_ROCKER, PARALLELOGRAM_DISTANCE], ids=["rocker", "distance"])
def test_parallelogram_is_2Plsls_and_biological(text):
    res = _run(text, "<parallelogram>")
    _check_contract(res)
    lp = _loop(res, "para")
    assert lp["muller_code"] == "2Plsls"
    assert lp["type"] == "2Plsls"  # rocker-driven: the Muller code
    assert lp["crank_driven"] is False
    assert lp["grashof"]["class"] == "change-point"
    assert lp["transmission"]["linear"] is True and lp["transmission"]["sign"] == "positive"
    assert lp["transmission"]["k"] == pytest.approx(1.0, abs=1e-6)
    assert lp["label"] == "biological"
    rng = lp["ranges"]["base"]
    assert rng["alpha_deg"] == pytest.approx(rng["beta_deg"], abs=1e-6)
    assert rng["alpha_deg"][1] - rng["alpha_deg"][0] < 360.0


def test_distance_driven_parallelogram_reports_its_driver_triangle():
    res = _run(PARALLELOGRAM_DISTANCE, "<parallelogram>")
    assert res["cycle_rank"] == 2 and res["declared_rank"] == 1
    auto = _loop(res, "auto_1")
    assert auto["joints"] == ["O", "E", "D"] and auto["sides"] == ["input", "push", "ground"]
    assert auto["type"] == "3R"  # the driver side changes length: not a rigid triangle
    assert res["settings"]["t_end"] == pytest.approx(math.pi)  # 2π/ω of the harmonic driver


FOOT = (MECH / "fourbar_crank_rocker.yaml").read_text().replace(
    "  B: [0.30417, 0.28428]             # open branch, B above the ground line\n",
    "  B: [0.30417, 0.28428]\n  F: [0.35, 0.05]\n",
).replace(
    "  coupler: {type: bar, points: [A, B], length: 0.35, density: 1.0}",
    "  coupler: {type: triangle, points: [A, B, F], density: 1.0}",
).replace(
    "analysis:",
    "  toe:\n    joints: [A, B, F]\n    input: [A, B]\n    output: [A, F]\n\nanalysis:",
)


def test_rigid_triangle_is_foot():
    assert "toe:" in FOOT and "F: [0.35, 0.05]" in FOOT and "type: triangle" in FOOT
    res = _run(FOOT, "<foot>")
    _check_contract(res)
    lp = _loop(res, "toe")
    assert lp["type"] == "foot"
    assert lp["transmission"]["linear"] is True and lp["transmission"]["k"] == pytest.approx(1.0, abs=1e-6)
    assert lp["label"] == "biological"
    a, b = lp["ranges"]["base"]["alpha_deg"], lp["ranges"]["base"]["beta_deg"]
    assert a[1] - a[0] == pytest.approx(b[1] - b[0], abs=1e-6)
    # the declared four-bar is unchanged by its triangular coupler, and the triangle is no extra loop
    assert _loop(res, "fourbar")["type"] == "crank-rocker"
    assert res["cycle_rank"] == 1 and len(res["loops"]) == 2


FIVE_BAR = HEAD.format(name="five_bar") + """
points:
  O1: [0.0, 0.0]
  O2: [0.3, 0.0]
  A: [0.05, 0.0]
  C: [0.15, 0.25]
  E: [0.3, 0.1]
ground: [O1, O2]
bodies:
  crank1: {type: bar, points: [O1, A], density: 1.0}
  bar_ac: {type: bar, points: [A, C], density: 1.0}
  bar_ce: {type: bar, points: [C, E], density: 1.0}
  crank2: {type: bar, points: [O2, E], density: 1.0}
joints:
  O1: {type: revolute, bodies: [ground, crank1]}
  A:  {type: revolute, bodies: [crank1, bar_ac]}
  C:  {type: revolute, bodies: [bar_ac, bar_ce]}
  E:  {type: revolute, bodies: [bar_ce, crank2]}
  O2: {type: revolute, bodies: [ground, crank2]}
drivers:
  hold:
    type: rotational
    axle: O2
    pin: E
    function: {type: constant, value: 90.0}
  crank:
    type: rotational
    axle: O1
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}
loops:
  five: {joints: [O1, A, C, E, O2], input: [O1, A], output: [E, C]}
analysis: {type: kinematic, t_end: 3.14159, dt: 0.001}
"""


def test_five_bar_is_5R():
    res = _run(FIVE_BAR, "<five>")
    _check_contract(res)
    assert [lp["name"] for lp in res["loops"]] == ["five"]
    lp = _loop(res, "five")
    assert lp["type"] == "5R"
    assert lp["grashof"] is None and lp["muller_code"] is None
    assert lp["ranges"]["base"]["alpha_deg"] == [0.0, 360.0]
    assert lp["transmission"]["sign"] == "reversing" and not lp["transmission"]["linear"]
    assert lp["label"] == "engineering"
    assert res["settings"]["t_end"] == pytest.approx(math.pi)  # the crank's period, not the held one's


COLLINEAR_FIVE = (
    PARALLELOGRAM_ROCKER.replace("  B: [0.1, 0.3]\n", "  B: [0.1, 0.3]\n  M: [0.1, 0.1]\n")
    .replace("output:  {type: bar, points: [Q, B], density: 1.0}",
             "output:  {type: bar, points: [Q, B, M], density: 1.0}")
    .replace("para: {joints: [O, A, B, Q]", "para: {joints: [O, A, B, M, Q, O]")
)


def test_collinear_point_on_a_bar_is_collapsed():
    res = _run(COLLINEAR_FIVE, "<collinear>")
    lp = _loop(res, "para")
    assert lp["joints"] == ["O", "A", "B", "M", "Q", "O"]  # reported as declared
    assert lp["reduced_joints"] == ["O", "A", "B", "Q"] and lp["collapsed"] == ["M"]
    assert lp["type"] == "2Plsls" and lp["label"] == "biological"
    assert res["cycle_rank"] == 1 and len(res["loops"]) == 1  # M on the output bar is no loop


ROCKER_WITH_TAIL = HEAD.format(name="rocker_with_tail") + """
points:
  O1: [0.0, 0.0]
  O2: [0.3, 0.0]
  A: [0.05, 0.0]
  D: [0.3, 0.1]
  C: [0.3, 0.2]
ground: [O1, O2]
bodies:
  crank:  {type: bar, points: [O1, A], density: 1.0}
  link:   {type: bar, points: [A, D], density: 1.0}
  rocker: {type: bar, points: [O2, C, D], density: 1.0}
joints:
  O1: {type: revolute, bodies: [ground, crank]}
  A:  {type: revolute, bodies: [crank, link]}
  D:  {type: revolute, bodies: [link, rocker]}
  O2: {type: revolute, bodies: [ground, rocker]}
drivers:
  crank:
    type: rotational
    axle: O1
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}
loops:
  five: {joints: [O1, A, D, C, O2], input: [O1, A], output: [O2, C]}
analysis: {type: kinematic, t_end: 3.14159, dt: 0.001}
"""


def test_point_on_the_line_beyond_its_neighbour_is_kept():
    # D lies between C and O2 on the rocker, so C (neighbours D and O2) is not between them: the
    # paper's O1-A-D-C-O2 reading, a 5R
    res = _run(ROCKER_WITH_TAIL, "<tail>")
    lp = _loop(res, "five")
    assert lp["reduced_joints"] == ["O1", "A", "D", "C", "O2"] and lp["collapsed"] == []
    assert lp["type"] == "5R" and lp["label"] == "engineering"
    assert any("both loop sides lie on 'rocker'" in n for n in lp["notes"])
    assert res["cycle_rank"] == 1 and len(res["loops"]) == 1  # the declared loop spans the one cycle


THREE_BAR = HEAD.format(name="three_bar") + """
points:
  O1: [0.0, 0.0]
  O2: [0.3, 0.0]
  A: [0.05, 0.0]
  B: [0.3, 0.2]
ground: [O1, O2]
bodies:
  crank:   {type: bar, points: [O1, A], density: 1.0}
  coupler: {type: bar, points: [A, B], density: 1.0}
joints:
  O1: {type: revolute, bodies: [ground, crank]}
  A:  {type: revolute, bodies: [crank, coupler]}
drivers:
  crank:
    type: rotational
    axle: O1
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}
  L:
    type: distance
    points: [O2, B]
    levels: {short: 0.2, long: 0.25}
    level: short
loops:
  three_bar: {joints: [O1, A, B, O2], input: [O1, A], output: [O2, B]}
analysis: {type: kinematic, t_end: 3.14159, dt: 0.001}
"""


@pytest.fixture(scope="module")
def three_bar() -> dict:
    return _run(THREE_BAR, "<three_bar>")


def test_distance_driver_side_per_level(three_bar):
    _check_contract(three_bar)
    assert list(three_bar["levels"]) == ["short", "long"]
    assert three_bar["levels"]["long"]["drivers"] == {"L": pytest.approx(0.25)}
    assert [lp["name"] for lp in three_bar["loops"]] == ["three_bar"]
    lp = _loop(three_bar, "three_bar")
    assert lp["sides"] == ["crank", "coupler", "L", "ground"]
    assert lp["type"] == "crank-rocker" and lp["label"] == "engineering"
    coupler = math.hypot(0.25, 0.2)
    for level, length in (("short", 0.2), ("long", 0.25)):
        info = lp["by_level"][level]
        assert info["lengths"]["output"] == pytest.approx(length, abs=1e-9)
        closed = classify_fourbar(0.3, 0.05, length, coupler)
        assert info["grashof"]["class"] == closed["grashof"]["class"] == "crank-rocker"
        assert info["grashof"]["T"] == pytest.approx(closed["grashof"]["T"], abs=1e-9)
        expect = closed["ranges"]["cycle"]["beta_deg"]
        assert lp["ranges"][level]["beta_deg"] == pytest.approx(expect, abs=0.05)
        assert info["transmission"]["linear"] is False
    # the reference level is the driver's default level
    assert lp["lengths"]["output"] == pytest.approx(0.2, abs=1e-9)
    lo = min(lp["by_level"][lv]["transmission_angle_deg"][0] for lv in ("short", "long"))
    assert lp["transmission_angle_deg"][0] == pytest.approx(lo)


def test_levels_argument_picks_levels():
    res = _run(THREE_BAR, "<three_bar>", levels={"L": ["long"]})
    assert list(res["levels"]) == ["long"]
    assert list(_loop(res, "three_bar")["ranges"]) == ["long"]
    with pytest.raises(SpecError, match="neither a number nor a level"):
        _run(THREE_BAR, "<three_bar>", levels={"L": ["huge"]})
    with pytest.raises(SpecError, match="no driver named"):
        _run(THREE_BAR, "<three_bar>", levels={"L4": ["min"]})
    with pytest.raises(SpecError, match="levels apply to distance drivers"):
        _run(THREE_BAR, "<three_bar>", levels={"crank": ["0"]})


def test_undriven_mechanism_is_a_model_error():
    text = THREE_BAR.replace("  crank:\n    type: rotational\n    axle: O1\n    pin: A\n"
                             "    function: {type: linear, value: 0.0, rate: 114.59155902616465}\n", "")
    assert "rotational" not in text
    with pytest.raises(ModelError, match="every degree of freedom needs a driver; 1 remains"):
        _run(text, "<undriven>")


# ------------------------------------------------------------------------------------ bare four-bar

CLASS_CASES = {  # (g, a, b, h) = ground, input, output, coupler
    "crank-rocker": (4.0, 1.0, 3.0, 3.5),
    "double crank": (1.0, 3.0, 3.5, 4.0),
    "rocker-crank": (4.0, 3.0, 1.0, 3.5),
    "Grashof double rocker": (4.0, 3.0, 3.5, 1.0),
    "non-Grashof 0-0 rocker": (3.0, 6.0, 4.0, 3.5),
    "non-Grashof π-π rocker": (3.5, 4.0, 6.0, 3.0),
    "non-Grashof π-0 rocker": (3.0, 3.5, 4.0, 6.0),
    "non-Grashof 0-π rocker": (6.0, 3.0, 3.5, 4.0),
}


@pytest.mark.parametrize("cls", list(CLASS_CASES))
def test_bare_fourbar_every_class(cls):
    res = classify_bare_fourbar(*CLASS_CASES[cls])
    json.dumps(res, allow_nan=False)
    (lp,) = res["loops"]
    assert lp["grashof"]["class"] == cls
    turns = cls in ("crank-rocker", "double crank")
    assert lp["grashof"]["input_full_turn"] is turns
    assert lp["type"] == (cls if turns else lp["muller_code"])
    assert (lp["ranges"] is None) is (not turns)
    assert lp["label"] == "engineering"
    assert MULLER_NOTE in res["notes"]


def test_bare_fourbar_change_points():
    (para,) = classify_bare_fourbar(0.1, 0.3, 0.3, 0.1)["loops"]
    assert para["grashof"]["class"] == "change-point" and para["muller_code"] == "2Plsls"
    assert para["label"] == "biological"
    (kite,) = classify_bare_fourbar(1.0, 1.0, 2.0, 2.0)["loops"]
    assert kite["grashof"]["class"] == "change-point" and kite["muller_code"] == "2Dslls"
    # eps_fraction 0 makes a near-change-point a proper class
    (near,) = classify_bare_fourbar(0.1, 0.3, 0.3, 0.1001, eps_fraction=0.0)["loops"]
    assert near["grashof"]["class"] != "change-point"
    with pytest.raises(SpecError, match="no mobile closed assembly"):
        classify_bare_fourbar(1.0, 1.0, 1.0, 5.0)
    with pytest.raises(SpecError, match="positive"):
        classify_bare_fourbar(1.0, -1.0, 1.0, 1.0)


# ------------------------------------------------------------------------------------ the horse leg

HORSE = MECH / "horse_leg.yaml"
TABLE_2 = {  # name: (type, label)
    "three_bar": ("crank-rocker", "engineering"),
    "parallelogram_1": ("2Plsls", "biological"),
    "five_bar": ("5R", "engineering"),
    "parallelogram_2": ("2Plsls", "biological"),
    "foot": ("foot", "biological"),
}


def test_horse_leg_table_2():  # the flagship file must exist: a missing one fails here, loudly
    res = classify_mechanism(HORSE.read_text(), str(HORSE), levels={"L3": ["min", "max"]}, dt=DT)
    _check_contract(res)
    declared = [lp for lp in res["loops"] if lp["source"] == "declared"]
    assert [lp["name"] for lp in declared] == list(TABLE_2)
    for lp in declared:
        assert (lp["type"], lp["label"]) == TABLE_2[lp["name"]], lp["name"]
        assert lp["transmission"]["linear"] is (lp["label"] == "biological")
    for name in ("three_bar", "five_bar"):  # crank-driven rows: α turns fully at both lengths
        for level in ("min", "max"):
            assert _loop(res, name)["ranges"][level]["alpha_deg"] == [0.0, 360.0]


def test_loop_visiting_a_joint_twice_is_reported_not_classified():
    text = (MECH / "fourbar_crank_rocker.yaml").read_text().replace(
        "joints: [O, A, B, Q]", "joints: [O, A, O, Q]")
    lp = _loop(_run(text, "<twice>"), "fourbar")
    assert lp["type"] is None and any("twice" in n for n in lp["notes"])
