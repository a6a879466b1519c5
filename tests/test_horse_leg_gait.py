"""The leg-shaped horse hind limb, ``mechanisms/horse_leg_gait.yaml`` (Jansen's linkage with the L3
driver, the reciprocal parallelogram and a hoof): it validates with full rank, assembles and turns
fully at every L3 level, and its look holds in a real product simulation: every joint below
y = +0.05 m, stifle above hock above fetlock above toe, the tibia down and back in stance, no joint
below the toe's lowest point, the toe lowest and moving backward (+x) in stance. The findings this
file claims in docs/horse_leg_gait.md are asserted on the product's summary. Its fit targets file:
tests/test_fitted_mechanisms.py; the product's positions and torque against the closed-form chain:
tests/test_horse_leg_oracle.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from horseleg_cli.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
YAML = ROOT / "mechanisms" / "horse_leg_gait.yaml"
PAPER_JOINTS = ("O1", "O2", "A", "B", "C", "D", "E", "F", "G", "H", "I", "J")
LEVELS = ("min", "avg", "max")
O2 = np.array([-0.12, -0.15])


@pytest.fixture(scope="module")
def doc():
    return yaml.safe_load(YAML.read_text())


def _cli(*args, ok=(0,)):
    out = CliRunner().invoke(app, [str(a) for a in args])
    assert out.exit_code in ok, out.stderr
    return out.stdout


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, doc):
    """The product's own run: one inverse-dynamics sweep over the three L3 levels, 1.1 crank periods each."""
    h5 = tmp_path_factory.mktemp("gait") / "gait.h5"
    _cli("sweep", YAML, "--l3", "min,avg,max", "--analysis", "inverse", "--t-end", 3.5, "--dt", 0.002, "-o", h5)
    summary = json.loads(_cli("summary", h5, "--json"))
    from horseleg_cli.io.results import ResultsFile

    out = {}
    with ResultsFile(h5) as rf:
        for run, entry in zip(rf.run_names, summary["runs"], strict=True):
            t = rf.dataset(run, "time")
            w = t >= t[-1] - np.pi + 1e-9  # the summary's window [t_end - T, t_end] (+ the closing sample)
            pts = {p: rf.dataset(run, f"points/{p}/position")[w] for p in doc["points"]}
            out[entry["parameters"]["L3_level"]] = dict(status=entry["status"], metrics=entry["metrics"], t=t[w],
                                                         P=pts)
    return out


def _stance(r):
    t = r["t"]
    st = np.zeros(t.size, bool)
    for td, lo in r["metrics"]["stance"]:
        st |= ((t >= td) & (t <= lo)) if td <= lo else ((t >= td) | (t <= lo))
    return st


def test_structure(doc):
    assert len(doc["bodies"]) == 14
    pins = sum(len(j["bodies"]) - 1 for j in doc["joints"].values())
    assert 3 * len(doc["bodies"]) - 2 * pins == 2
    for name in PAPER_JOINTS:
        assert name in doc["points"], name
    assert doc["points"]["O1"] in ([0, 0], [0.0, 0.0])
    assert doc["points"]["O2"] == [-0.12, -0.15]
    assert set(doc["loops"]) == {"three_bar", "parallelogram_1", "five_bar", "parallelogram_2", "foot"}
    lv = doc["drivers"]["L3"]["levels"]
    assert lv["min"] < lv["avg"] < lv["max"]
    assert sorted(doc["drivers"]["L3"]["points"]) == ["B", "O2"]
    assert doc["drivers"]["crank"]["axle"] == "O1"
    for name, body in doc["bodies"].items():  # every length is a field, so `--set bodies.X.length=` works
        assert ("length" in body) if body["type"] == "bar" else ("lengths" in body), name
    # parallelogram 1 is exact: the tendon C-E is as long as the tibia side O2-F, the cannon side F-E as
    # the femur lever O2-C
    assert doc["bodies"]["tendon_CE"]["length"] == doc["bodies"]["tibia"]["lengths"][0]
    assert doc["bodies"]["cannon"]["lengths"][0] == doc["bodies"]["femur_lever"]["length"]


def test_validates_with_full_rank():
    out = json.loads(_cli("validate", YAML, "--json"))
    assert out["valid"] and out["mobility"] == 2 and out["mobility_after_drivers"] == 0
    assert out["rank"] == out["constraint_rows"] == out["coordinates"] == 42
    assert out["warnings"] == [] and out["redundant_constraints"] == []


def test_turns_fully_at_every_level(sweep):
    for lev in LEVELS:
        r = sweep[lev]
        assert r["status"] == "ok", lev
        crank = np.unwrap(np.arctan2(*(r["P"]["A"] - r["P"]["O1"]).T[::-1]))
        assert crank[-1] - crank[0] >= 2 * np.pi - 0.01, lev  # the last period is a whole turn
        assert r["metrics"]["constraint_violation_max"] < 1e-8


def test_looks_like_a_hind_limb(sweep):
    """Nothing far above the hip; stifle above hock above fetlock above toe; the tibia down and back in stance;
    no joint below the toe's lowest point; the toe lowest and moving backward in stance."""
    for lev in LEVELS:
        r = sweep[lev]
        P = r["P"]
        y = {k: v[:, 1] for k, v in P.items()}
        for n in P:
            assert np.all(y[n] < 0.05), (lev, n)
        assert np.all(y["F"] < O2[1] - 0.015), lev
        assert np.all(y["J"] < y["F"] - 0.02), lev
        assert np.all(y["G"] < y["J"] - 0.005), lev
        ylow = y["G"].min()
        for n in P:
            if n != "G":
                assert y[n].min() > ylow + 0.005, (lev, n)
        st = _stance(r)
        assert st.sum() > 10, lev
        assert np.all(P["F"][st, 0] > O2[0] + 0.005), lev  # the tibia runs down and back (+x) under load
        for n in P:
            if n != "G":
                assert np.all(y[n][st] > y["G"][st]), (lev, n)
        vx = np.gradient(P["G"][:, 0], r["t"])
        assert np.mean(vx[st] > 0) > 0.9, lev  # the horse faces -x: in stance the toe moves backward


def test_depth_grows_with_L3(sweep):
    """The paper's first gait finding: the toe reaches further below the stifle as L3 grows."""
    depth = [sweep[lev]["metrics"]["depth_below_pivot"] for lev in LEVELS]
    assert depth[0] < depth[1] < depth[2]
    assert depth[2] - depth[0] > 0.02


def test_a_real_toe_loop(sweep):
    """A stride and a step height of a walking leg at every level, one stance per cycle."""
    for lev in LEVELS:
        m = sweep[lev]["metrics"]
        assert m["stride_length"] > 0.09, lev
        assert m["step_height"] > 0.015, lev
        assert len(m["stance"]) == 1, lev

