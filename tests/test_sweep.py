"""Sweeps: value expansion, combination order, serial = process pool = Dask, failures recorded."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode, HorselegError, SpecError
from horseleg_cli.simulation.run import RunOptions
from horseleg_cli.simulation.sweep import parse_axis, plan, run_all

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
runner = CliRunner()

# A four-bar whose rocker is a distance driver "L3" from Q to B, with declared levels (in mm).
LEVELS = """
schema_version: 1
units: {length: mm, angle: deg, mass: kg}
points: {O: [0, 0], Q: [400, 0], A: [100, 0], B: [304.17, 284.28]}
ground: [O, Q]
bodies:
  crank: {type: bar, points: [O, A], length: 100, density: 0.001}
  coupler: {type: bar, points: [A, B], length: 350, density: 0.001}
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, coupler]}
drivers:
  crank: {type: rotational, axle: O, pin: A, function: {type: linear, value: 0, rate: 114.59155902616465}}
  L3: {type: distance, points: [Q, B], levels: {min: 280, avg: 300, max: 320}, level: avg}
end_effector: B
reference_point: Q
analysis: {t_end: 3.141592653589793, dt: 0.002}
"""


def test_values_expand_levels_numbers_and_ranges():
    a = parse_axis("driver", "L3=min,0.3,1:2:3")
    assert a.values == ("min", 0.3, 1.0, 1.5, 2.0)
    with pytest.raises(SpecError, match="start:stop:count"):
        parse_axis("set", "x=1:2:z")
    with pytest.raises(SpecError, match="NAME=V1"):
        parse_axis("driver", "L3")


def test_combinations_come_in_command_line_order(tmp_path):
    axes = [parse_axis("driver", "L3=min,max"), parse_axis("set", "bodies.crank.length=90,100")]
    reqs = plan(LEVELS, "levels.yaml", axes, RunOptions())
    labels = [r.label for r in reqs]
    assert labels == ["L3=min,bodies.crank.length=90", "L3=min,bodies.crank.length=100",
                      "L3=max,bodies.crank.length=90", "L3=max,bodies.crank.length=100"]
    assert [r.index for r in reqs] == [0, 1, 2, 3]


def test_bad_level_and_bad_set_fail_before_running():
    with pytest.raises(SpecError, match=r"levels: min, avg, max"):
        plan(LEVELS, "levels.yaml", [parse_axis("driver", "L3=mid")], RunOptions())
    with pytest.raises(SpecError, match=r"no field"):
        plan(LEVELS, "levels.yaml", [parse_axis("set", "bodies.crank.lenght=1")], RunOptions())
    with pytest.raises(SpecError, match=r"no driver named 'L4'"):
        plan(LEVELS, "levels.yaml", [parse_axis("driver", "L4=min")], RunOptions())


def _datasets(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and name.startswith("runs/"):
                out[name] = obj[()]
        f.visititems(visit)
        out["sweep"] = {k: f["sweep"][k][()] for k in f["sweep"]}
    return out


def _sweep(tmp_path, name, *extra):
    (tmp_path / "levels.yaml").write_text(LEVELS)
    out = tmp_path / name
    res = runner.invoke(app, ["sweep", str(tmp_path / "levels.yaml"), "--l3", "min,avg,max",
                              "--analysis", "inverse", "-o", str(out), *extra])
    assert res.exit_code == 0, res.stderr
    return out


def test_serial_and_parallel_sweeps_are_identical(tmp_path):
    a = _datasets(_sweep(tmp_path, "serial.h5"))
    b = _datasets(_sweep(tmp_path, "parallel.h5", "--jobs", "2"))
    assert a.keys() == b.keys()
    for k in a:
        if k == "sweep":
            for col in a[k]:
                np.testing.assert_array_equal(a[k][col], b[k][col])
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_sweep_runs_hold_their_levels_in_si(tmp_path):
    out = _sweep(tmp_path, "s.h5")
    with h5py.File(out, "r") as f:
        names = sorted(f["runs"])
        assert names == ["0000_L3=min", "0001_L3=avg", "0002_L3=max"]
        for name, level, value in zip(names, ("min", "avg", "max"), (0.28, 0.30, 0.32), strict=True):
            run = f["runs"][name]
            assert run.attrs["L3_level"] == level and abs(run.attrs["L3"] - value) < 1e-15
            d = run["points/B/position"][()] - run["points/Q/position"][()]
            assert np.abs(np.hypot(d[:, 0], d[:, 1]) - value).max() < 1e-12
        table = f["sweep"]
        assert [x.decode() if isinstance(x, bytes) else x for x in table["run"][()]] == names
        assert np.all(np.diff(table["step_height"][()]) != 0)


def test_failed_combination_is_recorded_and_the_sweep_goes_on(tmp_path):
    # a crank too long for the coupler and rocker: that combination cannot turn (lock-up); the sweep
    # writes both runs and exits 6, as `simulate` of the failing run does
    (tmp_path / "levels.yaml").write_text(LEVELS)
    out = tmp_path / "f.h5"
    res = runner.invoke(app, ["sweep", str(tmp_path / "levels.yaml"), "--set", "bodies.crank.length=100,260",
                              "-o", str(out)])
    assert res.exit_code == ExitCode.NUMERICAL, res.stderr
    with h5py.File(out, "r") as f:
        status = [s.decode() if isinstance(s, bytes) else s for s in f["sweep"]["status"][()]]
    assert status[0] == "ok" and status[1] in ("lockup", "error", "branch_jump"), status
    assert "did not finish" in res.stderr


def test_dask_local_cluster_gives_the_serial_results(tmp_path):
    import distributed  # a test dependency (pyproject [test]): missing, it must fail, not skip
    (tmp_path / "levels.yaml").write_text(LEVELS)
    axes = [parse_axis("driver", "L3=min,max")]
    reqs = plan(LEVELS, "levels.yaml", axes, RunOptions(analysis="inverse"))
    serial = run_all(reqs)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = run_all(reqs, scheduler=cluster.scheduler_address)
        via_cli = _sweep(tmp_path, "dask.h5", "--scheduler", cluster.scheduler_address)
    serial_file = _datasets(_sweep(tmp_path, "serial.h5"))
    dask_file = _datasets(via_cli)
    for k in serial_file:
        if k != "sweep":
            np.testing.assert_array_equal(serial_file[k], dask_file[k], err_msg=k)
    assert [r.index for r in remote] == [0, 1]
    for a, b in zip(serial, remote, strict=True):
        assert a.status == b.status == "ok"
        for key in a.record.datasets:
            np.testing.assert_array_equal(a.record.datasets[key][0], b.record.datasets[key][0], err_msg=key)


def test_ranges_are_linspace_bit_for_bit_without_being_expanded():
    from horseleg_cli.simulation.sweep import LinearRange

    for start, stop, count in [(0.1, 0.2, 7), (-3.0, 5.5, 1000), (1.0, 1.0, 3), (0.3, 0.1, 2), (2.0, 9.0, 1)]:
        assert list(LinearRange(start, stop, count)) == np.linspace(start, stop, count).tolist()


def test_a_huge_plan_is_counted_and_indexed_without_being_built():
    from horseleg_cli.simulation import budget

    axes = [parse_axis("set", "bodies.crank.length=90:110:10000"), parse_axis("driver", "L3=min,avg,295:305:1000")]
    with budget.limits(budget.Budget(max_runs=10**8)):
        reqs = plan(LEVELS, "levels.yaml", axes, RunOptions())
    assert len(reqs) == 10000 * 1002
    last = reqs[-1]
    assert last.index == len(reqs) - 1 and last.label == "bodies.crank.length=110,L3=305"  # numbers at 12 digits
    assert reqs[1003].label == f"bodies.crank.length={float(np.linspace(90, 110, 10000)[1]):.12g},L3=avg"
    with pytest.raises(HorselegError, match="10,020,000 combinations"):
        plan(LEVELS, "levels.yaml", axes, RunOptions())  # the default budget: 10,000 runs
