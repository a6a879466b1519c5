"""The gait metrics fit's qualitative findings need (analysis/gait.py), against constructed paths with
known answers: the toe speed trend into and out of touchdown, the time of the |a| peak relative to
touchdown, and each driver's mean effort in stance and in swing; then the same metrics on a real
run, checked by an identity (a constant-rate crank: mean effort = mean power / rate)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from horseleg_cli.analysis.gait import GroundRule, driver_metrics, gait_metrics

ROOT = Path(__file__).resolve().parents[1]
T = 1.0
TD, TLO = 0.6, 1.0  # the main stance in phase: touchdown 0.6, lift-off 1.0 (= 0)


def speed(phi):
    return 2.0 + np.sin(2 * np.pi * phi) + 0.5 * np.cos(4 * np.pi * phi)


def effort(phi):
    return 1.0 + 2.0 * np.cos(2 * np.pi * phi)


def height(phi, short_touch: bool):
    """0 on the stance [0.6, 1.0], an arch in swing; with short_touch also 0 on [0.29, 0.31]."""
    y = np.where(phi < TD, 0.1 * np.sin(np.pi * phi / TD), 0.0)
    if short_touch:
        y = y * np.clip((np.abs(phi - 0.3) - 0.01) / 0.01, 0.0, 1.0)
    return y


def constructed(shift: float, short_touch: bool = False, n: int = 20000):
    """Time over 1.5 periods; every signal a function of the phase (t - shift) mod 1."""
    t = np.arange(int(1.5 * n) + 1) * (T / n)
    phi = np.mod(t - shift, T)
    pos = np.column_stack([phi, height(phi, short_touch)])
    vel = np.column_stack([speed(phi), np.zeros_like(t)])
    bump = np.exp(-(((phi - 0.55) / 0.02) ** 2))  # |a| peaks at phase 0.55, 0.05 before touchdown
    acc = np.column_stack([0.1 + bump, np.zeros_like(t)])
    return t, pos, vel, acc, phi


@pytest.mark.parametrize("shift", [0.0, 0.3, 0.7, 0.85])  # 0.7 and 0.85: the stance wraps the window edge
def test_speed_trend_at_touchdown_and_the_accel_peak_time(shift):
    t, pos, vel, acc, _ = constructed(shift)
    m = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(tolerance=1e-12))
    assert m.duty_factor == pytest.approx(0.4, abs=1e-6)
    t_sw, t_st = TD, TLO - TD
    rise = (speed(TD) - speed(TD - 0.2 * t_sw)) / (0.2 * t_sw)
    drop = (speed(TD) - speed(TD + 0.2 * t_st)) / (0.2 * t_st)
    assert m.speed_rise_before_touchdown == pytest.approx(rise, abs=1e-5)
    assert m.speed_drop_after_touchdown == pytest.approx(drop, abs=1e-5)
    assert m.t_accel_max_rel_touchdown == pytest.approx(-0.05, abs=1e-4)  # negative: before touchdown
    assert rise != pytest.approx(drop)  # the two are different measurements


def test_the_trend_is_taken_at_the_longest_stance_after_the_swing_before_it():
    t, pos, vel, acc, _ = constructed(0.3, short_touch=True)
    m = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(tolerance=1e-12))
    assert len(m.stance) == 2 and m.duty_factor == pytest.approx(0.42, abs=1e-5)
    t_sw = TD - 0.31  # from the short touch's lift-off to the main touchdown
    rise = (speed(TD) - speed(TD - 0.2 * t_sw)) / (0.2 * t_sw)
    assert m.speed_rise_before_touchdown == pytest.approx(rise, abs=1e-5)
    drop = (speed(TD) - speed(TD + 0.08)) / 0.08
    assert m.speed_drop_after_touchdown == pytest.approx(drop, abs=1e-5)


def test_a_foot_never_or_always_in_stance_has_no_speed_trend():
    t, pos, vel, acc, _ = constructed(0.0)
    never = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(tolerance=0.0, ground_line=-1.0))
    always = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(tolerance=1.0))
    for m in (never, always):
        assert m.speed_rise_before_touchdown is None and m.speed_drop_after_touchdown is None


@pytest.mark.parametrize("shift", [0.0, 0.7])
def test_effort_means_in_stance_and_swing_closed_form(shift):
    t, pos, vel, acc, phi = constructed(shift)
    g = gait_metrics(t, pos, vel, acc, period=T, rule=GroundRule(tolerance=1e-12))
    e = effort(phi)
    d = driver_metrics(t, e, e * 2.0, period=T, stance=g.stance)
    # ∫ cos(2 pi phi) = sin(2 pi phi) / (2 pi) over the stance [0.6, 1] and the swing [0, 0.6]
    s = math.sin(2 * math.pi * TD) / (2 * math.pi)
    assert d["effort_mean_stance"] == pytest.approx(1.0 + 2.0 * (0.0 - s) / (TLO - TD), abs=1e-6)
    assert d["effort_mean_swing"] == pytest.approx(1.0 + 2.0 * s / TD, abs=1e-6)
    whole = driver_metrics(t, e, e, period=T, stance=[[t[-1] - T, t[-1]]])  # stance all round
    assert whole["effort_mean_stance"] == pytest.approx(1.0, abs=1e-9) and whole["effort_mean_swing"] is None
    none = driver_metrics(t, e, e, period=T, stance=[])
    assert none["effort_mean_stance"] is None and none["effort_mean_swing"] == pytest.approx(1.0, abs=1e-9)


def test_a_real_run_splits_its_mean_effort_by_phase(tmp_path):
    """Four-bar, inverse run: the crank turns at a constant 2 rad/s, so power = effort * 2 sample by
    sample, and duty * stance mean + (1 - duty) * swing mean must be the mean power / 2 exactly."""
    from horseleg_cli.analysis.metrics import run_metrics
    from horseleg_cli.check.evaluate import RunData
    from horseleg_cli.simulation.run import RunOptions, RunRequest, execute

    f = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
    outcome = execute(RunRequest(f.read_text(), str(f), 0, "x", RunOptions(analysis="inverse", dt=0.004)))
    run = RunData.from_record(outcome.record)
    metrics, note = run_metrics(run.attrs, run.fetch, run.has, GroundRule(percent=20.0), "the Jansen run")
    assert not note
    d, duty = metrics["drivers"]["crank"], metrics["duty_factor"]
    assert 0.05 < duty < 0.95 and d["effort_mean_stance"] != pytest.approx(d["effort_mean_swing"])
    split = duty * d["effort_mean_stance"] + (1 - duty) * d["effort_mean_swing"]
    assert split == pytest.approx(d["power_mean"] / 2.0, rel=1e-9, abs=1e-12)
    assert metrics["speed_rise_before_touchdown"] is not None
