"""One ground rule, with the file's length unit applied once: a millimetre file whose gait block
says `ground_tolerance: 1.0` (1 mm) gets the same duty factor from `summary`, `check`, `plot` (the
figure data's metrics) and `fit` (its report of the target on the fitted file), and that duty
factor is the fraction of the cycle the foot spends within 1 mm of its lowest point, counted on the
foot path itself."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import horseleg_cli as hl
from horseleg_cli.cli.app import app
from horseleg_cli.io.results import ResultsFile

ROOT = Path(__file__).resolve().parents[1]
JANSEN = ROOT / "mechanisms" / "theo_jansen.yaml"
runner = CliRunner()


def cli_json(*args, codes=(0,)) -> dict:
    res = runner.invoke(app, [*map(str, args), "--json"])
    assert res.exit_code in codes, res.stderr
    return json.loads(res.stdout)


def test_a_millimetre_gait_block_gives_one_duty_factor_everywhere(tmp_path):
    text = JANSEN.read_text()
    assert "units: {length: mm" in text and "\ngait: {}" in text
    mech = tmp_path / "jansen_mm.yaml"
    mech.write_text(text.replace("\ngait: {}", "\ngait: {ground_tolerance: 1.0}   # mm, like every length here\n", 1))
    results = tmp_path / "j.h5"
    cli_json("simulate", mech, "-o", results)

    summary = cli_json("summary", results)["runs"][0]["metrics"]
    targets = tmp_path / "t.yaml"
    targets.write_text("schema_version: 1\n"
                       "parameters: {bodies.crank.density: [0.0005, 0.002]}  # the kinematics do not depend on it\n"
                       "constraints: {conditioning: null}\n"
                       "search: {method: local, polish_iterations: 1, compass_steps: 0}\n"
                       "targets:\n  - {metric: duty_factor, min: 0.0}\n")
    check = cli_json("check", mech, "--targets", targets)["targets"][0]["got"]
    with hl.figure_data(results) as data:
        plotted = data.runs[0].metrics["duty_factor"]
    fitted = cli_json("fit", mech, "--targets", targets, "-o", tmp_path / "fitted.yaml")["targets"][0]["got"]
    assert summary["ground_tolerance"] == 1e-3
    assert summary["duty_factor"] == check == plotted
    # the fitted file writes its points at the pose it assembles to (last digits of each coordinate
    # rewritten), so its run agrees to rounding, not to the bit
    assert fitted == pytest.approx(summary["duty_factor"], rel=1e-12, abs=0)

    # the right one: the share of the window's samples within 1 mm of the lowest one
    with ResultsFile(results) as rf:
        run = rf.run_names[0]
        t, y = rf.dataset(run, "time"), rf.dataset(run, "points/foot/position")[:, 1]
        period = rf.run_attrs(run)["period"]
    window = t >= t[-1] - period - 1e-12
    window[-1] = False  # [t_end - T, t_end): the last sample repeats the first one's phase
    counted = np.mean(y[window] <= y[window].min() + 1e-3)
    assert abs(summary["duty_factor"] - counted) < 2.0 / window.sum()
    assert 0.40 < summary["duty_factor"] < 0.46  # Jansen's 43 % within 1 mm (the file's own target)
