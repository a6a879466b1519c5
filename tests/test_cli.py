"""The `horseleg` command line: typer's CliRunner for most checks, a real subprocess for a few
end-to-end ones (no traceback on stderr, stdout exactly one JSON document).

Runs are kept short with --t-end / --dt; the ones that need gait metrics cover one crank period
(T = pi s at 2 rad/s) at dt = 0.01 or 0.02.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import horseleg_cli
from horseleg_cli.cli.app import app
from horseleg_cli.errors import ExitCode

ROOT = Path(__file__).resolve().parents[1]
MECHANISMS = sorted((ROOT / "mechanisms").glob("*.yaml"))
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"
FOURBAR = ROOT / "mechanisms" / "fourbar_crank_rocker.yaml"
FOOT_FOURBAR = ROOT / "tests" / "data" / "fourbar_foot.yaml"  # the four-bar with `gait: {}`: B read as a foot
SCHEMA_FILE = ROOT / "horseleg.schema.json"
CONTRACT_METRICS = (
    "duty_factor",
    "step_height",
    "depth_below_pivot",
    "stride_length",
    "foot_speed_min",
    "foot_speed_max",
    "foot_acceleration_max",
    "stance",
    "ground_tolerance",
)
PATH_METRICS = ("stroke", "time_ratio", "path_length", "straightness", "straight_length")  # any end effector's
DRIVER_METRICS = ("effort_peak", "power_mean", "power_mean_positive")
runner = CliRunner()


def flat(s: str) -> str:
    return " ".join(s.split())


def invoke(*args, code: int = 0):
    res = runner.invoke(app, [str(a) for a in args])
    both = res.stdout + res.stderr
    assert res.exit_code == code, f"exit {res.exit_code}, wanted {code}: {flat(res.stderr)}"
    assert "Traceback" not in both and "internal error" not in both, both
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    return res


def horseleg_exe() -> list[str]:
    """This checkout's horseleg, whatever is on PATH."""
    return [sys.executable, "-m", "horseleg_cli"]


