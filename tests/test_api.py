"""The Python API (`import horseleg_cli as hl`): the contract's example works; a run, a sweep, a
summary, a classification, a check and a fit made from Python are the command line's, to the bit
(every dataset compared with np.array_equal, every run attribute, every JSON document); the
four-bar's positions agree with an independent closed form; errors are the typed exceptions."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import horseleg_cli as hl
from horseleg_cli.cli.app import app
from horseleg_cli.cli.console import clean_json
from horseleg_cli.errors import (
    ExitCode,
    InputFileError,
    ResultsFileError,
    SpecError,
    UsageError,
)
from horseleg_cli.io.results import ResultsFile

ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = ROOT / "mechanisms"
JANSEN = MECHANISMS / "theo_jansen.yaml"
FOURBAR = MECHANISMS / "fourbar_crank_rocker.yaml"
HORSE = MECHANISMS / "horse_leg.yaml"
runner = CliRunner()


def cli(*args, code: int = 0):
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == code, f"exit {res.exit_code}, wanted {code}: {res.stderr}"
    return res


def cli_json(*args, code: int = 0) -> dict:
    return json.loads(cli(*args, "--json", code=code).stdout)


def as_json(obj):
    """What `--json` would print for obj (NaN as null, numpy as Python)."""
    return json.loads(json.dumps(clean_json(obj)))


def same_value(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return type(a) is type(b) and a == b


def assert_same_run(res, rf: ResultsFile, name: str) -> None:
    """Every dataset bit for bit, with its unit, and every attribute, of `res` and the file's run."""
    assert res.name == name
    listed = {p: u for p, _, _, u in rf.list_datasets(name)}
    assert set(res.datasets) == set(listed)
    for path, unit in listed.items():
        assert np.array_equal(res[path], rf.dataset(name, path)), path
        assert res[path].dtype == rf.dataset(name, path).dtype, path
        assert res.unit(path) == unit, path
    stored = rf.run_attrs(name)
    assert set(res.attrs) == set(stored)
    for key, value in stored.items():
        assert same_value(res.attrs[key], value), (key, res.attrs[key], value)


