"""Sweeps solved in groups that share one model, runs packed where they are computed, and the
results file's compression choices: none of them changes a number.

- the runs of a group (one parse, one compile, one LU plan) equal the same runs executed one by one
  (to 1e-12: only the pivot order of the shared LU plan differs);
- the groups depend on the sweep alone, so serial and `--jobs 2` write the same bits
  (tests/test_sweep.py) also when the sweep is large enough to be grouped;
- a packed run (`pack_run`, a sweep worker's) reads back exactly as the run written directly, and a
  file of packed runs is the file of direct runs; every `--compression` reads back the same bits.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from horseleg_cli.cli.app import app
from horseleg_cli.io.results import ResultsFile, ResultsWriter, pack_run
from horseleg_cli.simulation.run import RunOptions, RunRequest, execute
from horseleg_cli.simulation.sweep import group_size, grouped, parse_axis, plan, run_all, run_group

ROOT = Path(__file__).resolve().parents[1]
HORSE = ROOT / "mechanisms" / "horse_leg.yaml"
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
runner = CliRunner()


def _horse_plan(count: int, t_end: float = 0.4):
    text = HORSE.read_text()
    axes = [parse_axis("driver", f"L3=0.0951582761734:0.165460990836:{count}")]
    return text, plan(text, str(HORSE), axes, RunOptions(analysis="inverse", t_end=t_end))


def test_groups_depend_on_the_sweep_only_and_split_on_the_model():
    assert group_size(3) == 1 and group_size(16) == 2 and group_size(100) == 12 and group_size(10**6) == 16
    _, reqs = _horse_plan(24)
    groups = list(grouped(reqs, group_size(len(reqs))))
    assert [len(g.requests) for g in groups] == [3] * 8
    assert [r.index for g in groups for r in g.requests] == list(range(24))
    text = FOURBAR.read_text()  # a --set axis: other lengths of one topology, one group
    reqs = plan(text, str(FOURBAR), [parse_axis("set", "bodies.crank.length=0.02,0.025"),
                                     parse_axis("driver", "crank=0,10")], RunOptions(t_end=0.05))
    assert [[r.index for r in g.requests] for g in grouped(reqs, 4)] == [[0, 1, 2, 3]]
    other = plan(text, str(FOURBAR), [parse_axis("driver", "crank=0,10")], RunOptions(t_end=0.1))
    assert [[r.index for r in g.requests] for g in grouped([*reqs[:2], *other], 4)] == [[0, 1], [0, 1]]


def test_a_group_gives_the_runs_executed_one_by_one():
    text, reqs = _horse_plan(16)
    grouped_runs = run_all(reqs)  # groups of 2
    assert group_size(len(reqs)) == 2
    for request, result in zip(reqs, grouped_runs, strict=True):
        alone = execute(request)
        assert result.status == alone.status == "ok"
        assert result.record.attrs == alone.record.attrs
        assert result.record.datasets.keys() == alone.record.datasets.keys()
        for path, (arr, unit) in alone.record.datasets.items():
            got, got_unit = result.record.datasets[path]
            assert got_unit == unit
            scale = max(1.0, float(np.max(np.abs(arr)))) if arr.size else 1.0
            assert np.max(np.abs(got - arr), initial=0.0) <= 1e-12 * scale, path


def test_parallel_grouped_sweep_is_the_serial_one(tmp_path):
    outs = []
    for name, extra in (("serial.h5", []), ("jobs.h5", ["--jobs", "2"])):
        out = tmp_path / name
        res = runner.invoke(app, ["sweep", str(HORSE), "--l3", "0.0951582761734:0.165460990836:16", "--analysis",
                                  "inverse", "--t-end", "0.3", "--dt", "0.005", "-o", str(out), *extra])
        assert res.exit_code == 0, res.stderr
        outs.append(out)
    with ResultsFile(outs[0]) as a, ResultsFile(outs[1]) as b:
        assert a.run_names == b.run_names and len(a.run_names) == 16
        for run in a.run_names:
            assert a.run_attrs(run) == b.run_attrs(run)
            paths = [p for p, *_ in a.list_datasets(run)]
            assert paths == [p for p, *_ in b.list_datasets(run)]
            for p in paths:
                np.testing.assert_array_equal(a.dataset(run, p), b.dataset(run, p), err_msg=f"{run}/{p}")


def _run_record():
    text = FOURBAR.read_text()
    out = execute(RunRequest(text, str(FOURBAR), 3, "x", RunOptions(analysis="inverse", t_end=0.5)))
    return text, out.record


@pytest.mark.parametrize("compression", ["gzip", "lzf", "none"])
def test_a_packed_run_is_the_run_written_directly(tmp_path, compression):
    text, record = _run_record()
    packed = pickle.loads(pickle.dumps(pack_run(record, compression)))  # as a worker sends it
    assert packed.image is not None and packed.name == record.name
    assert set(packed.datasets) == set(record.datasets)
    for path, (arr, unit) in record.datasets.items():
        got, got_unit = packed.datasets[path]
        assert got_unit == unit and got.dtype == arr.dtype
        np.testing.assert_array_equal(got, arr, err_msg=path)
    files = {}
    for kind, rec in (("direct", record), ("packed", packed)):
        files[kind] = tmp_path / f"{kind}.h5"
        with ResultsWriter(files[kind], mechanism_text=text, command="t", software_version="t",
                           compression=compression) as w:
            w.add_run(rec)
    with ResultsFile(files["direct"]) as a, ResultsFile(files["packed"]) as b:
        assert a.run_names == b.run_names == [record.name]
        assert a.run_attrs(0) == b.run_attrs(0)
        assert a.list_datasets(0) == b.list_datasets(0)  # paths in order, shapes, dtypes, units
        for path, *_ in a.list_datasets(0):
            np.testing.assert_array_equal(a.dataset(0, path), b.dataset(0, path))
    with h5py.File(files["packed"], "r") as f:
        q = f[f"runs/{record.name}/bodies/crank/q"]
        assert q.compression == {"gzip": "gzip", "lzf": "lzf", "none": None}[compression]


def test_compression_option_reads_back_the_same_bits(tmp_path):
    data = {}
    for compression in ("gzip", "lzf", "none"):
        out = tmp_path / f"{compression}.h5"
        res = runner.invoke(app, ["simulate", str(FOURBAR), "--t-end", "0.2", "--compression", compression,
                                  "-o", str(out)])
        assert res.exit_code == 0, res.stderr
        with ResultsFile(out) as rf:
            data[compression] = {p: rf.dataset(0, p) for p, *_ in rf.list_datasets(0)}
    for compression in ("lzf", "none"):
        assert data[compression].keys() == data["gzip"].keys()
        for p in data["gzip"]:
            np.testing.assert_array_equal(data[compression][p], data["gzip"][p], err_msg=p)
    res = runner.invoke(app, ["simulate", str(FOURBAR), "--compression", "zip", "-o", str(tmp_path / "x.h5")])
    assert res.exit_code == 2 and "unknown --compression 'zip'" in res.stderr
    assert not (tmp_path / "x.h5").exists()


def test_a_group_is_one_closed_form_call_and_each_run_stops_as_alone(monkeypatch):
    """The four-bar whose crank cannot turn fully, swept over its L3 levels (some turn, some stop):
    the group's kinematic solves are one call of the closed-form solver over (runs x samples), and
    every run has the status, the samples and (to 1e-12) the datasets it has executed alone."""
    from stopping_mechanisms import LOCKING

    from horseleg_cli.core import constructive
    from horseleg_cli.simulation import run as run_module

    calls = []
    original = constructive.solve_runs

    def counted(*a, **kw):
        calls.append(len(a[3]))
        return original(*a, **kw)

    monkeypatch.setattr(constructive, "solve_runs", counted)
    reqs = plan(LOCKING, "locking.yaml", [parse_axis("driver", "L3=min,avg,max")],
                RunOptions(analysis="inverse", t_end=3.0, dt=2e-3))
    group = next(grouped(reqs, 3))
    solved, workspaces = run_module.solve_together(group.requests)
    (ws,) = workspaces.values()  # one model: the runs differ in their driver settings only
    assert sorted(solved) == [0, 1, 2] and calls == [3] and ws.decomposition.decomposable
    together = run_all(reqs)
    assert group_size(len(reqs)) == 1  # run_all solves them one by one: the same numbers
    statuses = set()
    for request, result in zip(reqs, together, strict=True):
        alone = execute(request)
        grouped_outcome = execute(request, workspace=ws, solved=solved[request.index])
        for got in (result, grouped_outcome):
            assert got.status == alone.status
            statuses.add(got.status)
        a, b = grouped_outcome.record, alone.record
        assert a.attrs == b.attrs and a.datasets.keys() == b.datasets.keys()
        calm = slice(0, max(0, b.attrs["samples"] - 30))  # efforts grow without bound at the dead point
        for path, (arr, _) in b.datasets.items():
            got = a.datasets[path][0]
            scale = max(1.0, float(np.max(np.abs(arr[calm])))) if arr[calm].size else 1.0
            assert np.max(np.abs(got[calm] - arr[calm]), initial=0.0) <= 1e-12 * scale, path
    assert "ok" in statuses and statuses - {"ok"}


def test_a_group_of_other_lengths_is_one_call_and_gives_the_runs_executed_one_by_one(monkeypatch):
    """A --set sweep of the horse leg's crank length (one topology, three models) and its L3 levels:
    one closed-form call for the group, and every run as executed alone, to 1e-12 of its size."""
    from horseleg_cli.core import constructive

    calls = []
    original = constructive.solve_runs
    monkeypatch.setattr(constructive, "solve_runs", lambda *a, **kw: calls.append(len(a[3])) or original(*a, **kw))
    text = HORSE.read_text()
    axes = [parse_axis("set", "bodies.crank.length=0.0247,0.0249,0.0251"), parse_axis("driver", "L3=min,max")]
    reqs = plan(text, str(HORSE), axes, RunOptions(analysis="inverse", t_end=0.3))
    group = next(grouped(reqs, 6))
    assert len(group.requests) == 6
    results = list(run_group(group))
    assert calls == [6]
    for request, result in zip(reqs, results, strict=True):
        alone = execute(request)
        assert result.status == alone.status == "ok"
        assert result.record.attrs == alone.record.attrs
        for path, (arr, _) in alone.record.datasets.items():
            got = result.record.datasets[path][0]
            scale = max(1.0, float(np.max(np.abs(arr)))) if arr.size else 1.0
            assert np.max(np.abs(got - arr), initial=0.0) <= 1e-12 * scale, path


def test_every_reader_works_on_a_sweep_stored_by_default(tmp_path):
    """A sweep member keeps the motion by default (no body rates, no joint reactions: half the bytes)
    and says so (`store`); summary, every plot kind, animate, export and a check's path target read
    such a file; `--store all` keeps every dataset, the same numbers."""
    import json

    import yaml

    from horseleg_cli.cli.app import app
    from horseleg_cli.simulation.run import stored

    # the shipped horse on a coarser grid (a cycle in 400 samples, not 4000): what is kept, and that
    # every reader reads it, does not depend on how many samples there are
    horse = tmp_path / "horse_leg.yaml"
    horse.write_text(HORSE.read_text().replace("\n  dt: 0.001\n", "\n  dt: 0.01\n", 1))
    assert "\n  dt: 0.01\n" in horse.read_text()
    files = {}
    for store in ("motion", "all"):
        out = tmp_path / f"{store}.h5"
        extra = [] if store == "motion" else ["--store", "all"]
        res = runner.invoke(app, ["sweep", str(horse), "--l3", "0.0951582761734:0.165460990836:2", "--analysis",
                                  "inverse", "-o", str(out), *extra])
        assert res.exit_code == 0, res.stderr
        files[store] = out
    with ResultsFile(files["motion"]) as lean, ResultsFile(files["all"]) as full:
        for run in full.run_names:
            assert (lean.run_attrs(run)["store"], full.run_attrs(run)["store"]) == ("motion", "all")
            everything = [p for p, *_ in full.list_datasets(run)]
            kept = [p for p, *_ in lean.list_datasets(run)]
            assert kept == list(stored(dict.fromkeys(everything), "motion"))
            assert not any(p.endswith(("/qd", "/qdd", "/reaction")) for p in kept)
            assert any(p.startswith("bodies/") for p in kept) and any(p.endswith("/effort") for p in kept)
            for p in kept:
                np.testing.assert_array_equal(lean.dataset(run, p), full.dataset(run, p), err_msg=p)
    assert files["motion"].stat().st_size < 0.7 * files["all"].stat().st_size
    lean = str(files["motion"])
    summary = runner.invoke(app, ["summary", lean, "--json"])
    assert summary.exit_code == 0, summary.stderr
    assert len(json.loads(summary.stdout)["runs"]) == 2
    res = runner.invoke(app, ["plot", lean, "--kind", "all", "-o", str(tmp_path / "figures")])
    assert res.exit_code == 0, res.stderr
    assert {p.stem.split("_")[-1] for p in (tmp_path / "figures").iterdir()} >= {"mechanism", "trajectory",
                                                                                  "kinematics", "torque", "metrics"}
    res = runner.invoke(app, ["animate", lean, "-o", str(tmp_path / "cycle.gif"), "--frames", "4"])
    assert res.exit_code == 0, res.stderr
    res = runner.invoke(app, ["export", lean, "--csv", str(tmp_path / "csv")])
    assert res.exit_code == 0, res.stderr
    assert list((tmp_path / "csv").rglob("*.csv"))
    targets = tmp_path / "targets.yaml"
    targets.write_text(yaml.safe_dump({"schema_version": 1, "targets": [
        {"path": {"point": "G", "reference": str(files["motion"]), "run": 1}, "tolerance": 1e-6,
         "drivers": {"L3": 0.165460990836}, "analysis": "inverse"}]}))
    res = runner.invoke(app, ["check", str(horse), "--targets", str(targets)])
    assert res.exit_code == 0, res.stdout + res.stderr
