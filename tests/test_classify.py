"""Tests of horseleg_cli.classification.fourbar: Grashof classes, transmission angle, toggles, Muller-style
codes, ranges, transmission sign and linearity, the closed-form four-bar, angle series."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from horseleg_cli.classification.fourbar import (
    CHANGE_POINT,
    GRASHOF_CLASSES,
    MULLER_NOTE,
    angle_series,
    classify_fourbar,
    fourbar_circuit,
    fourbar_positions,
    grashof,
    input_arcs,
    loop_lengths,
    muller_code,
    reduce_collinear,
    toggle_angles,
    transmission,
    transmission_angle_range,
    unwrapped_range_deg,
)

# (g, a, b, h) = ground, input, output, coupler
CLASS_CASES = {
    "crank-rocker": (4.0, 1.0, 3.0, 3.5),
    "double crank": (1.0, 3.0, 3.5, 4.0),
    "rocker-crank": (4.0, 3.0, 1.0, 3.5),
    "Grashof double rocker": (4.0, 3.0, 3.5, 1.0),
    "non-Grashof 0-0 rocker": (3.0, 6.0, 4.0, 3.5),
    "non-Grashof π-π rocker": (3.5, 4.0, 6.0, 3.0),
    "non-Grashof π-0 rocker": (3.0, 3.5, 4.0, 6.0),
    "non-Grashof 0-π rocker": (6.0, 3.0, 3.5, 4.0),
}
EXPECTED_SIGNS = {v: k for k, v in GRASHOF_CLASSES.items()}


# ---------------------------------------------------------------- independent geometry for checks


def _input_feasible(g, a, b, h, th2):
    """Brute force: does the input angle th2 admit an assembly? (distance A–Q vs b, h)"""
    d = np.hypot(g - a * np.cos(th2), -a * np.sin(th2))
    return (d >= abs(b - h) - 1e-12) & (d <= b + h + 1e-12)


def _output_feasible(g, a, b, h, th4):
    d = np.hypot(g + b * np.cos(th4), b * np.sin(th4))
    return (d >= abs(a - h) - 1e-12) & (d <= a + h + 1e-12)


def _circle_points(c1, r1, c2, r2):
    """Both intersections of two circles (midpoint-and-perpendicular formula); NaN where none."""
    dvec = c2 - c1
    d = np.hypot(dvec[:, 0], dvec[:, 1])
    x = (d * d + r1 * r1 - r2 * r2) / (2 * d)
    y = np.sqrt(r1 * r1 - x * x)
    ex = dvec / d[:, None]
    ey = np.column_stack([-ex[:, 1], ex[:, 0]])
    base = c1 + x[:, None] * ex
    return base + y[:, None] * ey, base - y[:, None] * ey


def _valid(lengths, margin=1e-6):
    s = sum(lengths)
    return max(lengths) < (s - max(lengths)) * (1 - margin)


lengths_st = st.tuples(*[st.floats(0.1, 10.0, allow_nan=False, allow_infinity=False)] * 4).filter(_valid)


# ---------------------------------------------------------------- Grashof


@pytest.mark.parametrize("name", list(CLASS_CASES))
def test_every_grashof_class_from_constructed_lengths(name):
    g, a, b, h = CLASS_CASES[name]
    r = grashof(g, a, b, h)
    assert r.class_name == name
    assert tuple(int(np.sign(t)) for t in r.T) == EXPECTED_SIGNS[name]
    assert r.T == pytest.approx((g + h - a - b, b + g - a - h, b + h - a - g))
    assert r.zero_T == ()
    assert not r.change_point
    assert r.is_grashof == (not name.startswith("non-Grashof"))
    assert r.to_dict() == {"class": name, "T": list(r.T), "input_full_turn": r.input_full_turn}


def test_grashof_T_values_by_hand():
    assert grashof(4, 1, 3, 3.5).T == (3.5, 2.5, 1.5)
    assert grashof(4, 1, 3, 3.5).eps == pytest.approx(0.115)


@pytest.mark.parametrize("name", list(CLASS_CASES))
def test_class_semantics_by_brute_force(name):
    """Full-turn flags and the 0/π names agree with where the input and output can actually be."""
    g, a, b, h = CLASS_CASES[name]
    r = grashof(g, a, b, h)
    grid = np.linspace(-math.pi, math.pi, 20001)
    assert r.input_full_turn == bool(np.all(_input_feasible(g, a, b, h, grid)))
    assert r.output_full_turn == bool(np.all(_output_feasible(g, a, b, h, grid)))
    expected_turns = {"crank-rocker": (True, False), "double crank": (True, True),
                      "rocker-crank": (False, True), "Grashof double rocker": (False, False)}
    if name in expected_turns:
        assert (r.input_full_turn, r.output_full_turn) == expected_turns[name]
    else:  # "non-Grashof X-Y rocker": input rocks through X, output through Y (θ₄ from +x at Q)
        x, y = name.split()[1].split("-")
        ang = {"0": 0.0, "π": math.pi}
        other = {"0": math.pi, "π": 0.0}
        assert _input_feasible(g, a, b, h, ang[x]) and not _input_feasible(g, a, b, h, other[x])
        assert _output_feasible(g, a, b, h, ang[y]) and not _output_feasible(g, a, b, h, other[y])


@pytest.mark.parametrize(
    "lengths, zeros, full_turn",
    [
        ((3.0, 1.0, 1.0, 3.0), ("T2", "T3"), True),  # parallelogram, long ground and coupler
        ((1.0, 3.0, 3.0, 1.0), ("T2", "T3"), True),  # parallelogram, short ground
        ((2.0, 2.0, 3.0, 3.0), ("T1", "T2"), True),  # kite, ground = input short
        ((3.0, 3.0, 2.0, 2.0), ("T1", "T2"), False),  # kite, ground = input long
        ((3.0, 2.0, 3.0, 2.0), ("T1", "T3"), True),  # kite, ground = output, input = coupler
        ((2.0, 2.0, 2.0, 2.0), ("T1", "T2", "T3"), True),  # rhombus
        ((2.0, 3.0, 4.0, 5.0), ("T1",), True),  # s + l = p + q, no special shape
        ((2.0, 3.0, 4.0, 1.0), ("T3",), False),
    ],
)
def test_change_point_cases(lengths, zeros, full_turn):
    r = grashof(*lengths)
    assert r.class_name == CHANGE_POINT
    assert r.change_point
    assert r.zero_T == zeros
    assert r.input_full_turn is full_turn
    grid = np.linspace(-math.pi, math.pi, 20001)
    assert full_turn == bool(np.all(_input_feasible(*lengths, grid)))
    assert r.is_grashof


def test_eps_decides_change_point():
    near = (4.0, 1.0, 3.0, 2.05)  # T1 = 2.05, T2 = 3.95, T3 = 0.05; perimeter 10.05
    assert grashof(*near).class_name == CHANGE_POINT
    assert grashof(*near).zero_T == ("T3",)
    assert grashof(*near, eps=0.01).class_name == "crank-rocker"
    assert grashof(4.0, 1.0, 3.0, 2.2).class_name == "crank-rocker"  # T3 = 0.2 > 1 % of 10.2


@pytest.mark.parametrize("bad", [(0, 1, 1, 1), (-1, 2, 2, 2), (math.nan, 1, 1, 1), (1, 1, math.inf, 1)])
def test_bad_lengths_raise(bad):
    with pytest.raises(ValueError, match="positive and finite"):
        grashof(*bad)


@pytest.mark.parametrize("bad", [(1, 1, 1, 5), (1, 1, 1, 3), (6, 1, 2, 3)])
def test_no_assembly_raises(bad):
    with pytest.raises(ValueError, match="no mobile closed assembly"):
        grashof(*bad)
    with pytest.raises(ValueError, match="no mobile closed assembly"):
        muller_code(*bad)


# ---------------------------------------------------------------- Muller-style code


@pytest.mark.parametrize(
    "bars, crossed, code",
    [
        ((3.0, 1.0, 3.0, 1.0), False, "2Plsls"),  # paper: a, c the long sides
        ((1.0, 3.0, 1.0, 3.0), False, "2Pslsl"),
        ((3.0, 1.0, 3.0, 1.0), True, "2Alsls"),
        ((2.0, 2.0, 2.0, 2.0), False, "2Rllll"),  # tie rule: all long
        ((2.0, 2.0, 2.0, 2.0), True, "2Rllll"),
        ((3.0, 3.0, 1.0, 1.0), False, "2Dllss"),
        ((1.0, 3.0, 3.0, 1.0), False, "2Dslls"),
        ((1.0, 2.5, 3.0, 3.5), False, "1ssll"),
        ((1.0, 3.0, 2.5, 3.5), True, "1slsl"),  # crossed only matters for parallelograms
        ((3.0, 3.5, 4.0, 6.0), False, "3ssll"),
        ((3.0, 3.0, 3.0, 1.0), False, "1llls"),  # three tied long bars all read l
    ],
)
def test_muller_codes(bars, crossed, code):
    assert muller_code(*bars, crossed=crossed) == code


def test_muller_eps():
    assert muller_code(3.0, 1.0, 3.02, 1.0) == "2Plsls"  # within 1 % of 8.02
    assert muller_code(3.0, 1.0, 3.02, 1.0, eps=0.001) == "3lsls"
    assert "reconstruction" in MULLER_NOTE and "Muller (1996)" in MULLER_NOTE


def test_parallelogram_fourbar_entry_is_2Plsls_biological():
    # loop O-A-B-Q: bars input a, coupler h, output b, ground g -> a, b long
    d = classify_fourbar(1.0, 3.0, 3.0, 1.0, crank_driven=False)
    assert d["muller_code"] == "2Plsls"
    assert d["type"] == "2Plsls"
    assert d["label"] == "biological"
    assert d["transmission"]["linear"] and d["transmission"]["sign"] == "positive"
    assert d["transmission"]["k"] == pytest.approx(1.0, abs=1e-9)
    assert d["muller_note"] == MULLER_NOTE


# ---------------------------------------------------------------- transmission angle and toggles


def _brute_mu(g, a, b, h, n=200001):
    th2 = np.linspace(-math.pi, math.pi, n)  # contains 0 and ±π exactly
    A = a * np.column_stack([np.cos(th2), np.sin(th2)])
    Q = np.tile([g, 0.0], (n, 1))
    ok = _input_feasible(g, a, b, h, th2)
    B1, _ = _circle_points(A[ok], h, Q[ok], b)
    u, v = A[ok] - B1, Q[ok] - B1
    cosmu = np.sum(u * v, axis=1) / (np.hypot(u[:, 0], u[:, 1]) * np.hypot(v[:, 0], v[:, 1]))
    mu = np.degrees(np.arccos(np.clip(cosmu, -1, 1)))
    return float(np.nanmin(mu)), float(np.nanmax(mu))


@pytest.mark.parametrize("name", list(CLASS_CASES))
def test_transmission_angle_against_brute_force(name):
    L = CLASS_CASES[name]
    lo, hi = transmission_angle_range(*L)
    blo, bhi = _brute_mu(*L)
    # full turn: extremes at θ₂ = 0, π (on the grid); else at μ = 0/180°, sampled to ~0.6°
    tol = 1e-6 if grashof(*L).input_full_turn else 1.0
    assert lo == pytest.approx(blo, abs=tol)
    assert hi == pytest.approx(bhi, abs=tol)


def test_transmission_angle_known_value():
    lo, hi = transmission_angle_range(4, 1, 3, 3.5)
    assert lo == pytest.approx(math.degrees(math.acos((3.5**2 + 9 - 9) / 21)))
    assert hi == pytest.approx(math.degrees(math.acos((3.5**2 + 9 - 25) / 21)))
    assert transmission_angle_range(4, 3, 3.5, 1) == (0.0, 180.0)


@pytest.mark.parametrize("name", list(CLASS_CASES))
def test_toggle_angles_mu(name):
    g, a, b, h = CLASS_CASES[name]
    tog = toggle_angles(g, a, b, h)
    for deg, target in [(x, abs(h - b)) for x in tog.mu_0_deg] + [(x, h + b) for x in tog.mu_180_deg]:
        t = math.radians(deg)
        assert math.hypot(g - a * math.cos(t), a * math.sin(t)) == pytest.approx(target, abs=1e-9)
        assert 0.0 <= deg < 360.0
    # a fully turning input has no μ toggles; the input arcs end exactly at them
    if grashof(g, a, b, h).input_full_turn:
        assert tog.input_limits_deg == ()
    else:
        ends = sorted({round(math.degrees(x) % 360.0, 6) for arc in input_arcs(g, a, b, h) for x in arc})
        assert ends == sorted({round(x, 6) for x in tog.input_limits_deg})


@pytest.mark.parametrize("branch", [1, -1])
@pytest.mark.parametrize("name", list(CLASS_CASES))
def test_toggle_angles_coupler_input_collinear(name, branch):
    g, a, b, h = CLASS_CASES[name]
    tog = toggle_angles(g, a, b, h, branch=branch)
    for deg, r in [(x, a + h) for x in tog.extended_deg] + [(x, a - h) for x in tog.folded_deg]:
        pose = fourbar_positions(g, a, b, h, math.radians(deg), branch=branch)
        u = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
        np.testing.assert_allclose(pose.B[0], r * u, atol=1e-6)


def test_crank_rocker_extremes_at_coupler_input_toggles():
    g, a, b, h = CLASS_CASES["crank-rocker"]
    tog = toggle_angles(g, a, b, h)
    assert len(tog.extended_deg) == 1 and len(tog.folded_deg) == 1
    th2 = np.linspace(0.0, 2 * math.pi, 36001)
    beta = np.degrees(fourbar_circuit(g, a, b, h, th2).theta4)
    t_ext = math.degrees(th2[np.argmin(beta)])  # stretched: B farthest from O, rocker at its low end
    t_fold = math.degrees(th2[np.argmax(beta)])
    assert t_ext == pytest.approx(tog.extended_deg[0], abs=0.02)
    assert t_fold == pytest.approx(tog.folded_deg[0], abs=0.02)
    assert tog.input_limits_deg == ()


# ---------------------------------------------------------------- ranges


def test_unwrapped_range_across_zero():
    """A range's middle lies in [0, 360): one across 0 reads (-10, 10), as the loops figure draws it."""
    deg = np.concatenate([np.linspace(350, 359.5, 20), np.linspace(0, 10, 21)])
    assert unwrapped_range_deg(np.radians(deg)) == pytest.approx((-10.0, 10.0))
    assert unwrapped_range_deg(np.radians(np.linspace(-10, 10, 41))) == pytest.approx((-10.0, 10.0))
    assert unwrapped_range_deg(np.radians(np.linspace(300, 380, 41))) == pytest.approx((300.0, 380.0))