# ----------------------------------------------------------------------------- the contract
def test_the_contract_example_works(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mechanisms").symlink_to(MECHANISMS)
    (tmp_path / "t.yaml").write_text(
        "schema_version: 1\n"
        "parameters: {bodies.crank.length: [14.0, 16.0]}\n"
        "search: {method: local, polish_iterations: 2, compass_steps: 2}\n"
        "targets:\n  - {metric: stride_length, value: 0.068, tolerance: 0.002}\n")
    mech = hl.load("mechanisms/theo_jansen.yaml", set={"bodies.crank.length": 15.0})
    assert hl.loads(mech.text).name == mech.name == "theo_jansen"
    res = hl.simulate(mech, analysis="inverse", dt=1e-3, t_end=3.0)
    assert res.status == "ok"
    assert res.time.shape == (3001,) and res.time[-1] == 3.0
    assert res.point("foot").position.shape == (3001, 2)
    assert res.driver("crank").effort.shape == (3001,)
    assert isinstance(res.metrics(), dict)  # {}: 3 s is shorter than one crank period (pi s)
    assert res.save("j.h5") == Path("j.h5")
    runs = hl.sweep(hl.load(HORSE), drivers={"L3": ["min", "avg", "max"]}, analysis="inverse", jobs=1)
    assert [r.name for r in runs] == ["0000_L3=min", "0001_L3=avg", "0002_L3=max"]
    assert all(r.status == "ok" for r in runs)
    f = hl.open("j.h5")
    assert np.array_equal(f.runs[0].point("foot").position, res.point("foot").position)
    f.close()
    assert set(hl.classify(mech)) >= {"loops", "notes"}
    assert hl.check(["mechanisms/"])["passed"] is True
    fr = hl.fit(mech, targets="t.yaml", seed=0, jobs=1)
    assert set(fr.parameters) == {"bodies.crank.length"} and 14.0 <= fr.parameters["bodies.crank.length"] <= 16.0
    assert fr.cost >= 0 and fr.text.startswith("# yaml-language-server") and "Fitted by" in fr.text
    assert hl.loads(fr.text).spec.bodies["crank"].length == pytest.approx(fr.parameters["bodies.crank.length"])
    assert not Path("j2.h5").exists() and sorted(p.name for p in tmp_path.iterdir()) == ["j.h5", "mechanisms",
                                                                                         "t.yaml"]


def test_a_mechanism_knows_its_names_and_set_makes_a_new_one():
    mech = hl.load(HORSE)
    assert mech.points[:2] == ("O1", "O2") and "crank" in mech.drivers and "L3" in mech.drivers
    assert set(mech.levels["L3"]) == {"min", "avg", "max"}
    assert mech.bodies == tuple(mech.spec.bodies) and mech.joints == tuple(mech.spec.joints)
    fourbar = hl.load(FOURBAR)
    longer = fourbar.with_set({"bodies.crank.length": 0.11})
    assert longer is not fourbar and fourbar.overrides == ()
    assert longer.spec.bodies["crank"].length == 0.11 and fourbar.spec.bodies["crank"].length == 0.10
    assert longer.model.n_bodies == 3 and longer.text == fourbar.text
    assert hl.load(FOURBAR, set=["bodies.crank.length=0.11"]).spec == longer.spec


# ---------------------------------------------------------------------- the CLI's numbers
@pytest.mark.parametrize("args", [
    dict(analysis="inverse"),
    dict(analysis="kinematic", t_end=10.0),  # 10 001 samples: solved and streamed in two segments
    dict(analysis="dynamic", integrator="rk4", t_end=0.5, alpha=10.0),
])
def test_simulate_in_memory_is_the_command_line_to_the_bit(tmp_path, args):
    flags = [x for k, v in args.items() for x in (f"--{k.replace('_', '-')}", v)]
    cli("simulate", FOURBAR, "-o", tmp_path / "cli.h5", *flags)
    res = hl.simulate(hl.load(FOURBAR), **args)
    streamed = hl.simulate(FOURBAR, output=tmp_path / "api.h5", **args)
    with ResultsFile(tmp_path / "cli.h5") as rf:
        (name,) = rf.run_names
        assert_same_run(res, rf, name)
        assert_same_run(streamed, rf, name)
    with ResultsFile(tmp_path / "api.h5") as rf:
        assert_same_run(res, rf, name)


def test_metrics_are_summary_json_and_the_same_streamed(tmp_path):
    cli("simulate", JANSEN, "--analysis", "inverse", "-o", tmp_path / "j.h5")
    want = cli_json("summary", tmp_path / "j.h5")
    res = hl.simulate(JANSEN, analysis="inverse")
    assert as_json(res.metrics()) == want["runs"][0]["metrics"]
    assert as_json(res.summary()) == want["runs"][0]
    streamed = hl.simulate(JANSEN, analysis="inverse", output=tmp_path / "s.h5")
    assert as_json(streamed.metrics()) == want["runs"][0]["metrics"]
    assert as_json(hl.summary(tmp_path / "j.h5")) == want
    for tol in ("1mm", "5%"):
        again = cli_json("summary", tmp_path / "j.h5", "--ground-tolerance", tol)
        assert as_json(res.metrics(ground_tolerance=tol)) == again["runs"][0]["metrics"]
        assert as_json(hl.summary(tmp_path / "j.h5", ground_tolerance=tol)) == again


def test_sweep_is_the_command_line_to_the_bit(tmp_path):
    # a cycle in 400 samples (the file's grid has 4000): the same on both sides is what is compared
    out = cli_json("sweep", HORSE, "--l3", "min,avg,max", "--analysis", "inverse", "--dt", "0.01",
                   "-o", tmp_path / "cli.h5")
    runs = hl.sweep(hl.load(HORSE), drivers={"L3": ["min", "avg", "max"]}, analysis="inverse", dt=0.01, jobs=1)
    assert as_json(runs.entries) == out["runs"]
    with ResultsFile(tmp_path / "cli.h5") as rf:
        assert [r.name for r in runs] == rf.run_names
        for res in runs:
            assert_same_run(res, rf, res.name)
        table = rf.sweep_table()
    assert list(runs.table) == list(table)
    for column, values in table.items():
        assert np.array_equal(runs.table[column], values, equal_nan=values.dtype.kind == "f"), column
    # written by the API: the same file, read back through hl.open
    saved = runs.save(tmp_path / "api.h5")
    with hl.open(saved) as f:
        assert [r.name for r in f.runs] == [r.name for r in runs]
        assert f.run("L3=max").parameters == runs[2].parameters
        for column, values in f.sweep_table.items():
            assert np.array_equal(values, table[column], equal_nan=values.dtype.kind == "f")
    streamed = hl.sweep(HORSE, drivers={"L3": "min,avg,max"}, analysis="inverse", dt=0.01, output=tmp_path / "s.h5")
    assert as_json(streamed.entries) == out["runs"]
    with ResultsFile(tmp_path / "cli.h5") as rf:
        for res in streamed:
            assert_same_run(res, rf, res.name)


def test_classify_check_info_and_validate_are_their_json(tmp_path):
    assert as_json(hl.classify(FOURBAR)) == cli_json("classify", FOURBAR)
    assert as_json(hl.classify(HORSE, levels={"L3": ["min", "max"]}, dt=0.01)) == \
        cli_json("classify", HORSE, "--l3", "min,max", "--dt", "0.01")
    assert as_json(hl.classify_fourbar(0.4, 0.1, 0.3, 0.35)) == cli_json("classify", "--fourbar", "0.4,0.1,0.3,0.35")
    files = [FOURBAR, JANSEN]
    assert as_json(hl.check(files)) == cli_json("check", *files)
    assert as_json(hl.validate(JANSEN)) == cli_json("validate", JANSEN)
    cli("simulate", FOURBAR, "-o", tmp_path / "f.h5")
    assert as_json(hl.info(tmp_path / "f.h5")) == cli_json("info", tmp_path / "f.h5")


def test_fit_is_the_command_line(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    targets = tmp_path / "t.yaml"
    targets.write_text("schema_version: 1\n"
                       "run: {dt: 0.02}\n"
                       "parameters: {bodies.crank.length: [0.09, 0.11]}\n"
                       "search: {popsize: 4, maxiter: 3, polish_iterations: 3, compass_steps: 3}\n"
                       "targets:\n  - {metric: path_length, value: 0.42, tolerance: 0.001}\n")
    res = runner.invoke(app, ["fit", str(FOURBAR), "--targets", str(targets), "-o", str(tmp_path / "cli.yaml"),
                              "--seed", "3", "--json"])
    assert res.exit_code in (0, int(ExitCode.TARGET_FAILED)), res.stderr
    want = json.loads(res.stdout)
    fr = hl.fit(FOURBAR, targets, seed=3, output=tmp_path / "api.yaml")
    got = as_json(fr.to_json())
    for timing in ("seconds", "evaluations_per_second"):
        got.pop(timing), want.pop(timing)
    for stage in (*got["stages"], *want["stages"]):
        stage.pop("seconds")
    assert got.pop("output") == str(tmp_path / "api.yaml") and want.pop("output") == str(tmp_path / "cli.yaml")
    for t in (*got["targets"], *want["targets"]):
        assert t.pop("file") in (str(tmp_path / "api.yaml"), str(tmp_path / "cli.yaml"))
    assert got == want
    assert fr.parameters == want["parameters"] and fr.cost == want["cost"]
    # the same file but its header's command line
    cli_text, api_text = (tmp_path / "cli.yaml").read_text(), (tmp_path / "api.yaml").read_text()
    assert api_text == fr.text
    drop = [line for line in cli_text.splitlines() if line.startswith("#   command:")]
    assert [x for x in cli_text.splitlines() if x not in drop] == \
        [x for x in api_text.splitlines() if not x.startswith("#   command:")]


# ------------------------------------------------------------------------ against closed forms
def test_four_bar_positions_are_the_circle_intersection():
    """Crank O-A (0.10), coupler A-B (0.35), rocker Q-B (0.30), Q = (0.40, 0): B is where the
    circles about A and Q meet, on the side of A->Q the file draws it (above the ground line)."""
    res = hl.simulate(FOURBAR, dt=0.01, t_end=math.pi)
    t = res.time
    theta = np.radians(114.59155902616465) * t
    A = 0.10 * np.column_stack([np.cos(theta), np.sin(theta)])
    Q = np.array([0.40, 0.0])
    d_vec = Q - A
    d = np.hypot(*d_vec.T)
    along = (0.35**2 - 0.30**2 + d**2) / (2 * d)
    across = np.sqrt(0.35**2 - along**2)
    u = d_vec / d[:, None]
    B = A + along[:, None] * u + across[:, None] * np.column_stack([-u[:, 1], u[:, 0]])
    assert np.abs(res.point("A").position - A).max() < 1e-9
    assert np.abs(res.point("B").position - B).max() < 1e-9
    assert np.array_equal(res.point("O").position, np.zeros_like(A))
    assert np.array_equal(res.point("Q").position, np.broadcast_to(Q, A.shape))
    # the datasets by their paths and their views are the same arrays
    assert np.array_equal(res["points/B/position"], res.point("B").position)
    assert res.body("crank").q.shape == (len(t), 3) and res.energy.kinetic.shape == (len(t),)


# ---------------------------------------------------------------------------------- errors
def test_errors_are_typed_exceptions_with_exit_codes(tmp_path):
    with pytest.raises(InputFileError) as e:
        hl.load(tmp_path / "missing.yaml")
    assert e.value.exit_code == ExitCode.INPUT_FILE
    with pytest.raises(SpecError) as e:
        hl.loads("schema_version: 1\npoints: {A: [0, 0]}\n", file="bad.yaml")
    assert e.value.exit_code == ExitCode.SPEC and "bad.yaml" in str(e.value)
    with pytest.raises(SpecError):
        hl.load(FOURBAR, set={"bodies.crank.lenght": 0.1})
    with pytest.raises(UsageError):
        hl.simulate(FOURBAR, dt=-1.0)
    with pytest.raises(UsageError):
        hl.simulate(FOURBAR, integrator="leapfrog")
    with pytest.raises(SpecError):
        hl.simulate(HORSE, drivers={"L3": "biggest"})
    res = hl.simulate(FOURBAR, dt=0.05, t_end=0.2)
    with pytest.raises(ResultsFileError, match="no point named 'C'"):
        res.point("C")
    with pytest.raises(ResultsFileError, match="inverse"):
        _ = res.driver("crank").effort  # a kinematic run has no efforts
    with pytest.raises(ResultsFileError):
        hl.open(FOURBAR)  # a YAML file is no results file
    res.save(tmp_path / "r.h5")
    with pytest.raises(hl.OutputExistsError):
        res.save(tmp_path / "r.h5")
    with pytest.raises(UsageError):
        hl.summary(tmp_path / "r.h5", stance_direction="up")
    # a file that cannot be checked is reported in the check's result, with its exit code, as the
    # command reports it: the other files still run
    report = hl.check([tmp_path / "x.yaml", FOURBAR])
    assert report["passed"] is False
    assert [f["exit_code"] for f in report["files"]] == [int(ExitCode.INPUT_FILE), None]


def test_nothing_is_written_unless_asked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mech = hl.load(FOURBAR)
    hl.simulate(mech, dt=0.05)
    hl.sweep(mech, set={"bodies.crank.length": [0.09, 0.1]}, dt=0.05)
    hl.classify(mech, dt=0.05)
    hl.validate(mech)
    hl.check([FOURBAR, JANSEN])
    assert os.listdir(tmp_path) == []


# --------------------------------------------------------------------------- the README's example
def readme_example() -> str:
    """The code block of the README's "Python API" section."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("\n## Python API\n"):]
    start = section.index("```python\n") + len("```python\n")
    return section[start:section.index("\n```", start)]


def test_the_readme_example_runs_and_plots_the_sweeps_depths(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    (tmp_path / "mechanisms").symlink_to(MECHANISMS)
    import matplotlib

    matplotlib.use("Agg")
    namespace: dict = {}
    exec(compile(readme_example(), "README.md", "exec"), namespace)
    figure = tmp_path / "depth_vs_L3.png"
    assert figure.stat().st_size > 1000 and figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in printed] == ["0000_L3=min", "0001_L3=avg", "0002_L3=max"]
    # the numbers it plotted are the command line's
    want = cli_json("sweep", MECHANISMS / "horse_leg_gait.yaml", "--l3", "min,avg,max", "--analysis", "inverse",
                    "-o", tmp_path / "cli.h5")["runs"]
    assert namespace["depth"] == [r["metrics"]["depth_below_pivot"] for r in want]
    assert namespace["L3"] == [r["parameters"]["L3"] for r in want]
    namespace["plt"].close("all")
