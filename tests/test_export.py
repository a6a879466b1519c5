"""`horseleg export --csv DIR`: the CSV layout of the team notes, read back equal to the HDF5 data
bit for bit (%.17g), metrics.csv equal to `summary --json`, and outputs that appear whole or not at
all."""

from __future__ import annotations

import csv
import json
import math

import pytest
from results_fixtures import ROOT, horse_sweep, invoke, single_run, summary

from horseleg_cli.errors import ExitCode
from horseleg_cli.io.export import read_csv
from horseleg_cli.io.outputs import MANIFEST, published, published_directory
from horseleg_cli.io.results import ResultsFile

POINT_HEADER = ["time [s]", "x [m]", "y [m]", "vx [m/s]", "vy [m/s]", "ax [m/s^2]", "ay [m/s^2]"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    h5 = horse_sweep(d)
    res = invoke("export", h5, "--csv", d / "csv", "--json")
    return h5, d / "csv", json.loads(res.stdout)


def test_layout(exported):
    h5, out, info = exported
    with ResultsFile(h5) as rf:
        runs = rf.run_names
        points = sorted(p.split("/")[1] for p, *_ in rf.list_datasets(runs[0]) if p.endswith("/position"))
    assert info == {"directory": str(out), "runs": runs, "files": len(runs) * (len(points) + 4) + 1}
    assert sorted(p.name for p in out.iterdir()) == sorted([*runs, "metrics.csv", MANIFEST])
    for r in runs:
        assert sorted(p.name for p in (out / r).iterdir()) == ["bodies.csv", "drivers.csv", "energy.csv", "points",
                                                              "stance.csv"]
        assert sorted(p.stem for p in (out / r / "points").iterdir()) == points
    assert not [p for p in out.parent.iterdir() if ".tmp-" in p.name]


def test_point_files_round_trip_exactly(exported):
    h5, out, _ = exported
    with ResultsFile(h5) as rf:
        for r in rf.run_names:
            t = rf.dataset(r, "time")
            for p in ("G", "O2", "B"):
                head, table = read_csv(out / r / "points" / f"{p}.csv")
                assert head == POINT_HEADER
                assert (table[:, 0] == t).all()
                for k, key in enumerate(("position", "velocity", "acceleration")):
                    stored = rf.dataset(r, f"points/{p}/{key}")
                    assert (table[:, 1 + 2 * k: 3 + 2 * k] == stored).all(), (r, p, key)


def test_driver_energy_and_body_files_round_trip_exactly(exported):
    h5, out, _ = exported
    with ResultsFile(h5) as rf:
        r = rf.run_names[1]
        head, table = read_csv(out / r / "drivers.csv")
        assert head == ["time [s]", "crank.value [rad]", "crank.target [rad]", "crank.effort [N m]", "crank.power [W]",
                        "L3.value [m]", "L3.target [m]", "L3.effort [N]", "L3.power [W]"]
        for k, cell in enumerate(head[1:], start=1):
            name, key = cell.split(" ")[0].split(".")
            assert (table[:, k] == rf.dataset(r, f"drivers/{name}/{key}")).all(), cell
        head, table = read_csv(out / r / "energy.csv")
        assert head == ["time [s]", "kinetic [J]", "potential [J]"]
        assert (table[:, 1] == rf.dataset(r, "energy/kinetic")).all()
        assert (table[:, 2] == rf.dataset(r, "energy/potential")).all()
        head, table = read_csv(out / r / "bodies.csv")
        assert head[:4] == ["time [s]", "crank.x [m]", "crank.y [m]", "crank.phi [rad]"]
        bodies = [c.split(".")[0] for c in head[1::3]]
        assert len(bodies) == 14 and len(head) == 1 + 3 * 14
        for i, b in enumerate(bodies):
            assert (table[:, 1 + 3 * i: 4 + 3 * i] == rf.dataset(r, f"bodies/{b}/q")).all(), b


def test_metrics_csv_equals_the_summary(exported):
    h5, out, _ = exported
    runs = summary(h5)["runs"]
    with (out / "metrics.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    assert head[:4] == ["run", "status", "L3 [m]", "L3_level"]
    assert "duty_factor" in head and "step_height [m]" in head and "crank.effort_peak [N m]" in head
    assert "L3.effort_peak [N]" in head and "t_speed_min [s]" in head and "crank.power_mean [W]" in head
    assert len(body) == len(runs)
    for row, r in zip(body, runs, strict=True):
        cells = dict(zip([h.split(" [")[0] for h in head], row, strict=True))
        assert cells["run"] == r["name"] and cells["status"] == "ok"
        assert cells["L3_level"] == r["parameters"]["L3_level"]
        assert float(cells["L3"]) == r["parameters"]["L3"]
        m = r["metrics"]
        for key in ("duty_factor", "step_height", "depth_below_pivot", "foot_speed_min", "ground_tolerance"):
            assert float(cells[key]) == m[key], key  # exact: %.17g round-trips
        assert float(cells["crank.power_mean_positive"]) == m["drivers"]["crank"]["power_mean_positive"]
        head_s, stance = read_csv(out / r["name"] / "stance.csv")
        assert head_s == ["touchdown [s]", "liftoff [s]"]
        assert stance.tolist() == m["stance"]


def test_one_run_of_a_kinematic_file(tmp_path):
    h5 = single_run(tmp_path, "theo_jansen", "kinematic")
    invoke("export", h5, "--csv", tmp_path / "c", "--run", "0")
    head, table = read_csv(tmp_path / "c" / "0000_theo_jansen" / "drivers.csv")
    assert head == ["time [s]", "crank.value [rad]", "crank.target [rad]"]  # no efforts in a kinematic run
    with ResultsFile(h5) as rf:
        assert (table[:, 1] == rf.dataset(0, "drivers/crank/value")).all()
    with (tmp_path / "c" / "metrics.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 2 and rows[1][:2] == ["0000_theo_jansen", "ok"]
    assert "crank.effort_peak" not in ",".join(rows[0])


def test_refuses_a_non_empty_directory_without_force(exported, tmp_path):
    h5, _, _ = exported
    target = tmp_path / "c"
    target.mkdir()
    (target / "mine.txt").write_text("keep")
    res = invoke("export", h5, "--csv", target, code=ExitCode.OUTPUT_EXISTS)
    assert "--force" in res.stderr and (target / "mine.txt").read_text() == "keep"
    invoke("export", h5, "--csv", target, "--run", "L3=max", "--force")  # adds; deletes nothing of the user's
    assert sorted(p.name for p in target.iterdir()) == [MANIFEST, "0001_L3=max", "metrics.csv", "mine.txt"]
    assert (target / "mine.txt").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]  # nothing temporary left beside it


def test_an_empty_directory_is_filled(exported, tmp_path):
    h5, _, _ = exported
    (tmp_path / "c").mkdir()
    invoke("export", h5, "--csv", tmp_path / "c", "--run", "0")
    assert (tmp_path / "c" / "metrics.csv").exists()


def test_a_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), published(tmp_path / "f.csv", force=False) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError), published_directory(tmp_path / "d", force=False) as tmp:
        (tmp / "x.csv").write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_nan_metrics_are_empty_cells(tmp_path):
    from horseleg_cli.io.export import write_metrics_csv

    write_metrics_csv(tmp_path / "m.csv", [{"run": "a", "x": math.nan, "y": 0.1}], {"y": "m"})
    assert (tmp_path / "m.csv").read_text() == "run,x,y [m]\na,,0.10000000000000001\n"


def test_set_parameter_columns_carry_the_file_units(tmp_path):
    """`--set` values are stored in the file's units (they are its fields); metrics.csv says which,
    beside the SI metric columns."""
    sweep = tmp_path / "s.h5"
    invoke("sweep", ROOT / "mechanisms" / "theo_jansen.yaml", "--set", "bodies.crank.length=14.5,15",
           "--set", "bodies.crank.density=0.001", "--t-end", "3.2", "--dt", "0.01", "-o", sweep)
    invoke("export", sweep, "--csv", tmp_path / "c")
    with (tmp_path / "c" / "metrics.csv").open() as fh:
        head = next(csv.reader(fh))
    assert "bodies.crank.length [mm]" in head and "bodies.crank.density [kg/mm]" in head, head
    assert "stride_length [m]" in head