def test_unwrapped_range_plain_and_shifted():
    assert unwrapped_range_deg(np.radians([30, 45, 60, 40])) == pytest.approx((30.0, 60.0))
    assert unwrapped_range_deg(np.radians([30, 60]) + 4 * math.pi) == pytest.approx((30.0, 60.0))
    assert unwrapped_range_deg(np.radians([-100, -80])) == pytest.approx((260.0, 280.0))
    assert unwrapped_range_deg(np.radians([359.5, 365.0])) == pytest.approx((-0.5, 5.0))
    lo, hi = unwrapped_range_deg(np.radians([0.0, 30.0]))
    assert lo == 0.0 and hi == pytest.approx(30.0)


def test_unwrapped_range_full_turn():
    assert unwrapped_range_deg(np.linspace(0, 2 * math.pi, 361)) == (0.0, 360.0)
    assert unwrapped_range_deg(np.linspace(0, 2 * math.pi, 360, endpoint=False) + 1.0) == (0.0, 360.0)
    assert unwrapped_range_deg(-np.linspace(0, 2 * math.pi, 100)) == (0.0, 360.0)
    assert unwrapped_range_deg(np.linspace(0, 4 * math.pi, 721)) == (0.0, 720.0)
    lo, hi = unwrapped_range_deg(np.radians(np.linspace(0, 300, 301)))  # not a turn
    assert (lo, hi) == pytest.approx((0.0, 300.0))


