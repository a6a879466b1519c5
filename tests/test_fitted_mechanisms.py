"""Shipped mechanisms written by ``horseleg fit`` (a "Fitted by `horseleg fit`" header) and their
targets files: every fit parameter names a number the file writes, inside its bounds, tied fields
are equal, and ``horseleg check`` with the same targets file gives back the cost the header states.
That is what makes "the targets file reproduces the file" checkable in CI without rerunning the
fit (a full refit of each takes about a minute; docs/fitting.md and the models' docs give the runs)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from horseleg_cli.cli.app import app

ROOT = Path(__file__).resolve().parent.parent
MECHANISMS = ROOT / "mechanisms"
HEADER = "# Fitted by `horseleg fit`"
FITTED = sorted(p for p in MECHANISMS.glob("*.yaml") if HEADER in p.read_text())


def _targets_of(path: Path) -> Path:
    command = re.search(r"#   command: horseleg fit (\S+) --targets (\S+) ", path.read_text())
    assert command, f"{path.name}: the fit header names its command"
    assert command.group(1) == f"mechanisms/{path.name}", "the fit started from the shipped file itself"
    return ROOT / command.group(2)


def _field(doc, path: str):
    node = doc
    for part in path.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def test_both_horse_reconstructions_are_fit_outputs():
    assert {p.name for p in FITTED} >= {"horse_leg.yaml", "horse_leg_gait.yaml"}


@pytest.mark.parametrize("path", FITTED, ids=lambda p: p.stem)
def test_targets_file_names_the_files_fields(path):
    """Every fit parameter is a number the file writes and lies inside its bounds (fit refuses a start
    outside them); a tied field ({same_as: P}) equals the field it follows."""
    doc = yaml.safe_load(path.read_text())
    targets = yaml.safe_load(_targets_of(path).read_text())
    assert targets["parameters"], "a fit targets file has free parameters"
    for name, bounds in targets["parameters"].items():
        value = _field(doc, name)
        if isinstance(bounds, list):
            assert bounds[0] <= value <= bounds[1], name
        else:
            assert value == _field(doc, bounds["same_as"]), name


@pytest.mark.parametrize("path", FITTED, ids=lambda p: p.stem)
def test_check_reproduces_the_fit_cost_in_the_header(path, monkeypatch):
    """`check` with the fit's targets file gives back the cost the header states (sum of weight * r^2
    over the targets), to the header's printed digits, and the header's count of targets that hold."""
    text = path.read_text()
    header = re.search(r"cost ([0-9.]+) \(sum of weight \* r\^2\); (\d+) of (\d+) targets hold", text)
    assert header, "the file carries fit's header"
    targets = _targets_of(path)
    weights = [t.get("weight", 1.0) for t in yaml.safe_load(targets.read_text())["targets"]]
    monkeypatch.chdir(ROOT)
    out = CliRunner().invoke(app, ["check", str(path), "--targets", str(targets), "--json"])
    assert out.exit_code in (0, 9), out.stderr
    got = json.loads(out.stdout)["targets"]
    assert len(got) == len(weights) == int(header.group(3))
    cost = sum(w * t["r"] ** 2 for w, t in zip(weights, got, strict=True))
    assert cost == pytest.approx(float(header.group(1)), abs=1e-3)
    assert sum(t["pass"] for t in got) == int(header.group(2))


def test_the_table2_reconstruction_is_the_fixed_point_of_its_targets_file(tmp_path, monkeypatch):
    """`horseleg fit mechanisms/horse_leg.yaml --targets mechanisms/targets/horse_leg.targets.yaml`
    gives back the shipped file: every fitted number to 1e-9 of its value, the coordinates (the pose
    at t = 0) to 1e-9 m (about 9 s: its stages are local least squares). The leg-shaped file is not
    such a fixed point: it is the end of a search chain whose last polish stops after 6 Jacobians
    (docs/horse_leg_gait.md, section c), and a refit would move it on."""
    path = MECHANISMS / "horse_leg.yaml"
    out = tmp_path / "refit.yaml"
    monkeypatch.chdir(ROOT)
    r = CliRunner().invoke(app, ["fit", str(path), "--targets", str(_targets_of(path)), "-o", str(out), "--json"])
    assert r.exit_code in (0, 9), r.stderr  # 9: the file misses some of its targets, on purpose
    report = json.loads(r.stdout)
    shipped, refit = yaml.safe_load(path.read_text()), yaml.safe_load(out.read_text())
    assert len(report["parameters"]) == 21
    for name, value in report["parameters"].items():
        assert value == pytest.approx(_field(shipped, name), rel=1e-9), name
    for name, xy in shipped["points"].items():
        assert refit["points"][name] == pytest.approx(xy, abs=1e-9), name
    assert refit["expect"] == shipped["expect"]  # the regression pins are kept as written
