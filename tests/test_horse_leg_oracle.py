"""Both shipped horse legs against the closed-form oracle of tests/oracles/horse_leg.py: the product's
Newton solve and inverse dynamics on one side, the dyad chain and the energy method on the other.

The oracle reads each file with pyyaml only. Measured (one crank period, dt 1 ms, L3 at min, avg and
max): every named point within 4e-15 m of the dyad chain, and the crank effort within 4e-12 of the
largest |tau| (0.17-0.28 N m) of the energy-method torque. The tolerances below leave room for a
different solver, not for a different answer.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from oracles import horse_leg as oracle
from typer.testing import CliRunner

from horseleg_cli.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
FILES = ("horse_leg", "horse_leg_gait")
LEVELS = ("min", "avg", "max")
POSITION_TOL = 1e-10  # m
TORQUE_TOL = 1e-9  # of the largest |tau| of the run


@pytest.fixture(scope="module", params=FILES)
def leg(request):
    return oracle.read(ROOT / "mechanisms" / f"{request.param}.yaml")


@pytest.fixture(scope="module")
def product_runs(leg, tmp_path_factory):
    """`horseleg sweep --l3 min,avg,max --analysis inverse` over one crank period: per level, the
    driver value the run used, its times, every point's path and the crank effort."""
    h5 = tmp_path_factory.mktemp(leg.name) / "sweep.h5"
    r = CliRunner().invoke(app, ["sweep", str(ROOT / "mechanisms" / f"{leg.name}.yaml"), "--l3", "min,avg,max",
                                 "--analysis", "inverse", "--t-end", "3.1416", "--dt", "0.001", "-o", str(h5)])
    assert r.exit_code == 0, r.stderr
    out = {}
    with h5py.File(h5, "r") as f:
        for run in f["runs"].values():
            out[run.attrs["L3_level"]] = dict(
                L3=float(run.attrs["L3"]), t=run["time"][:], effort=run["drivers/crank/effort"][:],
                points={p: run[f"points/{p}/position"][:] for p in leg.reference})
    assert set(out) == set(LEVELS)
    return out


def test_the_oracle_draws_the_files_reference_pose(leg):
    drawn = float(np.hypot(*(leg.reference["B"] - leg.reference["O2"])))  # the L3 level the pose is drawn at
    assert min(abs(v - drawn) for v in leg.levels.values()) < 1e-9
    P, h2, _ = oracle.solve(leg, np.array([0.0]), drawn)
    assert all(v > 0 for v in h2.values())
    for name, xy in leg.reference.items():
        assert np.abs(P[name][0] - xy).max() < 1e-12, name


@pytest.mark.parametrize("level", LEVELS)
def test_product_positions_agree_with_the_dyad_chain(leg, product_runs, level):
    run = product_runs[level]
    assert run["L3"] == pytest.approx(leg.levels[level], abs=1e-15)
    P, h2, _ = oracle.solve(leg, leg.omega * run["t"], run["L3"])
    assert all(np.all(v > 0) for v in h2.values())
    for name, path in run["points"].items():
        assert np.abs(path - P[name]).max() < POSITION_TOL, name


@pytest.mark.parametrize("level", LEVELS)
def test_product_crank_effort_is_the_energy_method_torque(leg, product_runs, level):
    """tau = d(T + V)/d(theta): L3 is constant in a run, so the crank alone feeds the energy."""
    run = product_runs[level]
    tau = oracle.crank_torque(leg, run["L3"], leg.omega * run["t"])
    assert np.abs(run["effort"] - tau).max() < TORQUE_TOL * np.abs(tau).max()


def test_the_energy_method_converges(leg):
    """The spectral derivatives have converged at the default grid: doubling it changes nothing."""
    theta = np.linspace(0, 2 * np.pi, 500, endpoint=False)
    for level in LEVELS:
        coarse = oracle.crank_torque(leg, leg.levels[level], theta)
        fine = oracle.crank_torque(leg, leg.levels[level], theta, n=512)
        assert np.abs(coarse - fine).max() < 1e-11 * np.abs(fine).max(), level