@pytest.mark.parametrize("bad", [[], [0.0, math.nan]])
def test_unwrapped_range_bad(bad):
    with pytest.raises(ValueError):
        unwrapped_range_deg(bad)


# ---------------------------------------------------------------- transmission sign and linearity


def test_transmission_linear_positive_rocker():
    t = np.linspace(0, 2 * math.pi, 2001)
    alpha = np.radians(96.3 + 44.7 * np.sin(t))  # 51.6°–141° like parallelogram 1
    beta = 0.98 * alpha - 0.01 + 0.002 * np.sin(alpha) ** 2
    r = transmission(alpha, beta)
    assert r.sign == "positive"
    assert r.linear and r.linearity_index < 0.02
    assert 0.96 <= r.k <= 1.0
    assert r.to_dict() == {"sign": "positive", "linear": True, "linearity_index": r.linearity_index,
                           "k": r.k}


def test_transmission_negative():
    t = np.linspace(0, 2 * math.pi, 2001)
    alpha = 1.0 + 0.5 * np.sin(t)
    r = transmission(alpha, 2.0 - 0.7 * alpha)
    assert r.sign == "negative"
    assert r.linear
    assert r.k == pytest.approx(-0.7)
    assert r.linearity_index == pytest.approx(0.0, abs=1e-12)


