"""tools/horse_leg_screens.py: the torque window and the cannon-drive screen behind the horse-leg
model doc's section 6. Their geometry and bookkeeping are checked against the fitting script's own
solver; the screens themselves (minutes of differential evolution) are not run here."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_tool


@pytest.fixture(scope="module")
def screens():
    return load_tool("horse_leg_screens")


def test_windows_of_a_periodic_mask(screens):
    deg = np.arange(0.0, 360.0, 10.0)
    mask = (deg >= 300) | (deg < 50)  # wraps through 0
    assert screens._windows(mask, deg) == [[300.0, 50.0]]
    mask = (deg >= 100) & (deg < 200)
    assert screens._windows(mask, deg) == [[100.0, 200.0]]
    assert screens._windows(np.ones_like(deg, bool), deg) == [[0.0, 360.0]]
    assert screens._windows(np.zeros_like(deg, bool), deg) == []


def test_frame_and_lower_leg_split_the_whole_torque(screens):
    """The two body groups partition the mechanism, and the body list is restored afterwards."""
    R = screens.R
    before = list(R.BODIES)
    out = screens.torque_window(n_theta=360)
    assert R.BODIES == before
    names = {b[0] for b in R.BODIES}
    assert set(out["frame_bodies"]) | set(out["lower_bodies"]) == names
    assert not set(out["frame_bodies"]) & set(out["lower_bodies"])
    _, _, theta, _, pts = screens._shipped_points(R.YAML_PATH, 360)
    whole = R.energy_torque(pts, theta[1] - theta[0])[0]
    for i, lev in enumerate(R.LEVELS):
        r = out["levels"][lev]
        stance = R.events(pts["G"][0, i, :, 1], theta[1])
        split = r["stance_mean_frame_Nm"] + r["stance_mean_lower_Nm"]
        assert split == pytest.approx(whole[i][stance].mean(), abs=1e-12)
        assert 0.0 <= r["stance_in_negative_window"] <= 1.0


def test_screen_geometry_reproduces_the_shipped_leg(screens):
    """With the anchor put back on the pin C of the rocker (u = 1, v = 0 in the frame O2 -> C) and
    the shipped lengths, the screen's lower leg is the shipped one."""
    R = screens.R
    x, br, _, _, _ = R.read_yaml(R.YAML_PATH)
    g = R.derived(x[:, None])
    s = screens.LowerLegScreen("rocker", br["J"])
    Z = np.array([[1.0], [0.0], g["FJ"], g["CJ"], g["iu"], g["iv"], g["gu"], g["gv"]], float)
    pts, h2, _ = s.points(Z)
    assert np.all(h2 > 0)
    _, _, _, _, shipped = screens._shipped_points(R.YAML_PATH, screens.N_SCREEN)
    for n in "GHIJ":
        assert np.allclose(pts[n][0], shipped[n][0], atol=1e-12), n


def test_a_ground_anchor_ties_the_toe_to_the_tibia_angle(screens):
    """Section 6's reason the ground anchor is no leg: with the cord hung from the trunk frame, the
    toe is a function of the tibia angle alone, so it retraces one curve (no loop area) and samples
    with the same tibia angle, at any crank angle or L3, have the same toe."""
    R = screens.R
    s = screens.LowerLegScreen("ground", -1)
    Z = np.array([[0.6588], [-0.1536], [0.0437], [0.1881], [-1.1492], [0.0924], [0.0199], [0.1407]])
    pts, h2, _ = s.points(Z)
    assert np.all(h2 > 0)
    phi = np.unwrap(R.ang(pts["F"][0] - R.O2).ravel())
    toe = pts["G"][0].reshape(-1, 2)
    order = np.argsort(phi)
    dphi = np.diff(phi[order])
    dtoe = np.linalg.norm(np.diff(toe[order], axis=0), axis=-1)
    close = dphi < 1e-3
    assert close.sum() > 10
    assert np.all(dtoe[close] <= 0.5 * dphi[close] + 1e-12)  # |d toe / d phi| is at most ~0.5 m/rad
    cost, d = s.cost(Z, detail=True)
    assert max(d["loop_area_rel"]) < 1e-3  # sampling slivers only; the shipped toe has 0.18-0.56