def run_process(*args, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HORSELEG_DEBUG"}
    env["COLUMNS"] = "200"
    return subprocess.run(
        [*horseleg_exe(), *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )


def spec_of(path: Path) -> dict:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def run_group(f: h5py.File) -> h5py.Group:
    names = list(f["runs"])
    assert len(names) == 1, names
    return f["runs"][names[0]]


def text_attr(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


# ------------------------------------------------------------------------------ shipped files
@pytest.mark.parametrize("path", MECHANISMS, ids=[p.name for p in MECHANISMS])
def test_every_shipped_file_validates(path):
    res = invoke("validate", path)
    assert res.stderr == ""  # the report is what was asked for: stdout
    assert "valid" in res.stdout and "mobility" in res.stdout and "complete a whole cycle" in flat(res.stdout)
    out = json.loads(invoke("validate", path, "--json").stdout)
    assert out["valid"] is True and out["file"] == str(path)
    assert out["cycle"] and all(c["status"] == "ok" for c in out["cycle"]), out["cycle"]
    assert isinstance(out["mobility"], int) and out["mobility"] >= 1
    assert out["mobility_after_drivers"] == 0, out  # every shipped file is fully driven
    assert out["rank"] == out["constraint_rows"] == out["coordinates"], out
    assert out["redundant_constraints"] == [] and out["warnings"] == []


def test_there_are_shipped_files():
    names = {p.name for p in MECHANISMS}
    assert {"theo_jansen.yaml", "fourbar_crank_rocker.yaml", "slider_crank.yaml", "klann.yaml"} <= names


@pytest.mark.parametrize("path", MECHANISMS, ids=[p.name for p in MECHANISMS])
def test_every_shipped_file_points_editors_to_the_schema(path):
    first = path.read_text(encoding="utf-8").splitlines()[0]
    m = re.fullmatch(r"# yaml-language-server: \$schema=(\S+)", first)
    assert m, first
    assert (path.parent / m.group(1)).resolve() == SCHEMA_FILE.resolve()


def test_schema_prints_the_shipped_json_schema():
    res = invoke("schema")
    assert res.stderr == ""
    printed = json.loads(res.stdout)
    assert printed == json.loads(SCHEMA_FILE.read_text(encoding="utf-8")), (
        "horseleg.schema.json is stale: run `make schema`"
    )
    assert printed["$schema"].startswith("https://json-schema.org/")
    assert {"schema_version", "points", "bodies"} <= set(printed["required"])


# ---------------------------------------------------------------------------- simulate layout
N_SHORT = 21  # --t-end 0.2 --dt 0.01


@pytest.fixture(scope="module")
def jansen_run(tmp_path_factory):
    """`horseleg simulate theo_jansen.yaml --analysis kinematic -o j.h5` in a real process."""
    cwd = tmp_path_factory.mktemp("jansen")
    args = [
        "simulate",
        JANSEN,
        "--analysis",
        "kinematic",
        "-o",
        "j.h5",
        "--t-end",
        "0.2",
        "--dt",
        "0.01",
        "--json",
    ]
    before = dt.datetime.now(dt.UTC).replace(microsecond=0)
    proc = run_process(*args, cwd=cwd)
    after = dt.datetime.now(dt.UTC)
    return proc, cwd / "j.h5", before, after


def test_simulate_process_is_clean(jansen_run):
    proc, out, _, _ = jansen_run
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    data = json.loads(proc.stdout)  # stdout is exactly one JSON document
    assert data["output"] == "j.h5"
    assert [r["name"] for r in data["runs"]] == ["0000_theo_jansen"]
    assert data["runs"][0]["status"] == "ok" and data["runs"][0]["samples"] == N_SHORT
    assert out.exists()
    assert [p.name for p in out.parent.iterdir()] == ["j.h5"]  # no temporary file left


def test_simulate_root_attributes(jansen_run):
    _, out, before, after = jansen_run
    with h5py.File(out, "r") as f:
        a = dict(f.attrs)
        assert text_attr(a["format"]) == "horseleg-results"
        assert int(a["format_version"]) == 1
        assert text_attr(a["software_version"]) == horseleg_cli.__version__
        created = text_attr(a["created"])
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|\+00:00)", created), created
        when = dt.datetime.fromisoformat(created.replace("Z", "+00:00"))
        assert when.utcoffset() == dt.timedelta(0)
        assert before - dt.timedelta(seconds=1) <= when <= after + dt.timedelta(seconds=1)
        command = text_attr(a["command"])
        assert command.startswith("horseleg simulate "), command
        assert all(
            s in command for s in ("theo_jansen.yaml", "--analysis kinematic", "-o j.h5", "--t-end 0.2")
        )


def test_simulate_stores_the_mechanism_verbatim(jansen_run):
    _, out, _, _ = jansen_run
    with h5py.File(out, "r") as f:
        ds = f["input/mechanism"]
        text = ds.asstr()[()]
        assert text == JANSEN.read_text(encoding="utf-8")
        assert text_attr(ds.attrs["sha256"]) == hashlib.sha256(JANSEN.read_bytes()).hexdigest()


def test_simulate_run_layout(jansen_run):
    _, out, _, _ = jansen_run
    spec = spec_of(JANSEN)
    with h5py.File(out, "r") as f:
        assert list(f["runs"]) == ["0000_theo_jansen"]
        run = f["runs/0000_theo_jansen"]
        at = run.attrs
        assert text_attr(at["analysis"]) == "kinematic" and text_attr(at["status"]) == "ok"
        assert float(at["dt"]) == 0.01 and float(at["t_end"]) == 0.2
        t = run["time"][()]
        assert t.shape == (N_SHORT,) and t[0] == 0.0 and t[-1] == pytest.approx(0.2, abs=1e-15)
        assert set(run["bodies"]) == set(spec["bodies"])
        for b in spec["bodies"]:
            for k in ("q", "qd", "qdd"):
                assert run[f"bodies/{b}/{k}"].shape == (N_SHORT, 3), (b, k)
        assert set(run["points"]) == set(spec["points"])  # every named point, ground included
        for p in spec["points"]:
            for k in ("position", "velocity", "acceleration"):
                assert run[f"points/{p}/{k}"].shape == (N_SHORT, 2), (p, k)
        assert set(spec["ground"]) <= set(run["points"])
        for g in spec["ground"]:  # mm in the file, m in the results; fixed
            pos = run[f"points/{g}/position"][()]
            np.testing.assert_allclose(
                pos, np.tile(np.array(spec["points"][g]) * 1e-3, (N_SHORT, 1)), atol=1e-12
            )
            np.testing.assert_array_equal(run[f"points/{g}/velocity"][()], 0.0)
        value = run["drivers/crank/value"][()]
        assert value.shape == (N_SHORT,)
        np.testing.assert_allclose(value, 2.0 * t, atol=1e-9)  # rad, at 2 rad/s from 0
        crank_pin = run["points/C/position"][()]
        np.testing.assert_allclose(crank_pin[0], [0.015, 0.0], atol=1e-12)
        cv, av = run["constraint_violation"][()], run["angle_violation"][()]
        assert cv.shape == av.shape == (N_SHORT,)
        assert cv.max() < 1e-9


def _contract_datasets(run: h5py.Group) -> list[str]:
    paths = ["time", "constraint_violation", "angle_violation"]
    for group in ("bodies", "points", "drivers", "joints", "energy"):
        if group in run:
            run[group].visit(
                lambda n, g=group: (
                    paths.append(f"{g}/{n}") if isinstance(run[f"{g}/{n}"], h5py.Dataset) else None
                )
            )
    return paths


EXPECTED_UNITS = {
    "time": "s",
    "constraint_violation": "m",
    "angle_violation": "rad",
    "position": "m",
    "velocity": "m/s",
    "acceleration": "m/s^2",
    "value": "rad",
    "effort": "N m",
    "power": "W",
    "reaction": "N",
    "kinetic": "J",
    "potential": "J",
}


def test_simulate_units_chunking_and_compression(jansen_run):
    _, out, _, _ = jansen_run
    with h5py.File(out, "r") as f:
        run = run_group(f)
        paths = _contract_datasets(run)
        assert len(paths) > 40
        for p in paths:
            ds = run[p]
            assert "unit" in ds.attrs and text_attr(ds.attrs["unit"]).strip(), f"{p} has no unit"
            leaf = p.rsplit("/", 1)[-1]
            if leaf in EXPECTED_UNITS:
                assert text_attr(ds.attrs["unit"]) == EXPECTED_UNITS[leaf], p
            # chunked along time, compressed
            assert ds.chunks is not None, f"{p} is not chunked"
            assert ds.chunks[1:] == ds.shape[1:], (p, ds.chunks)
            assert ds.compression is not None, f"{p} is not compressed"


def test_simulate_table_goes_to_stdout(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("simulate", FOURBAR, "-o", "f.h5", "--t-end", "0.05", "--dt", "0.01")
    assert "f.h5" in res.stdout and "status" in res.stdout
    assert "status" not in res.stderr


def test_simulate_default_output_is_stem_in_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    invoke("simulate", FOURBAR, "--t-end", "0.05", "--dt", "0.01")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fourbar_crank_rocker.h5"]
    assert not (FOURBAR.parent / "fourbar_crank_rocker.h5").exists()
    with h5py.File(tmp_path / "fourbar_crank_rocker.h5", "r") as f:
        assert list(f["runs"]) == ["0000_fourbar_crank_rocker"]


def test_simulate_refuses_to_overwrite_without_force(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "f.h5"
    out.write_bytes(b"precious, not a results file")
    os.utime(out, (1_000_000_000, 1_000_000_000))
    res = invoke(
        "simulate",
        FOURBAR,
        "-o",
        out.name,
        "--t-end",
        "0.05",
        "--dt",
        "0.01",
        code=int(ExitCode.OUTPUT_EXISTS),
    )
    msg = flat(res.stderr)
    assert "f.h5" in msg and "already exists" in msg and "--force" in msg
    assert res.stdout == ""
    assert out.read_bytes() == b"precious, not a results file" and out.stat().st_mtime == 1_000_000_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.h5"]
    # --force overwrites it with a results file
    invoke("simulate", FOURBAR, "-o", out.name, "--t-end", "0.05", "--dt", "0.01", "--force")
    assert h5py.is_hdf5(out)
    with h5py.File(out, "r") as f:
        assert text_attr(f.attrs["format"]) == "horseleg-results"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.h5"]


def test_simulate_json(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("simulate", FOURBAR, "-o", "f.h5", "--t-end", "0.05", "--dt", "0.01", "--json")
    data = json.loads(res.stdout)
    assert data["output"] == "f.h5"
    assert isinstance(data["runs"], list) and len(data["runs"]) == 1
    r = data["runs"][0]
    assert r["name"] == "0000_fourbar_crank_rocker" and r["status"] == "ok" and r["analysis"] == "kinematic"
    assert r["samples"] == 6 and "parameters" in r and "metrics" in r


def test_command_attribute_in_process(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    invoke("simulate", FOURBAR, "-o", "f.h5", "--t-end", "0.05", "--dt", "0.01")
    with h5py.File("f.h5", "r") as f:
        assert text_attr(f.attrs["command"]).startswith("horseleg simulate")


# ------------------------------------------------------------------------------- info, summary
@pytest.fixture(scope="module")
def jansen_inverse(tmp_path_factory):
    """One full crank period of Jansen's linkage, inverse dynamics."""
    out = tmp_path_factory.mktemp("inverse") / "inv.h5"
    invoke("simulate", JANSEN, "--analysis", "inverse", "-o", out, "--t-end", "3.2", "--dt", "0.01")
    return out


def test_info(jansen_run):
    _, out, _, _ = jansen_run
    res = invoke("info", out)
    assert res.stderr == ""
    text = res.stdout
    assert "horseleg-results" in text and "0000_theo_jansen" in text and "kinematic" in text
    assert "points/foot/position" in text and "drivers/crank/value" in text


def test_info_json(jansen_run):
    _, out, _, _ = jansen_run
    data = json.loads(invoke("info", out, "--json").stdout)
    assert data["attrs"]["format"] == "horseleg-results"
    assert [r["name"] for r in data["runs"]] == ["0000_theo_jansen"]
    run = data["runs"][0]
    assert run["attrs"]["status"] == "ok" and run["attrs"]["analysis"] == "kinematic"
    ds = {d["path"]: d for d in run["datasets"]}
    assert ds["points/foot/position"]["shape"] == [N_SHORT, 2] and ds["points/foot/position"]["unit"] == "m"
    assert ds["time"]["shape"] == [N_SHORT] and ds["time"]["unit"] == "s"
    assert data["sweep"] is False


def test_summary_json_shape(jansen_inverse):
    data = json.loads(invoke("summary", jansen_inverse, "--json").stdout)
    assert isinstance(data["runs"], list) and len(data["runs"]) == 1
    r = data["runs"][0]
    assert r["name"] == "0000_theo_jansen" and {"name", "parameters", "metrics"} <= set(r)
    assert r["parameters"] == {}
    m = r["metrics"]
    for k in CONTRACT_METRICS:
        assert k in m, k
    for k in CONTRACT_METRICS:
        if k != "stance":
            assert m[k] is None or isinstance(m[k], float), k
    assert m["stance"] and all(len(iv) == 2 for iv in m["stance"])
    assert 0 < m["duty_factor"] < 1
    assert m["step_height"] == pytest.approx(0.02246, abs=2e-4)  # Jansen's lift, 22.46 mm
    assert m["stride_length"] == pytest.approx(0.06791, abs=2e-4)  # and stride, 67.91 mm
    assert 0 < m["foot_speed_min"] < m["foot_speed_max"]
    assert m["ground_tolerance"] == pytest.approx(0.02 * m["step_height"])
    assert m["depth_below_pivot"] > 0
    for k in DRIVER_METRICS:
        assert isinstance(m["drivers"]["crank"][k], float), k
    assert m["drivers"]["crank"]["effort_peak"] > 0


def test_summary_human(jansen_inverse):
    res = invoke("summary", jansen_inverse)
    assert res.stderr == ""
    assert "duty factor" in res.stdout and "stance" in res.stdout and "crank" in res.stdout


def test_summary_of_a_run_shorter_than_a_period(jansen_run):
    _, out, _, _ = jansen_run
    data = json.loads(invoke("summary", out, "--json").stdout)
    r = data["runs"][0]
    assert r["metrics"] is None
    assert "shorter than one crank period" in r["note"]
    res = invoke("summary", out)
    assert "shorter than one crank period" in flat(res.stdout) and "--t-end" in res.stdout


# ---------------------------------------------------------------------------------- inverse
def test_inverse_writes_efforts_power_and_reactions(jansen_inverse):
    spec = spec_of(JANSEN)
    with h5py.File(jansen_inverse, "r") as f:
        run = run_group(f)
        assert text_attr(run.attrs["analysis"]) == "inverse" and text_attr(run.attrs["status"]) == "ok"
        n = run["time"].shape[0]
        assert n == 321
        effort, power = run["drivers/crank/effort"], run["drivers/crank/power"]
        assert effort.shape == power.shape == (n,)
        assert text_attr(effort.attrs["unit"]) == "N m" and text_attr(power.attrs["unit"]) == "W"
        # power = effort x rate of the crank angle (2 rad/s)
        np.testing.assert_allclose(power[()], 2.0 * effort[()], rtol=1e-6, atol=1e-12)
        assert set(run["joints"]) == set(spec["joints"])
        for j, joint in spec["joints"].items():
            k = len(joint["bodies"])
            ds = run[f"joints/{j}/reaction"]
            assert ds.shape == (n, k - 1, 2), (j, ds.shape)
            assert text_attr(ds.attrs["unit"]) == "N"
            assert np.all(np.isfinite(ds[()]))
        assert run["joints/C/reaction"].shape == (n, 2, 2)  # the three-body pin


# --------------------------------------------------------------------------------- lock-up
# A non-Grashof four-bar (s + l = 0.30 + 0.40 > p + q = 0.35 + 0.30) driven by its "crank" O-A:
# the input cannot turn fully, it locks when |AQ| = 0.65, i.e. at cos(th) = -0.71875.
LOCKUP = """\
schema_version: 1
name: lockup_fourbar
units: {length: m, angle: deg, mass: kg}
points:
  O: [0.0, 0.0]
  Q: [0.40, 0.0]
  A: [0.30, 0.0]
  B: [0.5125, 0.2781]
ground: [O, Q]
bodies:
  crank:   {type: bar, points: [O, A], length: 0.30, density: 1.0}
  coupler: {type: bar, points: [A, B], length: 0.35, density: 1.0}
  rocker:  {type: bar, points: [Q, B], length: 0.30, density: 1.0}
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, coupler]}
  B: {type: revolute, bodies: [coupler, rocker]}
  Q: {type: revolute, bodies: [ground, rocker]}
drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}
end_effector: B
"""
T_LOCK = math.acos((0.30**2 + 0.40**2 - 0.65**2) / (2 * 0.30 * 0.40)) / 2.0  # s, at 2 rad/s


def test_lockup_exits_6_and_keeps_the_samples(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "lock.yaml").write_text(LOCKUP)
    invoke("validate", "lock.yaml", "--pose-only")  # it assembles ...
    res = invoke("validate", "lock.yaml", code=int(ExitCode.NUMERICAL))  # ... but cannot turn its crank fully
    msg = flat(res.stderr)
    assert "does not complete its cycle" in msg and "lock-up" in msg and "joints involved" in msg, msg
    m = re.search(r"crank = ([0-9.]+) deg", msg)
    assert m and abs(math.radians(float(m.group(1))) / 2.0 - T_LOCK) < math.pi / 360 + 1e-9, (msg, T_LOCK)
    assert "not valid" in res.stdout
    dt_ = 0.01
    res = invoke(
        "simulate",
        "lock.yaml",
        "-o",
        "lock.h5",
        "--t-end",
        "3.2",
        "--dt",
        dt_,
        "--json",
        code=int(ExitCode.NUMERICAL),
    )
    data = json.loads(res.stdout)
    assert data["runs"][0]["status"] == "lockup"
    msg = flat(res.stderr)
    assert "lock-up" in msg
    m = re.search(r"t = ([0-9.eE+-]+) s", msg)
    assert m, msg
    assert T_LOCK < float(m.group(1)) <= T_LOCK + dt_ + 1e-9, (m.group(1), T_LOCK)
    joints = re.search(r"joints involved: ([^\n]*?)(?: the \d+ samples|$)", msg)
    assert joints and {"A", "B"} <= set(re.split(r"[,\s]+", joints.group(1))), msg
    assert "samples before the stop" in msg and "lock.h5" in msg
    with h5py.File(tmp_path / "lock.h5", "r") as f:
        run = run_group(f)
        assert text_attr(run.attrs["status"]) == "lockup"
        t = run["time"][()]
        assert len(t) > 50 and t[0] == 0.0
        assert t[-1] < T_LOCK <= t[-1] + dt_ + 1e-9  # every sample before the stop, none after
        assert run["points/B/position"].shape == (len(t), 2)
        assert run["constraint_violation"][()].max() < 1e-8
        pos_a = run["points/A/position"][()]
        np.testing.assert_allclose(np.hypot(*pos_a.T), 0.30, atol=1e-9)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lock.h5", "lock.yaml"]


# ------------------------------------------------------------------------------------ sweeps
# BASE four-bar without its rocker: B is held at distance L3 from Q by a distance driver with named
# levels, in mm (so the stored L3 must be in m).
L3_FILE = """\
schema_version: 1
name: l3_dyad
units: {length: mm, angle: deg, mass: kg}
points:
  O: [0.0, 0.0]
  Q: [400.0, 0.0]
  A: [100.0, 0.0]
  B: [304.17, 284.28]
ground: [O, Q]
bodies:
  crank:   {type: bar, points: [O, A], length: 100.0, density: 0.001}
  coupler: {type: bar, points: [A, B], length: 350.0, density: 0.001}
joints:
  O: {type: revolute, bodies: [ground, crank]}
  A: {type: revolute, bodies: [crank, coupler]}
drivers:
  crank:
    type: rotational
    axle: O
    pin: A
    function: {type: linear, value: 0.0, rate: 114.59155902616465}
  L3:
    type: distance
    points: [Q, B]
    levels: {min: 290.0, avg: 300.0, max: 310.0}
    level: avg
end_effector: B
"""


def read_sweep(path: Path) -> tuple[list[str], dict[str, np.ndarray]]:
    with h5py.File(path, "r") as f:
        g = f["sweep"]
        cols = [text_attr(c) for c in g.attrs["columns"]]
        table = {}
        for c in cols:
            ds = g[c.replace("%", "%25").replace("/", "%2F")]
            table[c] = ds.asstr()[()] if h5py.check_string_dtype(ds.dtype) else ds[()]
        return cols, table


def all_datasets(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as f:
        f["runs"].visititems(lambda n, o: out.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
        f["runs"].visititems(
            lambda n, o: (
                out.__setitem__(n + "@attrs", sorted((k, str(v)) for k, v in o.attrs.items()))
                if isinstance(o, h5py.Group)
                else None
            )
        )
    return out


SET_SWEEP = ["--set", "bodies.crank.length=0.08:0.1:2", "--t-end", "3.2", "--dt", "0.02"]


@pytest.fixture(scope="module")
def set_sweeps(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    serial = invoke("sweep", FOOT_FOURBAR, "-o", d / "serial.h5", *SET_SWEEP, "--json")
    parallel = invoke("sweep", FOOT_FOURBAR, "-o", d / "parallel.h5", *SET_SWEEP, "--jobs", "2", "--json")
    return d, json.loads(serial.stdout), json.loads(parallel.stdout)


def test_sweep_set(set_sweeps):
    d, data, _ = set_sweeps
    names = ["0000_bodies.crank.length=0.08", "0001_bodies.crank.length=0.1"]
    assert [r["name"] for r in data["runs"]] == names
    assert [r["parameters"] for r in data["runs"]] == [
        {"bodies.crank.length": 0.08},
        {"bodies.crank.length": 0.1},
    ]
    for r in data["runs"]:
        assert r["status"] == "ok" and all(k in r["metrics"] for k in CONTRACT_METRICS + PATH_METRICS)
    assert data["runs"][0]["metrics"]["step_height"] < data["runs"][1]["metrics"]["step_height"]
    with h5py.File(d / "serial.h5", "r") as f:
        assert list(f["runs"]) == names
        # the crank really has the swept length
        for name, length in zip(names, (0.08, 0.1), strict=True):
            pos = f[f"runs/{name}/points/A/position"][()]
            np.testing.assert_allclose(np.hypot(*pos.T), length, atol=1e-9)
            assert json.loads(text_attr(f[f"runs/{name}"].attrs["overrides"])) == {
                "bodies.crank.length": length
            }


def test_sweep_table(set_sweeps):
    d, data, _ = set_sweeps
    cols, table = read_sweep(d / "serial.h5")
    assert cols[:3] == ["run", "status", "bodies.crank.length"], cols
    assert [str(x) for x in table["run"]] == [r["name"] for r in data["runs"]]
    assert [str(x) for x in table["status"]] == ["ok", "ok"]
    np.testing.assert_allclose(table["bodies.crank.length"], [0.08, 0.1])
    for k in CONTRACT_METRICS + PATH_METRICS:
        if k != "stance":
            assert k in cols[3:], k
    for i, r in enumerate(data["runs"]):  # the table and the JSON agree
        for k in ("duty_factor", "step_height", "stride_length", "foot_speed_max", "stroke", "time_ratio"):
            assert table[k][i] == pytest.approx(r["metrics"][k], rel=1e-12)


def test_sweep_summary_matches_sweep_json(set_sweeps):
    d, data, _ = set_sweeps
    summ = json.loads(invoke("summary", d / "serial.h5", "--json").stdout)
    assert [r["name"] for r in summ["runs"]] == [r["name"] for r in data["runs"]]
    for a, b in zip(summ["runs"], data["runs"], strict=True):
        assert a["parameters"] == b["parameters"]
        assert a["metrics"]["step_height"] == pytest.approx(b["metrics"]["step_height"], rel=1e-12)
    info = json.loads(invoke("info", d / "serial.h5", "--json").stdout)
    assert info["sweep"] is True and len(info["runs"]) == 2


def test_sweep_jobs_2_is_bit_identical_to_serial(set_sweeps):
    d, serial, parallel = set_sweeps
    assert [r["name"] for r in parallel["runs"]] == [r["name"] for r in serial["runs"]]
    assert json.dumps(parallel["runs"]) == json.dumps(serial["runs"])
    a, b = all_datasets(d / "serial.h5"), all_datasets(d / "parallel.h5")
    assert len(a) > 50 and a.keys() == b.keys()
    for k in a:
        if k.endswith("@attrs"):
            assert a[k] == b[k], k
        elif a[k].dtype.kind in "OUS":
            assert a[k].tolist() == b[k].tolist(), k
        else:
            assert a[k].dtype == b[k].dtype and a[k].tobytes() == b[k].tobytes(), k
    ca, ta = read_sweep(d / "serial.h5")
    cb, tb = read_sweep(d / "parallel.h5")
    assert ca == cb
    for c in ca:
        x, y = np.asarray(ta[c]), np.asarray(tb[c])
        if x.dtype.kind in "OUS":
            assert x.tolist() == y.tolist(), c
        else:
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), c


def test_sweep_driver_levels(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "l3.yaml").write_text(L3_FILE)
    invoke("validate", "l3.yaml")
    data = json.loads(
        invoke(
            "sweep",
            "l3.yaml",
            "-o",
            "s.h5",
            "--driver",
            "L3=min,max",
            "--t-end",
            "3.2",
            "--dt",
            "0.02",
            "--json",
        ).stdout
    )
    assert [r["name"] for r in data["runs"]] == ["0000_L3=min", "0001_L3=max"]
    assert [r["parameters"] for r in data["runs"]] == [
        {"L3": pytest.approx(0.29), "L3_level": "min"},
        {"L3": pytest.approx(0.31), "L3_level": "max"},
    ]
    with h5py.File("s.h5", "r") as f:
        for name, length in (("0000_L3=min", 0.29), ("0001_L3=max", 0.31)):
            run = f[f"runs/{name}"]
            assert (
                float(run.attrs["L3"]) == pytest.approx(length)
                and text_attr(run.attrs["L3_level"]) == name[-3:]
            )
            b, q = run["points/B/position"][()], run["points/Q/position"][()]
            np.testing.assert_allclose(np.hypot(*(b - q).T), length, atol=1e-9)
    cols, table = read_sweep(tmp_path / "s.h5")
    assert cols[:4] == ["run", "status", "L3", "L3_level"], cols
    assert [str(x) for x in table["L3_level"]] == ["min", "max"]
    np.testing.assert_allclose(table["L3"], [0.29, 0.31])
    # --l3 is shorthand for --driver L3=
    data2 = json.loads(
        invoke(
            "sweep", "l3.yaml", "-o", "s2.h5", "--l3", "min,max", "--t-end", "3.2", "--dt", "0.02", "--json"
        ).stdout
    )
    assert json.dumps(data2["runs"]) == json.dumps(data["runs"])


def test_sweep_order_is_cartesian_first_slowest(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "l3.yaml").write_text(L3_FILE)
    data = json.loads(
        invoke(
            "sweep",
            "l3.yaml",
            "-o",
            "s.h5",
            "--set",
            "bodies.crank.length=90,100",
            "--driver",
            "L3=min,295",
            "--t-end",
            "0.1",
            "--dt",
            "0.02",
            "--json",
        ).stdout
    )
    # drivers first, then --set, the first varying slowest
    assert [r["name"] for r in data["runs"]] == [
        "0000_L3=min,bodies.crank.length=90",
        "0001_L3=min,bodies.crank.length=100",
        "0002_L3=295,bodies.crank.length=90",
        "0003_L3=295,bodies.crank.length=100",
    ]
    cols, table = read_sweep(tmp_path / "s.h5")
    assert [str(x) for x in table["run"]] == [r["name"] for r in data["runs"]]
    with h5py.File("s.h5", "r") as f:
        assert sorted(f["runs"]) == [r["name"] for r in data["runs"]]
        assert float(f["runs/0002_L3=295,bodies.crank.length=90"].attrs["L3"]) == pytest.approx(0.295)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--l3", "medium"], ["driver 'L3'", "'medium'", "min, avg, max"]),
        (["--driver", "L3=min,mx"], ["'mx'", "did you mean 'max'", "min, avg, max"]),
        (["--driver", "crnk=1"], ["no driver named 'crnk'", "did you mean 'crank'", "L3", "crank"]),
    ],
)
def test_sweep_bad_levels_name_the_allowed_ones(tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "l3.yaml").write_text(L3_FILE)
    res = invoke("sweep", "l3.yaml", "-o", "s.h5", *args, code=int(ExitCode.SPEC))
    msg = flat(res.stderr)
    assert res.stdout == ""
    for w in words:
        assert w in msg, (w, msg)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l3.yaml"]


def test_simulate_bad_level_names_the_allowed_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "l3.yaml").write_text(L3_FILE)
    res = invoke("simulate", "l3.yaml", "-o", "s.h5", "--driver", "L3=medium", code=int(ExitCode.SPEC))
    msg = flat(res.stderr)
    assert "'medium'" in msg and "min, avg, max" in msg
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l3.yaml"]


def test_simulate_driver_level(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "l3.yaml").write_text(L3_FILE)
    invoke("simulate", "l3.yaml", "-o", "s.h5", "--driver", "L3=max", "--t-end", "0.1", "--dt", "0.02")
    with h5py.File("s.h5", "r") as f:
        run = run_group(f)
        assert float(run.attrs["L3"]) == pytest.approx(0.31) and text_attr(run.attrs["L3_level"]) == "max"


def test_sweep_l3_on_a_file_without_L3(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("sweep", FOURBAR, "-o", "s.h5", "--l3", "min", code=int(ExitCode.SPEC))
    assert "no driver named 'L3'" in flat(res.stderr) and "crank" in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_sweep_refuses_to_overwrite(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.h5").write_bytes(b"keep")
    invoke(
        "sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1", code=int(ExitCode.OUTPUT_EXISTS)
    )
    assert (tmp_path / "s.h5").read_bytes() == b"keep"


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "bodies.crank.length=0.1:0.2:0"], ["count must be at least 1"]),
        (["--set", "bodies.crank.length=0.1:0.2:x"], ["not a range"]),
        (["--set", "bodies.crank.lenth=0.1,0.2"], ["no field", "did you mean 'length'"]),
        (["--set", "bodies.crank.length=0.1,-1"], ["greater than 0"]),
    ],
)
def test_sweep_bad_axes(tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    res = invoke("sweep", FOURBAR, "-o", "s.h5", *args, code=int(ExitCode.SPEC))
    for w in words:
        assert w in flat(res.stderr), (w, res.stderr)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------- bad results files
@pytest.fixture(scope="module")
def bad_results(tmp_path_factory, jansen_run):
    d = tmp_path_factory.mktemp("bad")
    (d / "text.h5").write_text("schema_version: 1\n")
    (d / "mechanism.yaml").write_bytes(JANSEN.read_bytes())
    with h5py.File(d / "foreign.h5", "w") as f:
        f["x"] = np.arange(3)
    with h5py.File(d / "other_format.h5", "w") as f:
        f.attrs["format"] = "someone-else"
        f.attrs["format_version"] = 1
    with h5py.File(d / "future.h5", "w") as f:
        f.attrs["format"] = "horseleg-results"
        f.attrs["format_version"] = 99
    (d / "truncated.h5").write_bytes(jansen_run[1].read_bytes()[:4000])
    (d / "empty.h5").write_bytes(b"")
    (d / "adir.h5").mkdir()
    return d


@pytest.mark.parametrize("command", ["info", "summary"])
@pytest.mark.parametrize(
    "name, code, words",
    [
        ("text.h5", ExitCode.RESULTS, ["not an HDF5 file"]),
        ("mechanism.yaml", ExitCode.RESULTS, ["not an HDF5 file"]),
        ("empty.h5", ExitCode.RESULTS, ["not an HDF5 file"]),
        ("foreign.h5", ExitCode.RESULTS, ["not a horseleg results file"]),
        ("other_format.h5", ExitCode.RESULTS, ["not a horseleg results file", "someone-else"]),
        ("future.h5", ExitCode.RESULTS, ["format_version 99", "upgrade"]),
        ("truncated.h5", ExitCode.RESULTS, ["truncated"]),
        ("missing.h5", ExitCode.INPUT_FILE, ["no such file"]),
        ("adir.h5", ExitCode.INPUT_FILE, ["directory"]),
    ],
)
def test_bad_results_file(bad_results, command, name, code, words):
    res = invoke(command, bad_results / name, "--json", code=int(code))
    assert res.stdout == ""
    msg = flat(res.stderr)
    assert msg.startswith("error:") and name in msg
    for w in words:
        assert w in msg, (w, msg)


# ------------------------------------------------------------------------- end to end (process)
def test_process_error_has_no_traceback(tmp_path):
    (tmp_path / "bad.yaml").write_text("schema_version: 1\npoints: {O: [0, 0]}\nbodies: {b: {type: bar}}\n")
    proc = run_process("simulate", "bad.yaml", "--json", cwd=tmp_path)
    assert proc.returncode == int(ExitCode.SPEC)
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    assert "bad.yaml:3:" in proc.stderr and "bodies.b" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]
    proc = run_process("info", "bad.yaml", cwd=tmp_path)
    assert proc.returncode == int(ExitCode.RESULTS) and "Traceback" not in proc.stderr
    proc = run_process("validate", "nothing.yaml", cwd=tmp_path)
    assert proc.returncode == int(ExitCode.INPUT_FILE) and "Traceback" not in proc.stderr


def test_process_validate_and_summary_json(tmp_path, jansen_inverse):
    proc = run_process("validate", JANSEN, "--json", cwd=tmp_path)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert json.loads(proc.stdout)["mobility"] == 1
    proc = run_process("summary", jansen_inverse, "--json", cwd=tmp_path)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert json.loads(proc.stdout)["runs"][0]["name"] == "0000_theo_jansen"
    proc = run_process("--version", cwd=tmp_path)
    assert proc.returncode == 0 and horseleg_cli.__version__ in proc.stdout


def test_usage_error_exit_2(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["simulate", str(FOURBAR), "--no-such-option"])
    assert res.exit_code == int(ExitCode.USAGE)
    res = runner.invoke(app, ["simulate", str(FOURBAR), "--dt", "fast"])
    assert res.exit_code == int(ExitCode.USAGE)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------- nonsensical option values
def _bad_option(tmp_path, monkeypatch, *args, path=FOURBAR):
    """A nonsensical option value must be refused as usage (exactly 2), cleanly, before anything is
    written."""
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["simulate", str(path), "-o", "out.h5", *args])
    both = res.stdout + res.stderr
    assert res.exit_code == int(ExitCode.USAGE), (res.exit_code, flat(res.stderr))
    assert "internal error" not in both and "Traceback" not in both
    assert list(tmp_path.iterdir()) == []


def test_negative_t_end(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--t-end", "-1")


def test_nan_dt(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--dt", "nan")


def test_zero_dt(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--dt", "0", "--t-end", "0.05")


def test_zero_t_end(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--t-end", "0", "--dt", "0.02")


def test_unknown_integrator(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--analysis", "dynamic", "--integrator", "foo", "--t-end", "0.01")


def test_unknown_linear_solver(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--analysis", "dynamic", "--linear-solver", "foo", "--t-end", "0.01")


def test_negative_alpha(tmp_path, monkeypatch):
    _bad_option(tmp_path, monkeypatch, "--analysis", "dynamic", "--alpha", "-1", "--t-end", "0.01")


def test_bad_stance_direction_names_its_option(jansen_run):
    res = invoke("summary", jansen_run[1], "--stance-direction", "up", code=int(ExitCode.USAGE))
    assert "--stance-direction" in res.stderr, res.stderr


# ------------------------------------------------------------------- one exit-code rule, per family
@pytest.mark.parametrize(
    "args",
    [
        ["summary", "{run}", "--stance-direction", "up"],
        ["summary", "{run}", "--ground-line", "nan"],
        ["summary", "{run}", "--ground-tolerance", "lots"],
        ["sweep", FOURBAR, "-o", "s.h5"],  # nothing to sweep
        ["sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1", "--jobs", "0"],
        ["classify", "--fourbar", "0.4,0.1,0.3"],
        ["classify", "--fourbar", "0.4,-0.1,0.3,0.35"],
        ["classify", "--fourbar", "0.4,0.1,0.3,0.35", "--linear-threshold", "-1"],
        ["classify", FOURBAR, "--dt", "-1"],
        ["classify", FOURBAR, "--fourbar", "0.4,0.1,0.3,0.35"],
        ["simulate", FOURBAR, "--max-samples", "0"],
        ["simulate", FOURBAR, "--max-memory", "lots"],
        ["validate", FOURBAR, "--max-bodies", "0"],
        ["sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1", "--max-runs", "0"],
    ],
    ids=lambda a: " ".join(map(str, a))[:60],
)
def test_option_errors_exit_2_wherever_they_are_raised(tmp_path, monkeypatch, jansen_run, args):
    monkeypatch.chdir(tmp_path)
    args = [str(jansen_run[1]) if a == "{run}" else a for a in args]
    res = invoke(*args, code=int(ExitCode.USAGE))
    assert res.stdout == "" and flat(res.stderr).startswith(("error:", "Usage:"))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "args",
    [
        ["--set", "bodies.crank.length=-5"],
        ["--set", "bodies.crnk.length=1"],
        ["--set", "points.A.-1=0"],
        ["--driver", "crank=fast"],
        ["--driver", "nope=1"],
    ],
)
def test_options_that_edit_the_mechanism_are_checked_like_the_file(tmp_path, monkeypatch, args):
    """--set/--driver/--l3 values are the file's own fields and names: a bad one is exit 4."""
    monkeypatch.chdir(tmp_path)
    res = invoke("simulate", FOURBAR, "-o", "x.h5", *args, code=int(ExitCode.SPEC))
    assert list(tmp_path.iterdir()) == [] and res.stdout == ""


def test_set_error_says_it_came_from_set(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    msg = flat(invoke("simulate", FOURBAR, "-o", "x.h5", "--set", "bodies.crank.length=-5",
                      code=int(ExitCode.SPEC)).stderr)
    assert "--set bodies.crank.length=-5: bodies.crank.length" in msg, msg
    assert "fourbar_crank_rocker.yaml:" not in msg.split("problem", 1)[1], msg  # no line of the file is blamed
    msg = flat(invoke("simulate", FOURBAR, "-o", "x.h5", "--set", "points.A.-1=0", code=int(ExitCode.SPEC)).stderr)
    assert "negative indices" in msg and "count from 0" in msg, msg


def test_set_reaches_a_list_element_by_index(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = json.loads(invoke("validate", FOURBAR, "--pose-only", "--set", "points.B.1=0.2843", "--json").stdout)
    assert data["valid"] is True  # points.B.1 is B's y (a coordinate only guesses the branch)


# ------------------------------------------------------------------------------ output safety
def test_force_never_replaces_a_device_or_a_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d.h5").mkdir()
    fifo = tmp_path / "p.h5"
    os.mkfifo(fifo)
    for target in ("/dev/null", "d.h5", "p.h5"):
        msg = flat(invoke("simulate", FOURBAR, "-o", target, "--force", "--t-end", "0.05",
                          code=int(ExitCode.INPUT_FILE)).stderr)
        assert "regular file" in msg or "directory" in msg, msg
    assert os.path.exists("/dev/null") and not os.path.isfile("/dev/null")
    assert (tmp_path / "d.h5").is_dir() and sorted(p.name for p in tmp_path.iterdir()) == ["d.h5", "p.h5"]


def test_force_replaces_a_regular_file_and_a_dangling_link(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "link.h5").symlink_to(tmp_path / "nowhere.h5")
    invoke("simulate", FOURBAR, "-o", "link.h5", "--force", "--t-end", "0.05", "--dt", "0.01")
    assert h5py.is_hdf5(tmp_path / "link.h5")


def test_output_naming_the_input_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.yaml").write_bytes(FOURBAR.read_bytes())
    for command in (["simulate", "m.yaml", "-o", "m.yaml", "--force"],
                    ["sweep", "m.yaml", "-o", "./m.yaml", "--force", "--set", "bodies.crank.length=0.1"]):
        msg = flat(invoke(*command, code=int(ExitCode.INPUT_FILE)).stderr)
        assert "is the input file" in msg, msg
    assert (tmp_path / "m.yaml").read_bytes() == FOURBAR.read_bytes()


@pytest.mark.parametrize("path", ["/dev/zero", "/dev/null", "fifo"])
def test_non_regular_inputs_are_refused(tmp_path, monkeypatch, path):
    monkeypatch.chdir(tmp_path)
    if path == "fifo":
        os.mkfifo(tmp_path / "fifo")
    for command in ("validate", "info"):
        msg = flat(invoke(command, path, code=int(ExitCode.INPUT_FILE)).stderr)
        assert "not a regular file" in msg, msg


def test_input_larger_than_the_cap_is_refused_after_reading_the_cap(tmp_path, monkeypatch):
    from horseleg_cli.spec import load

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(load, "MAX_FILE_BYTES", 1000)
    (tmp_path / "big.yaml").write_text(FOURBAR.read_text() + "#" * 1000)
    # readable, but too large to be a mechanism file: a problem of the file's content, as the README says
    msg = flat(invoke("validate", "big.yaml", code=int(ExitCode.SPEC)).stderr)
    assert "larger than 1,000 bytes" in msg, msg


def test_unwritable_directory_is_found_before_computing(tmp_path, monkeypatch):
    """/sys refuses new files even to root (whom os.access lets through): exit 3 before any run."""
    monkeypatch.chdir(tmp_path)
    msg = flat(invoke("simulate", FOURBAR, "-o", "/sys/x.h5", code=int(ExitCode.INPUT_FILE)).stderr)
    assert "/sys/x.h5" in msg and "cannot write results" in msg, msg


def test_a_255_byte_output_name_works(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    name = "r" * 252 + ".h5"
    invoke("simulate", FOURBAR, "-o", name, "--t-end", "0.05", "--dt", "0.01")
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_file_names_that_are_not_utf8(tmp_path):
    """Undecodable bytes in a file name are shown as \\xNN, in messages, the table and the file."""
    raw = os.fsencode(tmp_path) + b"/caf\xe9.yaml"
    with open(raw, "wb") as f:
        f.write(FOURBAR.read_bytes())
    proc = run_process("simulate", os.fsdecode(raw), "-o", os.fsdecode(b"r\xe9.h5"), "--t-end", "0.05", "--dt",
                       "0.01", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "caf\\xe9.yaml" in proc.stdout and "Traceback" not in proc.stderr
    with h5py.File(os.fsencode(tmp_path) + b"/r\xe9.h5", "r") as f:
        assert "caf\\xe9.yaml" in text_attr(f.attrs["command"])
    proc = run_process("validate", os.fsdecode(raw), "--json", cwd=tmp_path)
    assert proc.returncode == 0 and json.loads(proc.stdout)["file"].endswith("caf\\xe9.yaml")


DISK_FULL = """
import resource, sys
from horseleg_cli.cli.app import main
resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))  # Python ignores SIGXFSZ: writes fail with EFBIG
sys.argv = ["horseleg", *sys.argv[1:]]
main()
"""


@pytest.mark.parametrize("command", ["simulate", "sweep"])
def test_disk_full_is_one_clean_message_and_leaves_the_old_file(tmp_path, command):
    out = tmp_path / "full.h5"
    out.write_bytes(b"the previous results")
    args = ["--t-end", "3.2", "--dt", "0.001", "-o", str(out), "--force"]
    if command == "sweep":
        args += ["--set", "bodies.crank.length=0.1,0.09"]
    proc = subprocess.run([sys.executable, "-c", DISK_FULL, command, str(FOURBAR), *args],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == int(ExitCode.INPUT_FILE), (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr.count("error:") == 1 and "File too large" in proc.stderr, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "HDF5" not in proc.stderr
    assert out.read_bytes() == b"the previous results"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.h5"]


# ------------------------------------------------------------------------------------- budgets
@pytest.mark.parametrize(
    "args, words",
    [
        (["simulate", FOURBAR, "--dt", "1e-9", "--t-end", "100"], ["100,000,000,001 samples", "--max-samples"]),
        (["simulate", FOURBAR, "--t-end", "1e300"], ["1e+303 samples", "--max-samples"]),
        (["simulate", FOURBAR, "--dt", "1e-4", "--t-end", "100", "--max-samples", "2000000",
          "--max-memory", "100M"], ["MiB", "--max-memory", "1,000,001 samples"]),
        (["sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1:0.2:100000000"],
         ["100,000,000 combinations", "--max-runs"]),
        (["sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1:0.2:10", "--max-runs", "9"],
         ["10 combinations", "budget of 9"]),
    ],
)
def test_work_over_budget_is_refused_with_the_numbers(tmp_path, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    msg = flat(invoke(*args, code=int(ExitCode.USAGE)).stderr)
    for w in words:
        assert w in msg, (w, msg)
    assert list(tmp_path.iterdir()) == []


def big_model(n: int) -> str:
    """n cranks, each a bar pinned to the ground and driven: n bodies, fully driven."""
    lines = ["schema_version: 1", "points:"]
    lines += [f"  O{i}: [{i}.0, 0.0]\n  A{i}: [{i}.1, 0.0]" for i in range(n)]
    lines += ["ground: [" + ", ".join(f"O{i}" for i in range(n)) + "]", "bodies:"]
    lines += [f"  b{i}: {{type: bar, points: [O{i}, A{i}], density: 1.0}}" for i in range(n)]
    lines += ["joints:"] + [f"  O{i}: {{type: revolute, bodies: [ground, b{i}]}}" for i in range(n)]
    crank = "type: rotational, axle: O{i}, pin: A{i}, function: {{type: linear, rate: 2.0}}"
    lines += ["drivers:"] + [f"  d{i}: {{{crank.format(i=i)}}}" for i in range(n)]
    return "\n".join(lines) + "\n"


def test_model_over_the_body_budget_is_refused_and_the_option_raises_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "big.yaml").write_text(big_model(30))
    for command in (["validate"], ["simulate", "-o", "b.h5"], ["sweep", "-o", "b.h5", "--set", "bodies.b0.density=1"]):
        msg = flat(invoke(command[0], "big.yaml", *command[1:], "--max-bodies", "20", code=int(ExitCode.USAGE)).stderr)
        assert "30 moving bodies" in msg and "budget of 20" in msg and "--max-bodies" in msg, msg
    assert json.loads(invoke("validate", "big.yaml", "--max-bodies", "30", "--json").stdout)["bodies"] == 30


def test_alias_bomb_is_refused_quickly(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    levels = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        levels.append(f"{name}: &{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    (tmp_path / "bomb.yaml").write_text("schema_version: 1\n" + "\n".join(levels) + "\n")
    msg = flat(invoke("validate", "bomb.yaml", code=int(ExitCode.SPEC)).stderr)
    assert "expands to more than" in msg and "alias" in msg, msg


def test_a_huge_flat_document_is_refused_before_any_node_is_built(tmp_path, monkeypatch):
    """One flat list of a million values (4 MiB, no alias) is counted by the parser and refused before
    composing (that once took 110 s and 1.6 GB, and blamed an alias bomb)."""
    import yaml

    monkeypatch.chdir(tmp_path)
    (tmp_path / "flat.yaml").write_text("schema_version: 1\npoints: [" + ",".join(["1"] * 1_000_000) + "]\n")

    def no_compose(*args, **kwargs):
        raise AssertionError("composed a document over the value cap")

    monkeypatch.setattr(yaml, "compose", no_compose)
    msg = flat(invoke("validate", "flat.yaml", code=int(ExitCode.SPEC)).stderr)
    assert "holds more than 200,000 values" in msg and "alias" not in msg, msg


def test_a_large_legitimate_point_table_is_read(tmp_path, monkeypatch):
    """60,000 points (180,000 values, the size of a 3000-body linkage's file) stay under the cap."""
    monkeypatch.chdir(tmp_path)
    points = "\n".join(f"  P{i}: [{i}, 0]" for i in range(60_000))
    body = "bodies: {b: {type: bar, points: [P0, P1]}}"
    (tmp_path / "many.yaml").write_text(f"schema_version: 1\npoints:\n{points}\n{body}\n")
    msg = flat(invoke("validate", "many.yaml", code=int(ExitCode.SPEC)).stderr)
    assert "density" in msg and "more than" not in msg, msg  # the schema's problem, not the cap's


# ----------------------------------------------------------------------- tables off a terminal
def test_sweep_table_on_a_pipe_tells_the_runs_apart(set_sweeps, tmp_path):
    proc = run_process("summary", set_sweeps[0] / "serial.h5", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    head = next(line for line in proc.stdout.splitlines() if "metric" in line)
    assert "#0" in head and "#1" in head, proc.stdout
    assert "#0 = 0000_bodies.crank.length=0.08" in proc.stdout and "#1 = 0001_bodies.crank.length=0.1" in proc.stdout
    assert "\x1b[" not in proc.stdout  # no colour or cursor codes off a terminal


def test_tables_on_a_pipe_have_no_trailing_blanks(set_sweeps, tmp_path):
    """rich pads every line of a table (and a table's title) to the table's width; off a terminal
    the padding is taken off, so a log or a `diff` of two reports shows only what differs."""
    for args in (("summary", set_sweeps[0] / "serial.h5"), ("check", ROOT / "mechanisms" / "klann.yaml"),
                 ("classify", FOURBAR)):
        proc = run_process(*args, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        lines = proc.stdout.splitlines()
        assert len(lines) > 5 and proc.stdout.endswith("\n")
        assert [line for line in lines if line != line.rstrip()] == [], args


def test_many_runs_get_one_row_each(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.08:0.1:8", "--t-end", "0.05",
                 "--dt", "0.01")
    rows = [line for line in res.stdout.splitlines() if re.match(r"^│\s*#\d+\s+│", line)]
    assert len(rows) == 8 and all(" ok " in r for r in rows), res.stdout


def test_no_color_codes_even_when_forced_unless_asked(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("HORSELEG_DEBUG", "FORCE_COLOR")}
    env.update(NO_COLOR="1", FORCE_COLOR="1", COLUMNS="200")
    proc = subprocess.run([sys.executable, "-m", "horseleg_cli", "validate", str(FOURBAR)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "valid" in proc.stdout and "\x1b[3" not in proc.stdout, repr(proc.stdout)


def test_simulate_says_which_metrics_an_end_effector_gets_and_why(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = FOURBAR.read_text().replace("end_effector: B\n", "")
    (tmp_path / "m.yaml").write_text(text)
    res = invoke("simulate", "m.yaml", "-o", "m.h5", "--t-end", "3.2", "--dt", "0.02")
    assert "duty factor" not in res.stdout and "names no end_effector" in flat(res.stdout), res.stdout
    assert "stroke" not in res.stdout
    res = invoke("simulate", FOURBAR, "-o", "f.h5", "--t-end", "3.2", "--dt", "0.02")
    assert "fourbar_crank_rocker" in res.stdout.splitlines()[2]  # the header
    assert "duty factor" not in res.stdout and "stance" not in res.stdout
    assert "stroke m" in res.stdout and "time ratio" in res.stdout and "fourbar transmission angle min" in res.stdout
    assert "no gait metrics: the file has no gait: block, so its end effector is not a foot" in flat(res.stdout)
    res = invoke("simulate", FOOT_FOURBAR, "-o", "foot.h5", "--t-end", "3.2", "--dt", "0.02")
    assert "duty factor" in res.stdout and "stroke m" in res.stdout
    assert "stance: y <= min y + 2 % of step height (the file's gait block)" in flat(res.stdout)
    res = invoke("simulate", JANSEN.parent / "horse_leg.yaml", "-o", "h.h5", "--t-end", "3.2", "--dt", "0.02",
                 "--analysis", "kinematic")
    assert "duty factor" in res.stdout


def test_info_says_when_the_last_step_is_short(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    invoke("simulate", FOURBAR, "-o", "pi.h5", "--t-end", "0.0314159", "--dt", "0.01")
    text = flat(invoke("info", "pi.h5").stdout)
    assert "the last step is short: 0.00141" in text, text
    data = json.loads(invoke("info", "pi.h5", "--json").stdout)
    assert data["runs"][0]["last_step"] == pytest.approx(0.0014159, abs=1e-12)
    invoke("simulate", FOURBAR, "-o", "whole.h5", "--t-end", "0.05", "--dt", "0.01")
    assert "last step" not in invoke("info", "whole.h5").stdout


# --------------------------------------------------------------------- damaged results files
def _damaged(path: Path, how: str) -> None:
    with h5py.File(path, "r+") as f:
        run = f["runs"][list(f["runs"])[0]]
        n = run["time"].shape[0]
        del run["time"]
        run["time"] = np.array([b"x"] * n) if how == "strings" else np.arange(n - 1, dtype=float)


@pytest.mark.parametrize("how, words", [("strings", ["'time'", "not numbers"]), ("short", ["shape", "expected"])])
def test_summary_of_damaged_datasets_is_a_results_error(jansen_inverse, tmp_path, how, words):
    path = tmp_path / "d.h5"
    path.write_bytes(jansen_inverse.read_bytes())
    _damaged(path, how)
    msg = flat(invoke("summary", path, code=int(ExitCode.RESULTS)).stderr)
    assert str(path) in msg and all(w in msg for w in words), msg


def test_scheduler_without_a_reachable_dask_is_a_usage_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if Dask were not installed
    msg = flat(invoke("sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1", "--t-end", "0.05",
                      "--scheduler", "tcp://127.0.0.1:1", code=int(ExitCode.USAGE)).stderr)
    assert "Dask distributed package is not installed" in msg, msg
    assert list(tmp_path.iterdir()) == []


class _FakeService:
    """A TCP service that is not a Dask scheduler: silent (a web server waiting for a request) or
    sending a banner (an SSH server)."""

    def __init__(self, banner: bytes = b""):
        import socket
        import threading

        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.banner, self.open = banner, []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.open.append(conn)
            if self.banner:
                conn.sendall(self.banner)

    def close(self):
        self.sock.close()
        for c in self.open:
            c.close()


@pytest.mark.parametrize("service, words", [
    ("silent", ["not a Dask scheduler", "said nothing"]),
    ("ssh", ["not a Dask scheduler", "SSH-2.0"]),
    ("tls", ["tls://", "certificates"]),
    ("refused", ["cannot reach a Dask scheduler", "refused"]),
    ("no port", ["tcp://HOST:PORT"]),
])
@pytest.mark.parametrize("command", ["sweep", "fit"])
def test_a_scheduler_address_that_is_no_dask_scheduler_is_a_usage_error(tmp_path, monkeypatch, service, words,
                                                                        command):
    monkeypatch.chdir(tmp_path)
    if service == "silent":  # it says nothing however long the probe waits: a shorter wait proves the same
        from horseleg_cli.simulation import cluster

        monkeypatch.setattr(cluster, "PROBE_SECONDS", 0.5)
    fake = _FakeService(b"SSH-2.0-OpenSSH_9.2p1 Debian\r\n" if service == "ssh" else b"")
    address = {"silent": fake.address, "ssh": fake.address, "tls": fake.address.replace("tcp", "tls"),
               "refused": "tcp://127.0.0.1:1", "no port": "127.0.0.1"}[service]
    try:
        if command == "sweep":
            args = ["sweep", FOURBAR, "-o", "s.h5", "--set", "bodies.crank.length=0.1", "--t-end", "0.05"]
        else:
            (tmp_path / "t.yaml").write_text("schema_version: 1\nparameters:\n  bodies.crank.length: [0.09, 0.11]\n"
                                             "targets:\n  - status: ok\n")
            args = ["fit", FOURBAR, "--targets", "t.yaml", "-o", "f.yaml"]
        msg = flat(invoke(*args, "--scheduler", address, code=int(ExitCode.USAGE)).stderr)
    finally:
        fake.close()
    assert all(w.lower() in msg.lower() for w in words), msg
    assert sorted(p.name for p in tmp_path.iterdir()) == (["t.yaml"] if command == "fit" else [])


# ------------------------------------------------------------------------------- documentation
def test_the_product_points_only_inside_the_repository():
    """Docs, code, shipped files and tests cite docs/*.md, never the team's notes outside the repo."""
    offenders = []
    for path in [ROOT / "README.md", *ROOT.glob("docs/**/*.md"), *ROOT.glob("horseleg_cli/**/*.py"),
                 *ROOT.glob("mechanisms/*.yaml"), *ROOT.glob("tools/*.py"), *ROOT.glob("tests/*.py")]:
        text = path.read_text(encoding="utf-8")
        for bad in ("CONTRACTS" + ".md", "REFERENCE" + ".md", "REFERENCE" + " §", "/work/" + "shared"):
            if bad in text:
                offenders.append(f"{path.relative_to(ROOT)}: {bad}")
    assert not offenders, offenders
    for doc in ("results-format", "json-output", "metrics", "mechanism-files"):
        assert (ROOT / "docs" / f"{doc}.md").exists(), doc


def test_a_distance_driver_held_at_a_negative_length_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    horse = ROOT / "mechanisms" / "horse_leg.yaml"
    for args in (["sweep", horse, "--l3", "-1", "-o", "s.h5"], ["simulate", horse, "--driver", "L3=-0.1"]):
        msg = flat(invoke(*args, code=int(ExitCode.SPEC)).stderr)
        assert "L3" in msg and "positive distance" in msg, msg
    assert list(tmp_path.iterdir()) == []


def test_a_bare_four_bar_beside_a_huge_bar_is_told_plainly(tmp_path):
    msg = flat(invoke("classify", "--fourbar", "1e308,1,1,1", code=int(ExitCode.USAGE)).stderr)
    assert "sum of the other three (3)" in msg, msg