def test_transmission_crank_driven_is_reversing_and_nonlinear():
    alpha = np.linspace(0, 2 * math.pi, 3601)
    beta = np.radians(109 + 15 * np.sin(alpha + 0.3))  # a rocker over a crank turn
    r = transmission(alpha, beta)
    assert r.sign == "reversing"
    assert not r.linear and r.linearity_index > 0.3


def test_transmission_linearity_index_value_and_threshold():
    x = np.linspace(0.0, 1.0, 1001)
    y = x**2
    k, c = np.polyfit(x, y, 1)
    expected = np.max(np.abs(y - (k * x + c))) / 1.0
    r = transmission(x, y)
    assert r.linearity_index == pytest.approx(expected, rel=1e-9)
    assert r.k == pytest.approx(k) and r.c == pytest.approx(c)
    assert not r.linear
    assert transmission(x, y, linear_threshold=0.2).linear


def test_transmission_rate_floor_excludes_turning_points():
    t = np.linspace(0, 2 * math.pi, 4001)
    alpha = np.sin(t)
    beta = alpha + 0.004 * t  # tiny drift: dβ/dα < 0 only where the input nearly stops
    assert transmission(alpha, beta).sign == "positive"
    assert transmission(alpha, beta, alpha_rate=np.cos(t)).sign == "positive"
    assert transmission(alpha, beta, rate_floor=0.0).sign == "reversing"


