"""The shipped horse-leg mechanism: structure, names, mobility and loops, read from the YAML itself.

Fast (< 1 s) and independent of the core solver; the kinematic agreement with the fitting script is
checked against the script's own dyad solver.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import assert_points_agree_with_lengths, load_tool

ROOT = Path(__file__).resolve().parent.parent
YAML = ROOT / "mechanisms" / "horse_leg.yaml"
PAPER_JOINTS = ("O1", "O2", "A", "B", "C", "D", "E", "F", "G", "H", "I", "J")


@pytest.fixture(scope="module")
def doc():
    return yaml.safe_load(YAML.read_text())


@pytest.fixture(scope="module")
def tool():
    return load_tool("reconstruct_horse_leg")


def test_header_and_schema_version(doc):
    assert YAML.read_text().splitlines()[0] == "# yaml-language-server: $schema=../horseleg.schema.json"
    assert doc["schema_version"] == 1
    assert doc["units"] == {"length": "m", "angle": "deg", "mass": "kg"}


def test_validates_against_the_schema(doc):
    from horseleg_cli.spec.schema import MechanismSpec

    MechanismSpec.model_validate(doc)


def test_fourteen_moving_bodies_and_named_joints(doc):
    assert len(doc["bodies"]) == 14
    assert "ground" not in doc["bodies"]
    for name in PAPER_JOINTS:
        assert name in doc["points"], name
    for name in PAPER_JOINTS:
        if name != "G":  # the toe is a point on the hoof, not a pin
            assert name in doc["joints"], name
    assert sorted(doc["ground"]) == ["O1", "O2"]
    assert doc["points"]["O1"] == [0.0, 0.0]
    assert doc["points"]["O2"] == [-0.12, -0.15]
    assert doc["end_effector"] == "G"
    assert doc["reference_point"] == "O2"


def test_mobility_two_before_the_drivers(doc):
    pins = 0
    for joint in doc["joints"].values():
        assert joint["type"] == "revolute"
        assert len(joint["bodies"]) >= 2
        pins += len(joint["bodies"]) - 1
    assert pins == 20
    assert 3 * len(doc["bodies"]) - 2 * pins == 2
    assert len(doc["drivers"]) == 2


def test_drivers(doc):
    crank = doc["drivers"]["crank"]
    assert crank["type"] == "rotational" and crank["axle"] == "O1" and crank["pin"] == "A"
    assert crank["function"]["type"] == "linear"
    assert crank["function"]["value"] == 0.0
    assert math.isclose(crank["function"]["rate"], math.degrees(2.0), rel_tol=1e-12)
    ax, ay = doc["points"]["A"]
    assert ax > 0 and abs(ay) < 1e-12  # crank pin on +x of O1 at t = 0
    l3 = doc["drivers"]["L3"]
    assert l3["type"] == "distance" and sorted(l3["points"]) == ["B", "O2"]
    lv = l3["levels"]
    assert set(lv) == {"min", "avg", "max"} and lv["min"] < lv["avg"] < lv["max"]
    assert l3["level"] == "avg"
    b, o2 = np.array(doc["points"]["B"]), np.array(doc["points"]["O2"])
    assert math.isclose(float(np.linalg.norm(b - o2)), lv["avg"], rel_tol=0, abs_tol=1e-9)


def test_reference_pose_is_consistent_with_the_lengths(doc):
    assert_points_agree_with_lengths(doc, tol=1e-9)


def test_loops_declared(doc):
    loops = doc["loops"]
    assert set(loops) == {"three_bar", "parallelogram_1", "five_bar", "parallelogram_2", "foot"}
    assert loops["three_bar"]["joints"] == ["O1", "A", "B", "O2"]
    assert loops["five_bar"]["joints"] == ["O1", "A", "D", "C", "O2"]
    assert loops["parallelogram_1"]["joints"][:4] == ["O2", "F", "E", "C"]
    assert loops["parallelogram_2"]["joints"] == ["I", "F", "J", "H"]
    assert loops["foot"]["joints"] == ["J", "H", "G"]
    for loop in loops.values():
        assert loop.get("input") and loop.get("output")
        for name in loop["input"] + loop["output"] + loop["joints"]:
            assert name in doc["points"]


def test_parallelograms_exact_with_long_sides_as_in_the_paper(doc):
    P = {k: np.array(v, float) for k, v in doc["points"].items()}
    d = lambda a, b: float(np.linalg.norm(P[a] - P[b]))  # noqa: E731
    for a, b, c, e in (("O2", "F", "E", "C"), ("I", "F", "J", "H")):
        assert math.isclose(d(a, b), d(c, e), abs_tol=1e-9)  # long sides a = c
        assert math.isclose(d(b, c), d(e, a), abs_tol=1e-9)  # short sides b = d
        assert d(a, b) > d(b, c)  # 'lsls'


def test_assembles_and_turns_at_every_l3(doc, tool):
    """Dense L3 set x full crank turn: every dyad closes, away from singular configurations."""
    x, br, defs, par, _ = tool.read_yaml(YAML)
    assert max(abs(v) for v in par.values()) < 1e-12
    g = tool.derived(x[:, None])
    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    L3 = np.linspace(float(g["L3min"][0]), float(g["L3max"][0]), 21)[None, :]
    pts, margins, h2 = tool.solve(x[:, None], theta, L3, br)
    for k in h2:
        assert np.all(h2[k] > 0), k
        assert np.degrees(np.arcsin(np.min(margins[k]))) > 10.0, k
    # the solver reproduces the reference pose of the file (crank 0, L3 avg)
    pts0, _, _ = tool.solve(x[:, None], np.array([0.0]), np.array([[doc["drivers"]["L3"]["levels"]["avg"]]]), br)
    for n in "ABCDEFGHIJ":
        assert np.allclose(pts0[n][0, 0, 0], doc["points"][n], atol=1e-9), n


def test_depth_bound_is_consistent(tool):
    """The depth bound of docs/horse_leg_model.md §6: the shipped toe is one member of the relaxed
    family, so its own worst depth error cannot be below the bound; the physical family is a subset
    of the relaxed one, and dropping the avg level can only help."""
    x, br, _, _, _ = tool.read_yaml(YAML)
    tool.BRANCHES.update(br)
    b = tool.depth_bound(x, n_samples=8000)
    g = tool.derived(x[:, None])
    theta = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    L3 = np.array([[float(g["L3min"][0]), float(g["L3avg"][0]), float(g["L3max"][0])]])
    pts, _, _ = tool.solve(x[:, None], theta, L3, br)
    depth = tool.O2[1] - pts["G"][0, :, :, 1].min(-1)
    shipped = float(np.max(np.abs(depth / np.array(tool.DEPTH) - 1)))
    relaxed, physical = b["relaxed"]["worst_relative_error"], b["physical"]["worst_relative_error"]
    assert relaxed <= shipped + 1e-9
    assert relaxed <= physical + 1e-9
    assert b["relaxed_min_max"]["worst_relative_error"] <= relaxed + 1e-9
    assert relaxed > 0.10  # the paper's three depths are out of reach of this geometry's angle histories


def test_v2_attempt_patch_still_applies(tmp_path):
    """docs/horse_leg_attempts/ promises that its v2 patch applies to the fitting script and tests it
    was written against (their blobs, named by the patch's `index` lines, are in the history since the
    script shrank to its solver); keep that promise true (it had silently gone stale once)."""
    import re
    import shutil
    import subprocess

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs a git checkout")
    patch = ROOT / "docs" / "horse_leg_attempts" / "v2_reconstruct.patch"
    pre_images = re.findall(r"^diff --git a/(\S+) .*\nindex ([0-9a-f]+)\.\.", patch.read_text(), re.M)
    assert len(pre_images) == 2
    for name, blob in pre_images:
        r = subprocess.run(["git", "cat-file", "blob", blob], cwd=ROOT, capture_output=True)
        if r.returncode != 0:
            pytest.skip("a shallow clone: the patch's pre-images are not in it")
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(r.stdout)
    r = subprocess.run(["git", "apply", "--check", str(patch)], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_the_product_agrees_with_the_closed_form_solver_and_the_energy_method(tool, tmp_path):
    """An inverse-dynamics sweep over the three L3 levels (one crank period, dt 1 ms) against the
    reconstruction tool's closed-form dyads at the same crank angles, and the crank effort against
    the energy-method torque tau = d(T + V)/d(theta) on 3600 crank angles (L3 does no work)."""
    import subprocess
    import sys

    h5 = tmp_path / "horse.h5"
    r = subprocess.run([sys.executable, "-m", "horseleg_cli", "sweep", str(YAML), "--l3", "min,avg,max",
                        "--analysis", "inverse", "--t-end", "3.1416", "--dt", "0.001", "-o", str(h5)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from horseleg_cli.io.results import ResultsFile

    x, branches, _, _, _ = tool.read_yaml(YAML)
    X = np.asarray(x, float)[:, None]
    g = tool.derived(X)
    fine = np.linspace(0, 2 * np.pi, 3600, endpoint=False)
    with ResultsFile(h5) as rf:
        assert len(rf.run_names) == 3
        for i, (run, level) in enumerate(zip(rf.run_names, ("L3min", "L3avg", "L3max"), strict=True)):
            t = rf.dataset(run, "time")
            L3 = np.array([[float(g[level][0])]])
            pts, _, _ = tool.solve(X, 2.0 * t, L3, branches)
            for name in "ABCDEFGHIJ":
                assert np.abs(rf.dataset(run, f"points/{name}/position") - pts[name][0, 0]).max() < 1e-12, name
            P, _, _ = tool.solve(X, fine, L3, branches)
            tau = tool.energy_torque(P, fine[1] - fine[0])[0][0]
            effort = rf.dataset(run, "drivers/crank/effort")
            assert np.abs(effort - np.interp(2.0 * t, fine, tau, period=2 * np.pi)).max() < 3e-6 * np.abs(tau).max(), i
