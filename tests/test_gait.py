"""Gait metrics on synthetic paths with closed-form answers (horseleg_cli.analysis.gait)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horseleg_cli.analysis.gait import (
    GaitMetrics,
    GroundRule,
    driver_metrics,
    gait_metrics,
    metrics_window,
    specific_resistance,
    stance_duration,
    walking_speed,
)

CONTRACT_KEYS = {
    "duty_factor", "step_height", "depth_below_pivot", "stride_length", "foot_speed_min",
    "foot_speed_max", "foot_acceleration_max", "stance", "ground_tolerance",
}


def cycle(n_per_period: int, period: float = math.pi, periods: float = 1.0, t_start: float = 0.0):
    """Times from t_start to t_start + periods·T inclusive, n_per_period steps per period."""
    steps = int(round(n_per_period * periods))
    return t_start + np.arange(steps + 1) * (period * periods / steps)


def path(x, y):
    return np.column_stack([np.broadcast_to(x, np.shape(y)), y])


def absolute(tol, **kw):
    return GroundRule(tolerance=tol, **kw)


# ------------------------------------------------------------------------------------- cosine
@pytest.mark.parametrize("tau", [0.0, 0.01, 0.1, 0.5, 1.0, 1.9])
def test_cosine_duty_factor_closed_form(tau):
    T = math.pi
    t = cycle(4000, T, periods=2.0)
    theta = 2 * math.pi * t / T
    pos = path(0.3 * np.sin(theta), -np.cos(theta))
    m = gait_metrics(t, pos, period=T, rule=absolute(tau))
    # -cos θ <= -1 + τ  <=>  |θ| <= arccos(1 - τ)
    assert m.duty_factor == pytest.approx(math.acos(1 - tau) / math.pi, abs=2e-5)
    assert m.step_height == pytest.approx(2.0, abs=1e-12)
    assert m.stride_length == pytest.approx(0.6, abs=1e-6)
    assert m.ground_tolerance == tau


def test_cosine_duty_factor_independent_of_sampling_offset():
    """Sampling that never hits the minimum: still the closed form to interpolation accuracy."""
    T = 2.0
    t = np.arange(0.0, 3.0 * T + 1e-9, 1e-3) + 0.000317
    y = -np.cos(2 * math.pi * t / T)
    m = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.2))
    assert m.duty_factor == pytest.approx(math.acos(0.8) / math.pi, abs=1e-5)


def test_duty_factor_is_interpolated_not_a_sample_count():
    """A triangle wave sampled 10 times a period: linear between samples, so the measure is exact,
    while counting samples could only give multiples of 0.1."""
    T = 1.0
    t = cycle(10, T, periods=1.0)
    y = np.abs(2 * ((t / T) % 1.0) - 1.0)  # 1 at t=0, 0 at T/2, linear in between
    for tau, duty in [(0.25, 0.25), (0.37, 0.37), (0.05, 0.05)]:
        m = gait_metrics(t, path(t, y), period=T, rule=absolute(tau))
        assert m.duty_factor == pytest.approx(duty, abs=1e-12)
        [[td, lo]] = m.stance
        assert td == pytest.approx(0.5 - tau / 2, abs=1e-12)
        assert lo == pytest.approx(0.5 + tau / 2, abs=1e-12)


# -------------------------------------------------------------------------------- flat bottom
@pytest.mark.parametrize("tau", [0.0, 0.1, 0.5])
def test_flat_bottom_of_known_length(tau):
    """y = max(0, sin θ): flat for half the cycle; at tolerance τ stance is sin θ <= τ."""
    T = 1.0
    t = cycle(2000, T, periods=1.0)
    y = np.where(t % T < T / 2, np.sin(2 * math.pi * t / T), 0.0)  # exactly 0 on the flat part
    m = gait_metrics(t, path(0.0, y), period=T, rule=absolute(tau))
    assert m.duty_factor == pytest.approx((math.pi + 2 * math.asin(tau)) / (2 * math.pi), abs=1e-5)
    [[td, lo]] = m.stance  # one interval: touchdown in the first half, lift-off (wrapped) early
    assert td == pytest.approx(0.5 - math.asin(tau) / (2 * math.pi), abs=1e-5)
    assert lo == pytest.approx(math.asin(tau) / (2 * math.pi), abs=1e-5)
    assert lo <= td  # it wraps the window edge t = 0 = T


# ------------------------------------------------------------------------------ wrap-around
def test_stance_crossing_the_window_edge_is_one_interval_with_liftoff_before_touchdown():
    T = 2.0
    t = np.arange(0.0, 2.5 * T + 1e-9, 1e-3)
    t_end = t[-1]
    y = -np.cos(2 * math.pi * (t - t_end) / T)  # lowest point exactly at the window edge
    tau = 0.5
    m = gait_metrics(t, path(0.0, y), period=T, rule=absolute(tau))
    half = math.acos(1 - tau) / (2 * math.pi) * T  # half the stance time
    assert len(m.stance) == 1
    td, lo = m.stance[0]
    assert t_end - T <= lo < td < t_end
    assert td == pytest.approx(t_end - half, abs=1e-5)
    assert lo == pytest.approx(t_end - T + half, abs=1e-5)
    assert stance_duration(m.stance[0], T) == pytest.approx(m.duty_factor * T, abs=1e-12)
    assert m.duty_factor == pytest.approx(2 * half / T, abs=1e-5)


def test_interval_not_wrapping_has_touchdown_before_liftoff_and_list_is_sorted():
    T = 1.0
    t = cycle(1000, T, periods=2.0)
    y = np.cos(4 * math.pi * t / T)  # two steps per period, minima at T/4 and 3T/4 of each period
    m = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.2))
    assert len(m.stance) == 2
    assert [iv[0] for iv in m.stance] == sorted(iv[0] for iv in m.stance)
    for td, lo in m.stance:
        assert td < lo
    total = sum(stance_duration(iv, T) for iv in m.stance)
    assert total == pytest.approx(m.duty_factor * T, abs=1e-12)
    assert m.duty_factor == pytest.approx(math.acos(0.8) / math.pi, abs=1e-5)


def test_whole_period_in_stance_and_never_in_stance():
    T = 1.0
    t = cycle(200, T, periods=1.5)
    y = 0.01 * np.sin(2 * math.pi * t / T)
    m = gait_metrics(t, path(0.0, y), period=T, rule=absolute(1.0))
    assert m.duty_factor == 1.0
    assert m.stance == [[pytest.approx(t[-1] - T), pytest.approx(t[-1])]]
    assert m.t_speed_min_rel_touchdown is None
    never = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.0, ground_line=-1.0))
    assert never.duty_factor == 0.0 and never.stance == []
    assert never.t_accel_max_rel_liftoff is None


# ----------------------------------------------------------------------------- rule variants
def test_ground_line_rule():
    T = 1.0
    t = cycle(1000, T, periods=1.0)
    theta = 2 * math.pi * t / T
    y = -np.cos(theta)
    # ground at y = 0 with no tolerance: stance for the lower half, duty 0.5, whatever min y is
    m = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.0, ground_line=0.0))
    assert m.duty_factor == pytest.approx(0.5, abs=1e-6)
    assert m.stance_threshold == 0.0
    # ground line + tolerance: y <= -0.5 + 0.25
    m2 = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.25, ground_line=-0.5))
    assert m2.duty_factor == pytest.approx(math.acos(0.25) / math.pi, abs=1e-5)
    # percent tolerance with a ground line: 5 % of step height 2 = 0.1 above the line
    m3 = gait_metrics(t, path(0.0, y), period=T, rule=GroundRule(percent=5, ground_line=-0.5))
    assert m3.ground_tolerance == pytest.approx(0.1)
    assert m3.duty_factor == pytest.approx(math.acos(0.4) / math.pi, abs=1e-5)


def circle(n=2000, R=0.2, omega=2.0, periods=1.0):
    T = 2 * math.pi / omega
    t = cycle(n, T, periods=periods)
    th = omega * t
    pos = np.column_stack([R * np.cos(th), R * np.sin(th)])
    vel = np.column_stack([-R * omega * np.sin(th), R * omega * np.cos(th)])
    acc = -omega**2 * pos
    return t, pos, vel, acc, T


def test_stance_direction_rule():
    """Counter-clockwise circle: x-velocity > 0 exactly on the lower half."""
    t, pos, vel, acc, T = circle()
    everywhere = absolute(0.0, ground_line=1.0)  # the whole circle is below the line
    assert gait_metrics(t, pos, vel, acc, period=T, rule=everywhere).duty_factor == 1.0
    fwd_rule = GroundRule.parse(0, ground_line=1, stance_direction="+x")
    back_rule = GroundRule.parse("0mm", ground_line="1m", stance_direction="-x")
    fwd = gait_metrics(t, pos, vel, acc, period=T, rule=fwd_rule)
    back = gait_metrics(t, pos, vel, acc, period=T, rule=back_rule)
    assert fwd.duty_factor == pytest.approx(0.5, abs=1e-9)
    assert back.duty_factor == pytest.approx(0.5, abs=1e-9)
    [[td, lo]] = fwd.stance  # θ from π to 2π
    assert td == pytest.approx(T / 2, abs=1e-9) and lo == pytest.approx(0.0, abs=1e-9)
    [[td, lo]] = back.stance  # θ from 0 to π
    assert td == pytest.approx(0.0, abs=1e-9) and lo == pytest.approx(T / 2, abs=1e-9)
    # height and direction together: y <= -R/2 is the arc around the bottom, all moving +x
    R = 0.2
    low = absolute(0.0, ground_line=-R / 2)
    a = gait_metrics(t, pos, vel, acc, period=T, rule=low).duty_factor
    b = gait_metrics(t, pos, vel, acc, period=T, rule=absolute(0.0, ground_line=-R / 2,
                                                                  stance_direction="+x")).duty_factor
    c = gait_metrics(t, pos, vel, acc, period=T, rule=absolute(0.0, ground_line=-R / 2,
                                                                  stance_direction="-x")).duty_factor
    assert a == pytest.approx(1 / 3, abs=1e-6) and b == pytest.approx(a, abs=1e-12) and c == 0.0


def test_stance_direction_uses_differences_without_velocity():
    t, pos, _, _, T = circle()
    m = gait_metrics(t, pos, period=T, rule=absolute(0.0, ground_line=1.0, stance_direction="+x"))
    assert m.duty_factor == pytest.approx(0.5, abs=1e-3)


def test_percent_versus_absolute_tolerance():
    T = 1.0
    t = cycle(1000, T, periods=1.0)
    y = -np.cos(2 * math.pi * t / T)
    pct = gait_metrics(t, path(0.0, y), period=T, rule=GroundRule(percent=5))
    ab = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.1))
    assert pct.ground_tolerance == pytest.approx(0.1)
    assert pct.duty_factor == pytest.approx(ab.duty_factor, abs=1e-12)
    # scale the path by 10: a percentage follows the step height, an absolute tolerance does not
    pct10 = gait_metrics(t, path(0.0, 10 * y), period=T, rule=GroundRule(percent=5))
    ab10 = gait_metrics(t, path(0.0, 10 * y), period=T, rule=absolute(0.1))
    assert pct10.ground_tolerance == pytest.approx(1.0)
    assert pct10.duty_factor == pytest.approx(pct.duty_factor, abs=1e-12)
    assert ab10.duty_factor == pytest.approx(math.acos(0.99) / math.pi, abs=5e-5)
    assert ab10.duty_factor < pct10.duty_factor
    # the default rule is 2 % of the step height
    default = gait_metrics(t, path(0.0, y), period=T, rule=GroundRule())
    assert default.ground_tolerance == pytest.approx(0.04)


# ---------------------------------------------------------------------------------- parsing
@pytest.mark.parametrize("text, tol, pct", [
    ("2%", None, 2.0), ("0.5 %", None, 0.5), (" 10% ", None, 10.0),
    (0.001, 0.001, None), ("0.001", 0.001, None), ("1e-3", 0.001, None), ("1mm", 0.001, None),
    ("0.25 mm", 0.00025, None), ("2cm", 0.02, None), ("0.5m", 0.5, None), (0, 0.0, None),
    (None, None, 2.0),
])
def test_parse_accepted_forms(text, tol, pct):
    rule = GroundRule.parse(text)
    assert rule.tolerance == (pytest.approx(tol) if tol is not None else None)
    assert rule.percent == pct


@pytest.mark.parametrize("bad", ["abc", "2 %%", "-1%", "-0.1", -0.1, "1 inch", "nan", float("nan"),
                                 float("inf"), True, ""])
def test_parse_rejects_bad_values(bad):
    with pytest.raises(ValueError, match="tolerance|ground"):
        GroundRule.parse(bad)


def test_parse_ground_line_and_direction_and_describe():
    rule = GroundRule.parse("1mm", ground_line="-300mm", stance_direction="+x")
    assert rule.ground_line == pytest.approx(-0.3)
    assert rule.stance_direction == "+x"
    assert rule.describe() == "y <= -0.3 m (ground line) + 0.001 m, and x-velocity > 0 (stance direction +x)"
    assert GroundRule().describe() == "y <= min y + 2 % of step height"
    assert GroundRule(tolerance=0.001).percent is None  # an absolute tolerance clears the percentage
    with pytest.raises(ValueError, match="stance direction"):
        GroundRule.parse("2%", stance_direction="up")
    with pytest.raises(ValueError, match="needs a tolerance"):
        GroundRule(tolerance=None, percent=None)


# ----------------------------------------------------------------------------------- window
def test_metrics_window_half_open():
    T = 1.0
    t = np.arange(0, 2001) * 1e-3  # 0 .. 2 s
    w = metrics_window(t, T)
    assert t[w][0] == pytest.approx(1.0) and t[w][-1] == pytest.approx(1.999)
    assert t[w].size == 1000


def test_run_shorter_than_period_is_a_clear_error():
    t = np.arange(0, 1001) * 1e-3  # 1 s
    with pytest.raises(ValueError, match=r"shorter than one crank period T = 3\.14159"):
        metrics_window(t, math.pi)
    with pytest.raises(ValueError, match="shorter than one crank period"):
        gait_metrics(t, np.zeros((t.size, 2)), period=math.pi, rule=GroundRule())
    with pytest.raises(ValueError, match="shorter than one crank period"):
        driver_metrics(t, np.zeros(t.size), np.zeros(t.size), period=math.pi)
    # within half a step of T is accepted
    assert t[metrics_window(np.arange(0, 1000) * 1e-3, 0.9993)][0] == 0.0


def test_bad_inputs():
    t = np.arange(0, 101) * 0.01
    with pytest.raises(ValueError, match="shape"):
        gait_metrics(t, np.zeros((t.size, 3)), period=0.5, rule=GroundRule())
    with pytest.raises(ValueError, match="increasing"):
        metrics_window(t[::-1], 0.5)
    with pytest.raises(ValueError, match="period"):
        metrics_window(t, -1.0)


def test_only_the_last_period_counts():
    """A transient before the window must not change anything."""
    T = 1.0
    t = cycle(1000, T, periods=3.0)
    y = -np.cos(2 * math.pi * t / T)
    y_transient = np.where(t < 1.5, y - 5.0, y)  # far lower before t_end - T = 2
    a = gait_metrics(t, path(0.0, y), period=T, rule=absolute(0.1))
    b = gait_metrics(t, path(0.0, y_transient), period=T, rule=absolute(0.1))
    assert a.to_json() == b.to_json()


# ------------------------------------------------------------------------------ speed, timing
def test_speed_on_a_circle_at_constant_speed():
    R, omega = 0.2, 2.0
    t, pos, vel, acc, T = circle(R=R, omega=omega, periods=1.3)
    m = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(), reference_y=0.5)
    assert m.foot_speed_min == pytest.approx(R * omega, rel=1e-12)
    assert m.foot_speed_max == pytest.approx(R * omega, rel=1e-12)
    assert m.foot_acceleration_max == pytest.approx(R * omega**2, rel=1e-12)
    assert m.depth_below_pivot == pytest.approx(0.5 + R, abs=1e-6)
    assert m.stride_length == pytest.approx(2 * R, abs=1e-6)
    # without velocity / acceleration: periodic central differences, second order
    d = gait_metrics(t, pos, period=T, rule=GroundRule())
    assert d.foot_speed_min == pytest.approx(R * omega, rel=1e-5)
    assert d.foot_speed_max == pytest.approx(R * omega, rel=1e-5)
    assert d.foot_acceleration_max == pytest.approx(R * omega**2, rel=1e-4)
    assert d.depth_below_pivot is None


def test_speeds_come_from_velocity_samples_when_given():
    t, pos, vel, acc, T = circle()
    m = gait_metrics(t, pos, 3.0 * vel, 5.0 * acc, period=T, rule=GroundRule())
    assert m.foot_speed_max == pytest.approx(3.0 * 0.4, rel=1e-12)
    assert m.foot_acceleration_max == pytest.approx(5.0 * 0.8, rel=1e-12)


def test_instants_relative_to_touchdown_and_liftoff():
    """Stance around t = T/2 (y = cos θ, lowest at θ = π). Speed has a unique min at 0.45 T (in stance,
    after touchdown), a max at 0.95 T and the acceleration peak just before touchdown."""
    T = 1.0
    t = cycle(1000, T, periods=1.0, t_start=3.0)
    ph = (t - 3.0) / T
    y = np.cos(2 * math.pi * ph)
    tau = 1 - math.cos(2 * math.pi * 0.1)  # stance for phase in [0.4, 0.6]
    speed = 1.0 + np.cos(2 * math.pi * (ph - 0.95))  # max at 0.95, min at 0.45
    vel = np.column_stack([speed, np.zeros_like(speed)])
    acc_mag = np.exp(-(((ph - 0.38 + 0.5) % 1.0 - 0.5) / 0.01) ** 2)  # peak at phase 0.38
    acc = np.column_stack([np.zeros_like(acc_mag), acc_mag])
    m = gait_metrics(t, path(0.0, y), vel, acc, period=T, rule=absolute(tau))
    [[td, lo]] = m.stance
    assert td == pytest.approx(3.4, abs=1e-6) and lo == pytest.approx(3.6, abs=1e-6)
    assert m.t_speed_min == pytest.approx(3.45)
    assert m.t_speed_min_rel_touchdown == pytest.approx(0.05, abs=1e-6)
    assert m.t_speed_min_rel_liftoff == pytest.approx(-0.15, abs=1e-6)
    assert m.t_speed_max == pytest.approx(3.95)
    # nearest on the periodic clock: 0.95 is 0.45 after touchdown at 0.4, 0.35 after lift-off at 0.6
    assert m.t_speed_max_rel_touchdown == pytest.approx(-0.45, abs=1e-6)
    assert m.t_speed_max_rel_liftoff == pytest.approx(0.35, abs=1e-6)
    assert m.t_accel_max == pytest.approx(3.38)
    assert m.t_accel_max_rel_touchdown == pytest.approx(-0.02, abs=1e-6)  # just before grounding


# ------------------------------------------------------------------------------------- JSON
def test_to_json_has_the_contract_keys_and_plain_floats():
    t, pos, vel, acc, T = circle()
    m = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(), reference_y=np.float64(0.1))
    assert isinstance(m, GaitMetrics)
    out = m.to_json()
    assert CONTRACT_KEYS <= set(out)
    for key, value in out.items():
        if key == "stance":
            assert all(type(x) is float for iv in value for x in iv)
        else:
            assert value is None or type(value) is float, key
    assert json.loads(json.dumps(out)) == out
    assert "stance" not in m.scalars()


# ----------------------------------------------------------------------------- driver, SR
def test_driver_metrics_closed_form():
    T = 2.0
    t = cycle(2000, T, periods=1.5)
    th = 2 * math.pi * t / T
    effort = -3.0 * np.cos(th)
    d = driver_metrics(t, effort, np.sin(th), period=T)
    assert d["effort_peak"] == pytest.approx(3.0, abs=1e-5)
    assert abs(d["effort_peak_signed"]) == pytest.approx(3.0, abs=1e-5)
    assert d["power_mean"] == pytest.approx(0.0, abs=1e-12)
    assert d["power_mean_positive"] == pytest.approx(1 / math.pi, abs=1e-6)
    d2 = driver_metrics(t, effort, np.sin(th) + 0.5, period=T)
    assert d2["power_mean"] == pytest.approx(0.5, abs=1e-9)
    expected = (math.sqrt(3) + 2 * math.pi / 3) / (2 * math.pi)
    assert d2["power_mean_positive"] == pytest.approx(expected, abs=1e-6)
    assert d2["power_mean_positive"] + d2["power_mean_negative"] == pytest.approx(d2["power_mean"])
    assert all(type(v) is float for k, v in d2.items() if not k.startswith("effort_mean_"))
    assert d2["effort_mean_stance"] is None and d2["effort_mean_swing"] is None  # no stance given
    # one-signed effort: the signed peak keeps its sign
    d3 = driver_metrics(t, -2.0 - np.sin(th) ** 2, np.zeros_like(t), period=T)
    assert d3["effort_peak"] == pytest.approx(3.0, abs=1e-5)
    assert d3["effort_peak_signed"] == pytest.approx(-3.0, abs=1e-5)


def test_specific_resistance():
    # v = 0.5 / (0.5 * 2) = 0.5 m/s ; SR = 10 / (2 * 9.81 * 0.5)
    assert walking_speed(0.5, 0.5, 2.0) == pytest.approx(0.5)
    assert specific_resistance(10.0, 2.0, 0.5, 0.5, 2.0) == pytest.approx(10 / (2 * 9.81 * 0.5))
    assert specific_resistance(10.0, 2.0, 0.5, 0.5, 2.0, g=1.0) == pytest.approx(10.0)
    assert specific_resistance(10.0, 2.0, 0.5, 0.0, 2.0) is None
    with pytest.raises(ValueError, match="mass"):
        specific_resistance(10.0, 0.0, 0.5, 0.5, 2.0)


@pytest.mark.parametrize("tau", [0.1, 0.5, 1.0])
def test_walking_speed_metric_is_the_stride_over_the_stance_time(tau):
    """On the cosine path the stance time is (T / π) arccos(1 − τ) in closed form and the stride
    0.6, so the metric is 0.6 / that time; a foot never in stance has none."""
    T = math.pi
    t = cycle(4000, T, periods=2.0)
    theta = 2 * math.pi * t / T
    pos = path(0.3 * np.sin(theta), -np.cos(theta))
    m = gait_metrics(t, pos, period=T, rule=absolute(tau))
    assert m.walking_speed == pytest.approx(0.6 / math.acos(1 - tau), rel=1e-4)
    assert m.to_json()["walking_speed"] == m.walking_speed
    never = gait_metrics(t, pos, period=T, rule=absolute(0.0, ground_line=-2.0))
    assert never.duty_factor == 0.0 and never.walking_speed is None


# ------------------------------------------------------------------------------ properties
fourier = st.lists(st.tuples(st.floats(-1, 1), st.floats(0, 2 * math.pi)), min_size=1, max_size=4)


def fourier_path(coeffs, n, t_shift=0.0, T=1.0, periods=1.25, t_start=0.0):
    t = t_start + np.arange(int(n * periods) + 1) * (T / n)
    th = 2 * math.pi * (t + t_shift) / T
    y = sum(a * np.cos((k + 1) * th + p) for k, (a, p) in enumerate(coeffs))
    y = y + 1e-3 * np.cos(th)  # never constant
    return t, path(np.sin(th), y)


@settings(max_examples=60, deadline=None)
@given(coeffs=fourier, n=st.integers(20, 400), f1=st.floats(0, 1.2), f2=st.floats(0, 1.2))
def test_duty_factor_in_unit_interval_and_monotone_in_tolerance(coeffs, n, f1, f2):
    t, pos = fourier_path(coeffs, n)
    h = float(np.ptp(pos[:, 1]))
    lo_f, hi_f = sorted((f1, f2))
    a = gait_metrics(t, pos, period=1.0, rule=absolute(lo_f * h))
    b = gait_metrics(t, pos, period=1.0, rule=absolute(hi_f * h))
    assert 0.0 <= a.duty_factor <= 1.0 and 0.0 <= b.duty_factor <= 1.0
    assert a.duty_factor <= b.duty_factor + 1e-12
    total = sum(stance_duration(iv, 1.0) for iv in b.stance)
    assert total == pytest.approx(b.duty_factor, abs=1e-9)
    for td, lo in b.stance:
        assert t[-1] - 1.0 - 1e-9 <= td <= t[-1] + 1e-9 and t[-1] - 1.0 - 1e-9 <= lo <= t[-1] + 1e-9


def test_a_stance_that_leaves_no_swing_has_no_speed_rise_rather_than_a_division_by_zero():
    """Hypothesis found it: at a tolerance of the whole step height every sample is in stance, but
    the interval does not start at the window's edge, so the stance is one interval of length T and
    the swing before it has no duration. The rise over 20 % of nothing is None, not a crash."""
    t, pos = fourier_path([(0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (1.0, 3.0)], 34)
    h = float(np.ptp(pos[:, 1]))
    m = gait_metrics(t, pos, period=1.0, rule=absolute(1.0 * h))
    assert m.duty_factor == pytest.approx(1.0)
    assert m.speed_rise_before_touchdown is None or math.isfinite(m.speed_rise_before_touchdown)
    assert m.speed_drop_after_touchdown is None or math.isfinite(m.speed_drop_after_touchdown)


@settings(max_examples=40, deadline=None)
@given(coeffs=fourier, shift=st.floats(0, 1), frac=st.floats(0.02, 0.5))
def test_time_shift_leaves_duty_factor_unchanged(coeffs, shift, frac):
    n = 4000
    t, pos = fourier_path(coeffs, n)
    ts, pos_s = fourier_path(coeffs, n, t_shift=shift, t_start=0.37)
    h = float(np.ptp(pos[:, 1]))
    rule = absolute(frac * h)
    a = gait_metrics(t, pos, period=1.0, rule=rule).duty_factor
    b = gait_metrics(ts, pos_s, period=1.0, rule=rule).duty_factor
    # differences come from where the samples fall: O(dt²) in y, hence in the crossings
    assert a == pytest.approx(b, abs=2e-3)


# ------------------------------------------------------ Jansen, his published dimensions
def _circles(A, rA, B, rB, side):
    """Intersection of circles (A, rA) and (B, rB), vectorised over rows; side ±1 picks the point left
    (+1) or right (−1) of A→B."""
    dv = B - A
    D = np.hypot(dv[:, 0], dv[:, 1])[:, None]
    x = (D**2 + rA**2 - rB**2) / (2 * D)
    y = np.sqrt(rA**2 - x**2)
    ex = dv / D
    ey = np.column_stack([-ex[:, 1], ex[:, 0]])
    return A + x * ex + side * y * ey


def _pick(cands, axis):
    a, b = cands
    return np.where((a[:, axis] <= b[:, axis])[:, None], a, b)


def jansen_foot(theta):
    """Jansen's foot on the walking branch for crank angles theta, in mm (his published dimensions)."""
    a, b, c, d, e, f, g = 38, 41.5, 39.3, 40.1, 55.8, 39.4, 36.7
    h, i, j, k, l, m = 65.7, 49, 50, 61.9, 7.8, 15
    C = m * np.column_stack([np.cos(theta), np.sin(theta)])
    P = np.broadcast_to(np.array([-a, -l], dtype=float), C.shape)
    U = _circles(P, b, C, j, +1)  # above P-C
    L = _circles(P, c, C, k, -1)  # below it
    T = _pick([_circles(P, d, U, e, s) for s in (1, -1)], 0)  # outboard, towards -x
    K = _pick([_circles(T, f, L, g, s) for s in (1, -1)], 0)
    return _pick([_circles(L, i, K, h, s) for s in (1, -1)], 1)  # the foot below


def test_jansen_duty_factor_matches_reference():
    """Jansen's published path: stride 67.91 mm, lift 22.46 mm, duty 0.32 at 0.25 mm and 0.43 at 1 mm."""
    omega = 2.0
    T = 2 * math.pi / omega
    t = np.arange(0.0, 1.5 * T, 1e-3)
    pos = jansen_foot(omega * t) / 1000.0
    duty = {}
    for tol in ("0.25mm", "1mm"):
        m = gait_metrics(t, pos, period=T, rule=GroundRule.parse(tol))
        duty[tol] = m.duty_factor
        assert m.stride_length * 1e3 == pytest.approx(67.91, abs=0.01)
        assert m.step_height * 1e3 == pytest.approx(22.46, abs=0.01)
        assert len(m.stance) == 1
    assert duty["0.25mm"] == pytest.approx(0.32, abs=0.005)
    assert duty["1mm"] == pytest.approx(0.43, abs=0.005)
    # on the ground the foot moves towards +x: the direction test changes nothing here
    fwd = gait_metrics(t, pos, period=T, rule=GroundRule.parse("1mm", stance_direction="+x"))
    assert fwd.duty_factor == pytest.approx(duty["1mm"], abs=1e-3)