def test_transmission_errors():
    with pytest.raises(ValueError, match="does not move"):
        transmission(np.ones(10), np.arange(10.0))
    with pytest.raises(ValueError, match="different lengths"):
        transmission(np.arange(3.0), np.arange(4.0))


def test_transmission_rigid_triangle_is_linear_positive():
    t = np.linspace(0, 2 * math.pi, 1001)
    alpha = np.radians(138.5 + 31.1 * np.sin(t))  # foot row
    r = transmission(alpha, alpha - np.radians(100.4))
    assert r.sign == "positive" and r.linear and r.k == pytest.approx(1.0)


# ---------------------------------------------------------------- closed-form four-bar


def _closure(pose, g, a, b, h):
    z = (a * np.exp(1j * pose.theta2) + h * np.exp(1j * pose.theta3) - b * np.exp(1j * pose.theta4) - g)
    return np.abs(z)


@settings(max_examples=60, deadline=None)
@given(lengths_st, st.sampled_from([1, -1]))
def test_closed_form_satisfies_loop_closure(lengths, branch):
    g, a, b, h = lengths
    arcs = input_arcs(g, a, b, h)
    # interior samples: an arc's end is a toggle, where θ₂ itself is only known to round-off
    th2 = np.concatenate([np.linspace(lo, hi, 52)[1:-1] for lo, hi in arcs])
    pose = fourbar_positions(g, a, b, h, th2, branch=branch)
    assert np.all(pose.feasible)
    assert np.max(_closure(pose, g, a, b, h)) < 1e-12
    np.testing.assert_allclose(np.hypot(*(pose.B - pose.A).T), h, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.hypot(*(pose.B - pose.Q).T), b, rtol=0, atol=1e-12)
    mid = np.abs(np.sin(pose.mu)) > 1e-3  # off the toggles, B is on the branch's side of A→Q
    assert np.all(pose.side[mid] == branch)


def test_branches_are_mirror_images_in_line_AQ():
    g, a, b, h = CLASS_CASES["crank-rocker"]
    th2 = np.linspace(0, 2 * math.pi, 73)
    p, m = fourbar_positions(g, a, b, h, th2, branch=1), fourbar_positions(g, a, b, h, th2, branch=-1)
    np.testing.assert_allclose(p.mu, m.mu, atol=1e-12)
    # reflect B+ in the line A–Q
    e = (p.Q - p.A) / np.hypot(*(p.Q - p.A).T)[:, None]
    r = p.B - p.A
    refl = p.A + 2 * np.sum(r * e, axis=1)[:, None] * e - r
    np.testing.assert_allclose(refl, m.B, atol=1e-12)
    assert fourbar_positions(g, a, b, h, math.pi / 2).B[0, 1] > 0  # open: B above the ground


def test_infeasible_samples():
    g, a, b, h = CLASS_CASES["Grashof double rocker"]
    pose = fourbar_positions(g, a, b, h, [0.0, math.radians(60)])
    assert pose.feasible.tolist() == [False, True]
    assert np.all(np.isnan(pose.B[0]))
    with pytest.raises(ValueError, match="admit no assembly"):
        fourbar_circuit(g, a, b, h, [0.0, math.radians(60)])
    with pytest.raises(ValueError, match="branch"):
        fourbar_positions(g, a, b, h, 1.0, branch=0)


def test_circuit_keeps_parallelogram_through_change_points():
    g, a, b, h = 3.0, 1.0, 1.0, 3.0
    th2 = np.linspace(0, 2 * math.pi, 721)
    pose = fourbar_circuit(g, a, b, h, th2)
    np.testing.assert_allclose(pose.B, pose.A + pose.Q, atol=1e-9)  # B = A + Q: non-crossed
    fixed = fourbar_positions(g, a, b, h, th2)
    lower = (th2 > math.pi + 0.1) & (th2 < 2 * math.pi - 0.1)
    assert np.all(np.hypot(*(fixed.B - (fixed.A + fixed.Q))[lower].T) > 1e-3)  # fixed side: crossed
    assert np.max(_closure(pose, g, a, b, h)) < 1e-12


def test_circuit_kite_swaps_solutions():
    g, a, b, h = 2.0, 2.0, 3.0, 3.0  # the output turns half as fast as the input
    th2 = np.linspace(0, 2 * math.pi, 3601)
    pose = fourbar_circuit(g, a, b, h, th2)
    beta = np.degrees(np.unwrap(pose.theta4))
    assert beta[-1] - beta[0] == pytest.approx(180.0, abs=1e-3)
    assert np.max(_closure(pose, g, a, b, h)[1:-1]) < 1e-12


def test_equals_fixed_side_away_from_change_points():
    for name in ("crank-rocker", "double crank"):
        L = CLASS_CASES[name]
        th2 = np.linspace(0, 2 * math.pi, 361)
        np.testing.assert_allclose(fourbar_circuit(*L, th2).B, fourbar_positions(*L, th2).B, atol=1e-14)


# ---------------------------------------------------------------- angle series, loops


def test_angle_series_two_points_unwrapped():
    t = np.linspace(0, 4 * math.pi, 401)
    pts = {"O": np.array([1.0, 2.0]), "P": np.column_stack([1 + np.cos(t), 2 + np.sin(t)])}
    np.testing.assert_allclose(angle_series(pts, ["O", "P"]), t, atol=1e-12)
    np.testing.assert_allclose(angle_series(pts, ["P", "O"]), t + math.pi, atol=1e-12)


def test_angle_series_three_points_convention():
    pts = {"P": np.array([[1.0, 0.0]] * 3), "Q": np.zeros((3, 2)),
           "R": np.array([[0.0, 1.0], [-1.0, -0.0], [0.0, -1.0]])}
    ang = angle_series(pts, ["P", "Q", "R"])
    np.testing.assert_allclose(ang, [math.pi / 2, math.pi, 3 * math.pi / 2])  # unwrapped over time
    # straight angle with signed zeros that make atan2 return −π: reads +π
    flat = {"P": np.array([[1.0, -0.0]]), "Q": np.zeros((1, 2)), "R": np.array([[-1.0, -0.0]])}
    assert math.atan2(1.0 * -0.0 - (-0.0) * -1.0, -1.0) == -math.pi
    assert angle_series(flat, ["P", "Q", "R"])[0] == math.pi
    rev = angle_series({k: v[:1] for k, v in pts.items()}, ["R", "Q", "P"])
    assert rev[0] == pytest.approx(-math.pi / 2)


def test_angle_series_errors():
    pts = {"A": np.zeros((3, 2)), "B": np.ones((3, 2)), "C": np.ones((4, 2))}
    with pytest.raises(ValueError, match="unknown point"):
        angle_series(pts, ["A", "Z"])
    with pytest.raises(ValueError, match="coincide"):
        angle_series({"A": np.zeros((2, 2)), "B": np.zeros((2, 2))}, ["A", "B"])
    with pytest.raises(ValueError, match="different numbers"):
        angle_series(pts, ["A", "C"])
    with pytest.raises(ValueError):
        angle_series(pts, ["A"])


def test_angle_series_matches_fourbar_angles():
    g, a, b, h = CLASS_CASES["crank-rocker"]
    th2 = np.linspace(0, 2 * math.pi, 181)
    pose = fourbar_circuit(g, a, b, h, th2)
    pts = pose.points()
    np.testing.assert_allclose(angle_series(pts, ["O", "A"]), th2, atol=1e-12)
    np.testing.assert_allclose(angle_series(pts, ["Q", "B"]), pose.theta4, atol=1e-12)
    # [O, Q, B]: angle at Q from Q→O (−x) to Q→B
    np.testing.assert_allclose(angle_series(pts, ["O", "Q", "B"]), pose.theta4 - math.pi, atol=1e-12)


def test_loop_lengths_and_collinear_reduction():
    t = np.linspace(0, 1, 11)
    # parallelogram O2-F-E-C with D on C–O2 at its midpoint, moving
    O2 = np.zeros((11, 2))
    F = 3 * np.column_stack([np.cos(1 + t), np.sin(1 + t)])
    C = np.column_stack([np.cos(-0.2 * t), np.sin(-0.2 * t)])
    E = F + C
    D = 0.5 * C
    pts = {"O2": O2, "F": F, "E": E, "C": C, "D": D}
    joints = ["O2", "F", "E", "C", "D", "O2"]
    assert loop_lengths(pts, joints, index=3) == pytest.approx([3.0, 1.0, 3.0, 0.5, 0.5])
    assert reduce_collinear(pts, joints) == ["O2", "F", "E", "C"]
    pts["D"] = D + np.column_stack([np.zeros(11), 0.3 * t])  # collinear only at t = 0
    assert reduce_collinear(pts, joints) == ["O2", "F", "E", "C", "D"]
    with pytest.raises(ValueError, match="index"):
        loop_lengths(pts, joints)
    sq = {"A": np.array([0.0, 0.0]), "B": np.array([1.0, 0.0]), "C": np.array([1.0, 1.0]),
          "D": np.array([0.0, 1.0])}
    assert loop_lengths(sq, ["A", "B", "C", "D"]) == pytest.approx([1, 1, 1, 1])


# ---------------------------------------------------------------- classify_fourbar entries

CONTRACT_KEYS = {"name", "joints", "type", "label", "grashof", "muller_code", "transmission", "ranges",
                 "transmission_angle_deg"}


def test_classify_fourbar_crank_rocker_entry():
    d = classify_fourbar(*CLASS_CASES["crank-rocker"])
    assert CONTRACT_KEYS <= set(d)
    json.dumps(d, allow_nan=False)
    assert d["type"] == "crank-rocker" and d["label"] == "engineering"
    assert set(d["grashof"]) == {"class", "T", "input_full_turn"}
    assert set(d["transmission"]) == {"sign", "linear", "linearity_index", "k"}
    assert d["transmission"]["sign"] == "reversing" and not d["transmission"]["linear"]
    rng = d["ranges"]["cycle"]
    assert rng["alpha_deg"] == [0.0, 360.0]
    tog = toggle_angles(*CLASS_CASES["crank-rocker"])
    th_ext, th_fold = math.radians(tog.extended_deg[0]), math.radians(tog.folded_deg[0])
    b_ext = math.degrees(fourbar_positions(*CLASS_CASES["crank-rocker"], th_ext).theta4[0])
    b_fold = math.degrees(fourbar_positions(*CLASS_CASES["crank-rocker"], th_fold).theta4[0])
    assert rng["beta_deg"] == pytest.approx([b_ext, b_fold], abs=1e-3)
    assert d["transmission_angle_deg"] == pytest.approx(list(transmission_angle_range(4, 1, 3, 3.5)))


def test_classify_fourbar_rocker_input_has_no_ranges():
    d = classify_fourbar(*CLASS_CASES["non-Grashof 0-0 rocker"])
    assert CONTRACT_KEYS <= set(d)
    assert d["ranges"] is None
    assert d["type"] == d["muller_code"] and d["muller_code"].startswith("3")
    json.dumps(d, allow_nan=False)


def test_classify_fourbar_near_change_point_within_eps():
    d = classify_fourbar(3.0, 1.01, 1.0, 3.0)  # T2 = T3 = −0.01: not quite turning, but within ε
    assert d["grashof"]["class"] == CHANGE_POINT and d["grashof"]["input_full_turn"]
    assert d["ranges"]["cycle"]["alpha_deg"] == [0.0, 360.0]
    assert d["muller_code"] == "2Pslsl"


def test_paper_three_bar_reproduces_table2_rocker_ranges():
    """Our reading of the paper's Table 2: crank 0.0246, coupler 0.1627, L3 0.095 / 0.165 m, O1→O2 ground. With the
    absolute angle of O2→B from +x the rocker spans 94–124° and 96–114°, on branch −1 here."""
    g = math.hypot(0.12, 0.15)
    ground_dir = math.degrees(math.atan2(-0.15, -0.12))
    for l3, target in [(0.095, (94, 124)), (0.165, (96, 114))]:
        d = classify_fourbar(g, 0.0246, l3, 0.1627, branch=-1)
        assert d["type"] == "crank-rocker" and d["label"] == "engineering"
        lo, hi = d["ranges"]["cycle"]["beta_deg"]
        assert ((lo + ground_dir) % 360, (hi + ground_dir) % 360) == pytest.approx(target, abs=0.5)


# ---------------------------------------------------------------- scale invariance


def _signature(L, eps=None):
    r = grashof(*L, eps=eps)
    g, a, b, h = L
    return (r.class_name, r.zero_T, r.input_full_turn, r.output_full_turn,
            muller_code(a, h, b, g, eps=None if eps is None else eps))


@settings(max_examples=150, deadline=None)
@given(lengths_st, st.integers(-20, 20))
def test_classification_invariant_under_power_of_two_scaling(L, k):
    s = 2.0**k  # exact in floating point: ties stay ties
    scaled = tuple(s * x for x in L)
    assert _signature(scaled) == _signature(L)
    assert transmission_angle_range(*scaled) == pytest.approx(transmission_angle_range(*L), abs=1e-9)


@settings(max_examples=150, deadline=None)
@given(lengths_st, st.floats(1e-3, 1e3))
def test_classification_invariant_under_any_scaling(L, s):
    g, a, b, h = L
    e = 0.01 * sum(L)
    srt = sorted(L)
    margins = [abs(t) - e for t in (g + h - a - b, b + g - a - h, b + h - a - g)]
    margins += [abs(srt[0] + srt[3] - srt[1] - srt[2]) - e]
    margins += [abs(abs(x - y) - e) for x in L for y in L]
    margins += [abs(x - (srt[2] - e)) for x in L]
    assume(min(abs(m) for m in margins) > 1e-9 * sum(L))  # away from tolerance ties
    scaled = tuple(s * x for x in L)
    assert _signature(scaled) == _signature(L)
    # μ ∝ √(T1·T2) near 0°: a Tᵢ that is 0 only up to round-off (1e-16) still moves μ by ~1e-6°
    assert transmission_angle_range(*scaled) == pytest.approx(transmission_angle_range(*L), abs=1e-5)


@settings(max_examples=15, deadline=None)
@given(lengths_st, st.sampled_from([0.001, 0.37, 8.0, 250.0]))
def test_classify_fourbar_entry_invariant_under_scaling(L, s):
    g, a, b, h = L
    srt = sorted(L)
    e = 0.01 * sum(L)
    assume(min(abs(abs(t) - e) for t in (g + h - a - b, b + g - a - h, b + h - a - g,
                                          srt[0] + srt[3] - srt[1] - srt[2])) > 1e-6 * sum(L))
    assume(min(abs(abs(x - y) - e) for x in L for y in L) > 1e-6 * sum(L))
    assume(min(abs(x - (srt[2] - e)) for x in L) > 1e-6 * sum(L))
    d1 = classify_fourbar(*L, n_samples=721)
    d2 = classify_fourbar(*(s * x for x in L), n_samples=721)
    assume(abs(d1["transmission"]["linearity_index"] - 0.02) > 1e-6)
    for key in ("type", "label", "muller_code", "grashof"):
        if key == "grashof":
            assert d1[key]["class"] == d2[key]["class"]
            assert d1[key]["input_full_turn"] == d2[key]["input_full_turn"]
        else:
            assert d1[key] == d2[key]
    assert d1["transmission"]["sign"] == d2["transmission"]["sign"]
    assert d1["transmission"]["k"] == pytest.approx(d2["transmission"]["k"], rel=1e-6, abs=1e-9)
